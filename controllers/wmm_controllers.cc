// Paper 003's three controllers for the wmm, registered together (controllers/controller_catalog.h).
#include "controllers/controller_catalog.h"

namespace wmrlab {

void RegisterWmmPidController(ControllerRegistry& registry);           // controllers/wmm_pid_controller.cc
void RegisterWmmSlidingModeController(ControllerRegistry& registry);   // controllers/wmm_sliding_mode_controller.cc
void RegisterWmmImpedanceController(ControllerRegistry& registry);     // controllers/wmm_impedance_controller.cc

void RegisterWmmControllers(ControllerRegistry& registry) {
  RegisterWmmPidController(registry);
  RegisterWmmSlidingModeController(registry);
  RegisterWmmImpedanceController(registry);
}

}  // namespace wmrlab

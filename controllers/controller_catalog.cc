#include "controllers/controller_catalog.h"

namespace wmrlab {

const ControllerRegistry& Controllers() {
  static const ControllerRegistry registry = [] {
    ControllerRegistry r;
    // Each module adds its own line here once it exists.
    RegisterKanayamaController(r);
    RegisterComputedTorqueController(r);
    RegisterOpenLoopController(r);
    RegisterCascadeController(r);
    RegisterRmpcController(r);
    RegisterFeedbackLinearizationControllers(r);
    RegisterTwoTimeScaleController(r);
    RegisterBacksteppingObserverController(r);
    RegisterFormationDmpcController(r);
    RegisterFuzzySlipControllers(r);
    RegisterWmmControllers(r);
    return r;
  }();
  return registry;
}

}  // namespace wmrlab

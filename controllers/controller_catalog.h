#pragma once
// The built-in controllers by name, each with its parameter declaration. A controller module
// registers itself through one Register* function listed in registry.cc.

#include <cstdint>

#include "sim/controller.h"
#include "sim/plant.h"
#include "sim/factory_table.h"

namespace wmrlab {

// What a controller may know at construction: the plant it will drive (its type, its nominal
// parameters for model-based laws) and the run's integration step and seed.
struct ControllerContext {
  const Plant& plant;
  double dt = 1e-3;
  std::uint64_t seed = 0;
};

using ControllerRegistry = Registry<Controller, const ControllerContext&>;

const ControllerRegistry& Controllers();

// One per controller module.
void RegisterKanayamaController(ControllerRegistry& registry);
void RegisterRmpcController(ControllerRegistry& registry);
void RegisterComputedTorqueController(ControllerRegistry& registry);
void RegisterOpenLoopController(ControllerRegistry& registry);
void RegisterCascadeController(ControllerRegistry& registry);
void RegisterFeedbackLinearizationControllers(ControllerRegistry& registry);  // fl, adaptive-fl, arfl-pid
void RegisterTwoTimeScaleController(ControllerRegistry& registry);
void RegisterBacksteppingObserverController(ControllerRegistry& registry);
void RegisterFormationDmpcController(ControllerRegistry& registry);  // paper 001, plant group
void RegisterFuzzySlipControllers(ControllerRegistry& registry);  // fuzzy-t1, fuzzy-it2
void RegisterWmmControllers(ControllerRegistry& registry);  // pid, smc, dcic (paper 003)

}  // namespace wmrlab

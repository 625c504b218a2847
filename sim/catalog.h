#pragma once
// The built-in plants, references and disturbances, by name. Each module registers its own
// entries through one Register* function listed in plant_catalog.cc, reference_catalog.cc
// or disturbance_catalog.cc.

#include <cstdint>

#include "sim/disturbance.h"
#include "sim/plant.h"
#include "sim/reference.h"
#include "sim/factory_table.h"

namespace wmrlab {

using PlantRegistry = Registry<Plant>;
using ReferenceRegistry = Registry<Reference>;
// Disturbances get the run's seed and their position in the scenario's list, so two noise
// sources in one run draw independent streams.
using DisturbanceRegistry = Registry<Disturbance, std::uint64_t, int>;

const PlantRegistry& Plants();
const ReferenceRegistry& References();
const DisturbanceRegistry& Disturbances();

// Registration functions, one per module (defined next to the code they register).
void RegisterUnicyclePlant(PlantRegistry& registry);
void RegisterDiffDrivePlant(PlantRegistry& registry);
void RegisterVelcmdPlant(PlantRegistry& registry);
void RegisterGroupPlant(PlantRegistry& registry);  // sim/group_plant.cc
void RegisterWmmPlant(PlantRegistry& registry);
void RegisterReferences(ReferenceRegistry& registry);
void RegisterSequenceReference(ReferenceRegistry& registry);  // sim/sequence_reference.cc
void RegisterInvoluteHelixReference(ReferenceRegistry& registry);
void RegisterDisturbances(DisturbanceRegistry& registry);

}  // namespace wmrlab

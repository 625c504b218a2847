#pragma once
// The built-in plants, references and disturbances, by name. Each module defines its entries
// next to the code they build (e.g. UnicyclePlantEntry() in sim/unicycle_plant.h); the lists
// are in plant_catalog.cc, reference_catalog.cc and disturbance_catalog.cc, one line an entry.

#include <cstdint>

#include "sim/disturbance.h"
#include "sim/factory_table.h"
#include "sim/plant.h"
#include "sim/reference.h"

namespace wmrlab {

using PlantCatalog = FactoryTable<Plant, NothingDeclared>;
using ReferenceCatalog = FactoryTable<Reference, NothingDeclared>;
// Disturbances get the run's seed and their position in the scenario's list, so two noise
// sources in one run draw independent streams.
using DisturbanceCatalog = FactoryTable<Disturbance, NothingDeclared, std::uint64_t, int>;

const PlantCatalog& Plants();
const ReferenceCatalog& References();
const DisturbanceCatalog& Disturbances();

}  // namespace wmrlab

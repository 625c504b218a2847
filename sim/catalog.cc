#include "sim/catalog.h"

namespace wmrlab {

const PlantRegistry& Plants() {
  static const PlantRegistry registry = [] {
    PlantRegistry r;
    RegisterUnicyclePlant(r);
    RegisterDiffDrivePlant(r);
    return r;
  }();
  return registry;
}

const ReferenceRegistry& References() {
  static const ReferenceRegistry registry = [] {
    ReferenceRegistry r;
    RegisterReferences(r);
    return r;
  }();
  return registry;
}

const DisturbanceRegistry& Disturbances() {
  static const DisturbanceRegistry registry = [] {
    DisturbanceRegistry r;
    RegisterDisturbances(r);
    return r;
  }();
  return registry;
}

}  // namespace wmrlab

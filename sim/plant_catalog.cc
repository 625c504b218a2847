// Kept in its own file so that linking one table does not pull in the others' modules.
#include "sim/catalog.h"

namespace wmrlab {

const PlantRegistry& Plants() {
  static const PlantRegistry registry = [] {
    PlantRegistry r;
    RegisterUnicyclePlant(r);
    RegisterDiffDrivePlant(r);
    RegisterVelcmdPlant(r);
    RegisterGroupPlant(r);
    RegisterWmmPlant(r);
    return r;
  }();
  return registry;
}

}  // namespace wmrlab

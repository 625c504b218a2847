// Kept in its own file so that linking one table does not pull in the others' modules.
#include "sim/catalog.h"

namespace wmrlab {

const DisturbanceRegistry& Disturbances() {
  static const DisturbanceRegistry registry = [] {
    DisturbanceRegistry r;
    RegisterDisturbances(r);
    return r;
  }();
  return registry;
}

}  // namespace wmrlab

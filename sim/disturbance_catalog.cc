// Kept in its own file so that linking one table does not pull in the others' modules.
// A new disturbance adds one line here (its entry, defined next to the disturbance).
#include "sim/catalog.h"
#include "sim/disturbances.h"

namespace wmrlab {

const DisturbanceCatalog& Disturbances() {
  static const DisturbanceCatalog catalog({
      SineDisturbanceEntry(),
      StepDisturbanceEntry(),
      ConstantDisturbanceEntry(),
      GaussianDisturbanceEntry(),
      RandomWalkDisturbanceEntry(),
      Paper000TorqueDisturbanceEntry(),
  });
  return catalog;
}

}  // namespace wmrlab

// Kept in its own file so that linking one table does not pull in the others' modules.
// A new plant adds one line here (its entry, defined next to the plant).
#include "sim/catalog.h"
#include "sim/diffdrive_plant.h"
#include "sim/group_plant.h"
#include "sim/unicycle_plant.h"
#include "sim/velcmd_plant.h"
#include "sim/wmm_plant.h"

namespace wmrlab {

const PlantCatalog& Plants() {
  static const PlantCatalog catalog({
      UnicyclePlantEntry(),
      DiffDrivePlantEntry(),
      VelcmdPlantEntry(),
      GroupPlantEntry(),
      WmmPlantEntry(),
  });
  return catalog;
}

}  // namespace wmrlab

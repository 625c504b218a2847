// Kept in its own file so that linking one table does not pull in the others' modules.
// A new reference adds one line here (its entry, defined next to the reference).
#include "sim/catalog.h"
#include "sim/involute_helix_reference.h"
#include "sim/references.h"

namespace wmrlab {

const ReferenceCatalog& References() {
  static const ReferenceCatalog catalog({
      UnicycleReferenceEntry(),
      LineReferenceEntry(),
      CircleReferenceEntry(),
      SineReferenceEntry(),
      RectangleReferenceEntry(),
      FigureEightReferenceEntry(),
      WaypointsReferenceEntry(),
      SequenceReferenceEntry(),
      InvoluteHelixReferenceEntry(),
  });
  return catalog;
}

}  // namespace wmrlab

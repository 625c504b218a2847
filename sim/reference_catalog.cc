// Kept in its own file so that linking one table does not pull in the others' modules.
#include "sim/catalog.h"

namespace wmrlab {

const ReferenceRegistry& References() {
  static const ReferenceRegistry registry = [] {
    ReferenceRegistry r;
    RegisterReferences(r);
    RegisterInvoluteHelixReference(r);
    return r;
  }();
  return registry;
}

}  // namespace wmrlab

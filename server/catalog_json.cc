#include "server/catalog_json.h"

#include "controllers/registry.h"
#include "sim/catalog.h"

namespace wmrlab {

const nlohmann::json& BuiltInCatalog() {
  static const nlohmann::json catalog = {{"plants", Plants().CatalogJson()},
                                         {"references", References().CatalogJson()},
                                         {"disturbances", Disturbances().CatalogJson()},
                                         {"controllers", Controllers().CatalogJson()}};
  return catalog;
}

}  // namespace wmrlab

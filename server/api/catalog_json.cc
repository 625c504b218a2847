#include "server/api/catalog_json.h"

#include "controllers/controller_catalog.h"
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

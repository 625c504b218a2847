// Structural facts of GET /api/openapi.json, checked cheaply without a server: every route of the
// table is an operation with typed parameters, the router's accepted query keys are the
// document's, every $ref resolves, every operation answers its errors with the Error schema.
// tests/interop/openapi.test.mjs checks the document against a real server's answers.

#include <algorithm>
#include <cctype>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/api/openapi_document.h"
#include "server/api/openapi_schemas.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

std::string MethodName(http::verb method) {
  std::string name(ToStd(http::to_string(method)));
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

// Every "$ref" anywhere below `node`.
void CollectRefs(const json& node, std::set<std::string>& refs) {
  if (node.is_object()) {
    for (const auto& [key, value] : node.items()) {
      if (key == "$ref" && value.is_string()) refs.insert(value.get<std::string>());
      else CollectRefs(value, refs);
    }
  } else if (node.is_array()) {
    for (const json& item : node) CollectRefs(item, refs);
  }
}

TEST(OpenApiTest, EveryRouteIsAnOperationWithItsQueryKeysTyped) {
  const json document = OpenApiDocument("test");
  const auto routes = ApiRoutes(std::make_shared<ApiContext>());
  ASSERT_FALSE(routes.empty());
  for (const Route& route : routes) {
    SCOPED_TRACE(MethodName(route.method) + " " + route.pattern);
    ASSERT_TRUE(document["paths"].contains(route.pattern));
    ASSERT_TRUE(document["paths"][route.pattern].contains(MethodName(route.method)));
    const json& operation = document["paths"][route.pattern][MethodName(route.method)];
    std::set<std::string> documented;
    for (const json& parameter : operation.value("parameters", json::array()))
      if (parameter["in"] == "query") documented.insert(parameter["name"].get<std::string>());
    ASSERT_TRUE(route.known_query.has_value()) << "every route declares its query keys";
    EXPECT_EQ(std::set<std::string>(route.known_query->begin(), route.known_query->end()), documented);
    EXPECT_EQ(operation.contains("requestBody"), operation["responses"].contains("415"));
    if (route.mutating) {
      EXPECT_EQ(operation["security"], json::parse(R"([{"bearerAuth": []}])"));
    }
  }
  // And nothing is documented that the table does not route (the two WebSocket endpoints aside:
  // /ws/runs/{id} and /ws/runs/{id}/control).
  std::size_t operations = 0;
  for (const auto& [path, item] : document["paths"].items()) operations += item.size();
  EXPECT_EQ(operations, routes.size() + 2);
}

TEST(OpenApiTest, NoParameterIsLeftUntypedAndEveryOperationHasAnId) {
  const json document = OpenApiDocument("test");
  std::set<std::string> ids;
  for (const auto& [path, item] : document["paths"].items())
    for (const auto& [method, operation] : item.items()) {
      SCOPED_TRACE(method + " " + path);
      EXPECT_TRUE(ids.insert(operation["operationId"].get<std::string>()).second) << "operationIds are unique";
      for (const json& parameter : operation.value("parameters", json::array())) {
        ASSERT_TRUE(parameter["schema"].contains("type")) << parameter.dump();
        const std::string type = parameter["schema"]["type"];
        EXPECT_TRUE(type == "integer" || type == "number" || type == "string" || type == "boolean") << type;
        if (parameter["in"] == "path" && parameter["name"] == "id") {
          EXPECT_EQ(type, "integer");
          EXPECT_EQ(parameter["schema"]["minimum"], 1);
        }
      }
      for (const auto& [status, response] : operation["responses"].items()) {
        if (std::stoi(status) >= 400) {
          EXPECT_EQ(response["content"]["application/json"]["schema"]["$ref"], "#/components/schemas/Error") << status;
        } else if (std::stoi(status) != 101) {
          EXPECT_TRUE(response["content"].contains("application/json")) << status;
        }
      }
    }
  EXPECT_EQ(OperationId(http::verb::get, "/api/runs/{id}/series"), "getRunsByIdSeries");
  EXPECT_EQ(OperationId(http::verb::get, "/api/openapi.json"), "getOpenapiJson");
}

TEST(OpenApiTest, EveryRefResolvesAndEverySchemaIsUsed) {
  const json document = OpenApiDocument("test");
  std::set<std::string> refs;
  CollectRefs(document, refs);
  const json& schemas = document["components"]["schemas"];
  std::set<std::string> used;
  for (const std::string& ref : refs) {
    const std::string prefix = "#/components/schemas/";
    ASSERT_EQ(ref.rfind(prefix, 0), 0u) << ref;
    const std::string name = ref.substr(prefix.size());
    EXPECT_TRUE(schemas.contains(name)) << ref << " does not resolve";
    used.insert(name);
  }
  for (const auto& [name, schema] : schemas.items()) EXPECT_TRUE(used.count(name)) << name << " is never referenced";
  EXPECT_EQ(document["openapi"], "3.1.0");
  EXPECT_EQ(document["components"]["securitySchemes"]["bearerAuth"]["scheme"], "bearer");
  EXPECT_EQ(&OpenApiSchemas(), &OpenApiSchemas()) << "parsed once";
}

TEST(OpenApiTest, TheErrorCodesAreAnEnumAndHealthNeedsNoToken) {
  const json document = OpenApiDocument("test");
  const json& codes = document["components"]["schemas"]["ErrorCode"]["enum"];
  for (const char* code : {"invalid_parameter", "unknown_parameter", "run_not_found", "unauthorized", "storage_full",
                           "too_many_queued", "invalid_scenario"})
    EXPECT_NE(std::find(codes.begin(), codes.end(), code), codes.end()) << code;
  const json& health = document["paths"]["/api/health"]["get"];
  EXPECT_EQ(health["security"], json::array());
  EXPECT_FALSE(health["responses"].contains("401"));
  EXPECT_TRUE(document["paths"]["/api/runs"]["get"]["responses"].contains("401"));
}

}  // namespace
}  // namespace wmrlab

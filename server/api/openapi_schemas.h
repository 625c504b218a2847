#pragma once
// The JSON Schemas (2020-12, as OpenAPI 3.1 takes them) of every request and response body of
// the HTTP API: the `components/schemas` of GET /api/openapi.json. Data, kept apart from the
// route table (server/api/api_routes.cc) and the document builder (server/api/openapi_document.h)
// so that a body's shape is read and changed in one place. tests/interop/openapi.test.mjs checks
// every JSON answer of a real server against them.

#include <nlohmann/json.hpp>

namespace wmrlab {

// name -> schema; every "$ref" inside points at "#/components/schemas/<name>" of this set.
const nlohmann::json& OpenApiSchemas();

}  // namespace wmrlab

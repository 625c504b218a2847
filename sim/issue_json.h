#pragma once
// The one wire shape of a ValidationIssue (sim/validation.h), in every HTTP error body and
// WebSocket error frame (docs/research-api.md "Errors"):
//   {"pointer": "/controller/params/k1", "rule": "must be > 0", "got": "-2",
//    "message": "/controller/params/k1: must be > 0, got -2"}
// "pointer" is "" for the whole document; "got" is the value as compact JSON text, null when
// the field is missing.

#include <vector>

#include <nlohmann/json.hpp>

#include "sim/validation.h"

namespace wmrlab {

nlohmann::json IssueJson(const ValidationIssue& issue);
// IssueJson of each issue, in order.
nlohmann::json IssuesJson(const std::vector<ValidationIssue>& issues);

}  // namespace wmrlab

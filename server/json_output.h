#pragma once
// JSON text the program hands out (stdout, files, later HTTP bodies) must always parse: JSON
// has no NaN or Infinity, and user strings may hold invalid UTF-8.

#include <string>

#include <nlohmann/json.hpp>

namespace wmrlab {

// A copy of `value` with every non-finite number replaced by null.
nlohmann::json NonFiniteAsNull(const nlohmann::json& value);

// NonFiniteAsNull, then dump with invalid UTF-8 replaced by U+FFFD (indent < 0: one line).
std::string DumpJson(const nlohmann::json& value, int indent = -1);

}  // namespace wmrlab

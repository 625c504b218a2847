#pragma once
// A free-text scenario field (a name, a description): a JSON string of valid UTF-8, at most so
// many code points, without control characters. Kept apart from sim/scenario.cc because the
// UTF-8 decoding is its own concern.

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/validation.h"

namespace wmrlab {

// Checks `value` at `pointer`; on success copies it into `target`. `single_line` forbids tab, CR
// and LF as well. Returns false (issues recorded) when the value was rejected.
bool ReadText(const nlohmann::json& value, const std::string& pointer, std::size_t max_length, bool single_line,
              std::string& target, ValidationIssues& issues);

}  // namespace wmrlab

#pragma once
// JSON-Pointer overrides of a scenario document ({"/controller/params/k1": 2}), applied by one
// set of rules everywhere a client's pointer meets a scenario (POST /api/runs, a batch's or
// tuning's base.overrides, batch members and axes, tuning gains, `wmrlab run --set`).
//
// nlohmann-json's operator[] with a json_pointer creates what is missing and resizes an array up
// to the index, so {"/disturbances/100000000": 1} (74 bytes) allocated gigabytes. Here nothing is
// allocated in proportion to a number in the request:
//   - the pointer must be well-formed (RFC 6901: "/"-separated tokens, "~0" and "~1" escapes)
//     and at most kMaxOverridePointerLength characters;
//   - every parent along it must already exist (no objects or arrays are created on the way);
//   - an existing value may be replaced, and an object may gain a new key (presets do not list
//     every parameter; validation then refuses a key that is not a parameter);
//   - an array element may be replaced at an existing index, or appended at exactly its size
//     or "-"; an index past that, with a leading zero, or not a number is refused, as is a
//     pointer that descends through a number, string, boolean or null.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/validation.h"

namespace wmrlab {

inline constexpr std::size_t kMaxOverridesPerRequest = 256;
inline constexpr std::size_t kMaxOverridePointerLength = 512;

// The unescaped reference tokens of `pointer`, or nullopt with `rule` saying what is wrong.
std::optional<std::vector<std::string>> SplitPointer(std::string_view pointer, std::string& rule);

// Sets `value` at `pointer` in `document` under the rules above. Returns the rule broken (the
// document is then unchanged), or nullopt when the value was set.
std::optional<std::string> ApplyPointerOverride(nlohmann::json& document, std::string_view pointer, nlohmann::json value);

// The value at `pointer` when every token leads to an existing value (no appends, no new keys),
// else null with `rule` saying why. Never throws, never allocates beyond the tokens.
const nlohmann::json* FindAtPointer(const nlohmann::json& document, std::string_view pointer, std::string& rule);

// Applies every {"/pointer": value} of `overrides` (which must be an object) to `scenario`.
// Each refusal is an issue at `at` + "/" + the escaped pointer (e.g. /overrides/~1duration)
// naming the pointer and the rule; more than kMaxOverridesPerRequest overrides is one issue at
// `at`. Returns true when every override was applied.
bool ApplyOverrides(nlohmann::json& scenario, const nlohmann::json& overrides, const std::string& at,
                    ValidationIssues& issues);

}  // namespace wmrlab

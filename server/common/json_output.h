#pragma once
// JSON text the program hands out (stdout, files, HTTP bodies, WebSocket frames) must always
// parse: JSON has no NaN or Infinity, and user strings may hold invalid UTF-8.
//
// A number that is not finite (a diverged run's metric or sample) is written as one of the JSON
// strings "NaN", "Infinity" or "-Infinity" -- never as null, which a reader could not tell from
// "absent". JavaScript's Number("NaN") / Number("Infinity") and Python's float("NaN") read them
// back; docs/research-api.md lists the fields that may carry them.

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace wmrlab {

#include <string_view>

// "NaN", "Infinity" or "-Infinity" for a non-finite value (callers check std::isfinite first).
std::string_view NonFiniteText(double value);

// True when `value` holds a non-finite number anywhere.
bool HasNonFinite(const nlohmann::json& value);

// A copy of `value` with every non-finite number replaced by its NonFiniteText string.
nlohmann::json NonFiniteAsText(const nlohmann::json& value);

// The number a value written by this program stands for: a JSON number, or one of the strings
// "NaN", "Infinity", "-Infinity" read back as the non-finite double; nullopt for anything else
// (absent, null, other strings). For readers of stored metrics (compare, golden checks).
std::optional<double> StoredNumber(const nlohmann::json& value);

// NonFiniteAsText, then dump with invalid UTF-8 replaced by U+FFFD (indent < 0: one line).
std::string DumpJson(const nlohmann::json& value, int indent = -1);

}  // namespace wmrlab

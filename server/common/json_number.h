#pragma once
// The JSON number writer of large arrays (a run's series, a live frame's values): one value's
// text written in place, and many values appended into a string sized once. The texts are those
// json_output.h promises: shortest round trip, non-finite values as the strings "NaN",
// "Infinity", "-Infinity".

#include <cstddef>
#include <span>
#include <string>

namespace wmrlab {

// The most characters WriteJsonNumber writes for one value ("-2.2250738585072014e-308" is 24).
inline constexpr std::size_t kMaxJsonNumberChars = 26;

// Writes `value` at `out` (room for kMaxJsonNumberChars) and returns the end: the shortest text
// that reads back to the same double (std::to_chars), "-0.0" for negative zero (to_chars'
// "-0" reads back as the integer 0, so +0, in nlohmann-json and Python), and "NaN",
// "Infinity" or "-Infinity" with their quotes for the non-finite values.
char* WriteJsonNumber(char* out, double value);

// Appends the values as WriteJsonNumber writes them, comma-separated (a comma first unless
// `first`; `first` is cleared once one is written). Writes into `out` resized once for the
// worst case and trimmed after, not through a capacity check per character: most of a large
// JSON series' cost was that per-value overhead, not the digits (bench/bench_store).
void AppendJsonNumberText(std::string& out, std::span<const double> values, bool& first);

}  // namespace wmrlab

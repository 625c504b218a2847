#pragma once
// One text cell of a CSV file the program hands out (samples, series, comparisons), written so
// that a spreadsheet neither splits it nor runs it:
// - RFC 4180 quoting when the text holds a separator, a quote or a line break;
// - formula neutralising: a spreadsheet treats a cell starting with = + - @ (or a tab or CR,
//   which some strip first) as a formula, so a run name such as `=HYPERLINK(...)` would be
//   executed when a researcher opens the comparison. Such a text cell gets a leading ' (the
//   mitigation OWASP describes for CSV injection), which spreadsheets show but do not evaluate.
// Numbers are not text cells: a negative number is written as it is by the callers.

#include <string>
#include <string_view>

namespace wmrlab {

// True when a spreadsheet would read `text` as the start of a formula.
bool LooksLikeFormula(std::string_view text);

// The cell for `text`, neutralised and quoted as above.
std::string CsvTextCell(std::string_view text);

}  // namespace wmrlab

#pragma once
// `wmrlab study --list` and `wmrlab study NAME [--reduced] [--executor local|slurm] [--db FILE |
// --data-dir D] [--workers N] [--out DIR]`: a study file (studies/NAME.json or a path to one;
// docs/studies.md) run headless into the store a server would use, one batch per runs group,
// its report written to DIR (default reports/NAME): report.md, report.tex, report.json and one
// SVG per verdict metric.
//
// Exit status: 0 every verdict equals its expected one (expected_verdict, or
// expected_verdict_reduced with --reduced), 3 some verdict differs, 2 bad input (every problem
// on stderr with its JSON pointer), 1 interrupted (Ctrl-C) or the store failed.

#include <ostream>
#include <span>
#include <string>

namespace wmrlab {

inline constexpr int kExitVerdictDiffers = 3;

int StudyCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err);

}  // namespace wmrlab

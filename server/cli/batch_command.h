#pragma once
// `wmrlab batch batch.json [--data-dir D] [--db FILE] [--workers N] [--quiet]`: runs a batch
// document (docs/research-api.md) headless into the store a server would use, so its runs show
// up in the dashboard afterwards. Progress: a bar redrawn on stderr when it is a terminal, else
// one line per 10 %. The final batch JSON (without members) goes to stdout. Ctrl-C cancels the
// batch (its in-flight members stop, the others never start).
//
// Exit status: 0 every member finished, 1 some did not (diverged, failed, cancelled), 2 bad
// input (every problem listed on stderr, one per line).

#include <ostream>
#include <span>
#include <string>

namespace wmrlab {

int BatchCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err);

}  // namespace wmrlab

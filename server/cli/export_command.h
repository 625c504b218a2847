#pragma once
// `wmrlab export RUN_ID [--format mcap|json] [--data-dir D | --db FILE] [--out FILE|-]`: writes a
// stored run as an MCAP file (server/foxglove/mcap_export.h; for Foxglove, Lichtblick and the
// mcap tools) or as the JSON export document of GET /api/runs/{id}/export, piece by piece, so a
// run of millions of samples is never held whole. The file is written beside its final name and
// renamed into place once complete: an interrupted export never leaves a truncated file there.
// Default output: run-<id>.mcap (or .json) in the current directory; "-" is stdout.
//
// Exit status: 0 written, 1 the export failed (disk full, run deleted meanwhile), 2 bad input
// (unknown option, no such store or run).

#include <ostream>
#include <span>
#include <string>

namespace wmrlab {

int ExportCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err);

}  // namespace wmrlab

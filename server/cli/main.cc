// The wmrlab program: one binary, subcommands chosen from one table.
//   wmrlab serve [--host H] [--port N] [--data-dir D]   the server (dashboard, REST, WebSocket)
//   wmrlab run <scenario.json | preset> ...   one headless run, metrics as JSON on stdout
//   wmrlab batch <batch.json> ...             a batch headless into the store, progress on stderr
//   wmrlab merge --into STORE.db SHARD.db...  a batch's shard files merged into a store
//   wmrlab export RUN_ID [--format mcap|json]  a stored run as an MCAP file or its JSON export
//   wmrlab --help | --version

#include <iostream>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "server/cli/batch_command.h"
#include "server/cli/export_command.h"
#include "server/cli/merge_command.h"
#include "server/cli/run_command.h"
#include "server/cli/serve_command.h"
#include "server/cli/study_command.h"
#include "server/common/version.h"

namespace {

struct Subcommand {
  std::string_view name;
  std::string_view summary;
  int (*run)(std::span<const std::string> args, std::ostream& out, std::ostream& err);
};

// New subcommands (batch, ...) join this table.
constexpr Subcommand kSubcommands[] = {
    {"run", "run one scenario (a JSON file or a preset name) headless; print its metrics as JSON",
     &wmrlab::RunCommand},
    {"batch", "run a batch (grid, random, Latin hypercube, list, Monte Carlo seeds) headless into the store",
     &wmrlab::BatchCommand},
    {"merge", "merge the shard files of a batch (wmrlab batch --shard i/N) into a store", &wmrlab::MergeCommand},
    {"study", "run a paper's claim as a study (studies/NAME.json): its runs, verdict and report; --list shows them", &wmrlab::StudyCommand},
    {"export", "write a stored run as an MCAP file (Foxglove, Lichtblick) or as its JSON export", &wmrlab::ExportCommand},
    {"serve", "serve the dashboard, REST API and live WebSocket on http://127.0.0.1:8080 (runs stored in ./data)",
     &wmrlab::ServeCommand},
};

void PrintUsage(std::ostream& out) {
  out << "usage: wmrlab <command> [arguments]   (wmrlab <command> --help for its options)\n\n"
      << "Simulates wheeled mobile robots under robust tracking controllers.\n\ncommands:\n";
  for (const auto& command : kSubcommands) {
    std::string name(command.name);
    name.resize(std::max<std::size_t>(name.size(), 8), ' ');
    out << "  " << name << "  " << command.summary << "\n";
  }
  out << "\noptions:\n  -h, --help     this text\n  --version      print the version\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) {
    PrintUsage(std::cerr);
    return wmrlab::kExitBadInput;
  }
  const std::string& first = args.front();
  if (first == "-h" || first == "--help" || first == "help") {
    PrintUsage(std::cout);
    return wmrlab::kExitFinished;
  }
  if (first == "--version") {
    std::cout << "wmrlab " << wmrlab::CodeVersion() << "\n";
    return wmrlab::kExitFinished;
  }
  for (const auto& command : kSubcommands) {
    if (first == command.name)
      return command.run(std::span<const std::string>(args).subspan(1), std::cout, std::cerr);
  }
  std::string known;
  for (const auto& command : kSubcommands) known += (known.empty() ? "" : ", ") + std::string(command.name);
  std::cerr << "wmrlab: unknown command '" << first << "' (known: " << known << ")\n";
  PrintUsage(std::cerr);
  return wmrlab::kExitBadInput;
}

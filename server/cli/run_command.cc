#include "server/cli/run_command.h"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <string_view>
#include <utility>

#include "controllers/assembly/simulation_builder.h"
#include "controllers/external/child_process_link.h"
#include "controllers/external/external_controller.h"
#include "server/cli/sample_files.h"
#include "server/common/json_output.h"
#include "server/scenarios/json_file.h"
#include "server/scenarios/preset_directory.h"
#include "server/storage/run_metadata.h"
#include "server/scenarios/presets.h"
#include "server/scenarios/scenario_overrides.h"
#include "server/scenarios/scenario_source.h"
#include "sim/simulator.h"

namespace wmrlab {

namespace {

using nlohmann::json;

constexpr std::string_view kUsage =
    "usage: wmrlab run <scenario.json | preset-name> [--samples FILE.csv|FILE.json] [--set /pointer=value ...]\n"
    "                  [--name NAME] [--tag TAG ...] [--note TEXT] [--controller-cmd \"COMMAND LINE\"]";

struct RunOptions {
  std::string scenario;
  std::string samples;
  std::vector<std::string> overrides;
  std::string controller_command;  // --controller-cmd: starts the external controller
  // --name, --tag (repeatable), --note: the run's labels, bounded as the server bounds them
  // (server/storage/run_metadata.h) and printed with the outcome.
  nlohmann::json labels = nlohmann::json::object();
  bool help = false;
};

// Throws InputError with a usage problem.
RunOptions ParseOptions(std::span<const std::string> args) {
  RunOptions options;
  bool only_positional = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    // Accept both "--samples FILE" and "--samples=FILE".
    auto value_of = [&](std::string_view option) -> std::string {
      if (arg.size() > option.size() && arg.compare(0, option.size(), option) == 0 && arg[option.size()] == '=')
        return arg.substr(option.size() + 1);
      if (i + 1 >= args.size()) throw InputError(std::string(option) + " needs a value");
      return args[++i];
    };
    auto is_option = [&](std::string_view option) {
      return arg == option || (arg.size() > option.size() && arg.compare(0, option.size(), option) == 0 &&
                               arg[option.size()] == '=');
    };
    if (!only_positional && (arg == "-h" || arg == "--help")) {
      options.help = true;
    } else if (!only_positional && arg == "--") {
      only_positional = true;
    } else if (!only_positional && is_option("--samples")) {
      if (!options.samples.empty()) throw InputError("--samples given twice");
      options.samples = value_of("--samples");
      if (options.samples.empty()) throw InputError("--samples needs a file name");
    } else if (!only_positional && is_option("--set")) {
      options.overrides.push_back(value_of("--set"));
    } else if (!only_positional && is_option("--name")) {
      if (options.labels.contains("name")) throw InputError("--name given twice");
      options.labels["name"] = value_of("--name");
    } else if (!only_positional && is_option("--tag")) {
      options.labels["tags"].push_back(value_of("--tag"));
    } else if (!only_positional && is_option("--note")) {
      if (options.labels.contains("note")) throw InputError("--note given twice");
      options.labels["note"] = value_of("--note");
    } else if (!only_positional && is_option("--controller-cmd")) {
      if (!options.controller_command.empty()) throw InputError("--controller-cmd given twice");
      options.controller_command = value_of("--controller-cmd");
      if (options.controller_command.empty()) throw InputError("--controller-cmd needs a command line");
    } else if (!only_positional && arg.size() > 1 && arg[0] == '-') {
      throw InputError("unknown option '" + arg + "' (known: --samples, --set, --name, --tag, --note, --controller-cmd, --help)");
    } else if (options.scenario.empty()) {
      options.scenario = arg;
    } else {
      throw InputError("one scenario per run: got '" + options.scenario + "' and '" + arg + "'");
    }
  }
  if (!options.help && options.scenario.empty()) throw InputError("which scenario? give a JSON file or a preset name");
  RunLabels labels;
  if (auto problem = ParseRunLabels(options.labels, labels))
    throw InputError("--" + std::string(problem->field == "/name" ? "name" : problem->field == "/note" ? "note" : "tag") +
                     ": " + problem->message + ": must be " + problem->rule);
  return options;
}

std::string PresetList(const PresetLibrary& presets) {
  std::string list;
  for (const auto& name : presets.Names()) list += (list.empty() ? "" : ", ") + name;
  return list.empty() ? "none found in " + presets.directory().string() : list;
}

void PrintHelp(std::ostream& out) {
  const PresetLibrary presets(FindPresetsDirectory());
  out << kUsage << "\n\n"
      << "Runs one scenario headless and prints its outcome and metrics as one JSON object on stdout.\n"
      << "A scenario with realtime_factor > 0 is paced; --set /realtime_factor=0 runs it flat out.\n"
      << "Ctrl-C stops the run and still prints what it reached.\n\n"
      << "  <scenario.json>   a scenario file: {name, description, plant, reference, controller,\n"
      << "                    disturbances, sensor_noise, duration, dt, seed, realtime_factor, record}\n"
      << "  <preset-name>     a preset from " << presets.directory().string() << "\n"
      << "                    (" << PresetList(presets) << ")\n"
      << "  --samples FILE    write the recorded samples: .csv (a header row of channel names) or\n"
      << "                    .json ({\"channels\": [...], \"data\": {name: [...]}})\n"
      << "  --set /ptr=value  override one field before validation, e.g. --set /seed=7\n"
      << "                    --set /controller/params/k1=2 (value read as JSON, else as a string)\n"
      << "  --name NAME       the run's name (default: the scenario's), 1 to 200 characters\n"
      << "  --tag TAG         a tag (repeatable; at most 32 of 1 to 64 characters [A-Za-z0-9_.:-])\n"
      << "  --note TEXT       a note (at most 10,000 characters); all three are printed with the outcome\n"
      << "  --controller-cmd \"CMD\"  start CMD (under /bin/sh -c) as the scenario's external controller\n"
      << "                    (controller type \"external\"), speaking the protocol on its stdin/stdout\n"
      << "                    (docs/external-controllers.md); its stderr is kept as the controller log\n"
      << "  -h, --help        this text\n\n"
      << "Exit status: 0 finished, 1 the run ended otherwise (diverged, controller_failed, stopped),\n"
      << "2 bad input or usage (the problems are listed on stderr, one per line).\n";
}

std::atomic<Simulation*> g_running_simulation{nullptr};

extern "C" void StopRunningSimulation(int) {
  // Only an atomic store (RequestStop) is done here: async-signal-safe.
  if (Simulation* simulation = g_running_simulation.load()) simulation->RequestStop();
}

// While alive, SIGINT and SIGTERM stop `simulation` gracefully; a second signal acts as usual
// (SA_RESETHAND), so a stuck run can still be killed.
class StopOnSignal {
 public:
  explicit StopOnSignal(Simulation& simulation) {
    g_running_simulation.store(&simulation);
    struct sigaction action {};
    action.sa_handler = StopRunningSimulation;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &action, &previous_int_);
    sigaction(SIGTERM, &action, &previous_term_);
  }
  ~StopOnSignal() {
    sigaction(SIGINT, &previous_int_, nullptr);
    sigaction(SIGTERM, &previous_term_, nullptr);
    g_running_simulation.store(nullptr);
  }
  StopOnSignal(const StopOnSignal&) = delete;
  StopOnSignal& operator=(const StopOnSignal&) = delete;

 private:
  struct sigaction previous_int_ {};
  struct sigaction previous_term_ {};
};

// The run's scenario: its source (server/scenarios/scenario_source.h) is {"preset": name} or
// {"scenario": the file's JSON}, with the --set assignments as "overrides", so the CLI's --set
// follows the rules of every other door. nullopt when assignments were refused: `refused` then
// holds one message per refused --set, in command-line order. Throws InputError for an unknown
// preset, a file that cannot be read and a preset file that is not JSON.
std::optional<json> SourcedScenarioJson(const RunOptions& options, std::vector<std::string>& refused) {
  std::vector<std::pair<std::size_t, std::string>> ordered;  // (index of the --set, message)
  json overrides = json::object();
  std::map<std::string, std::size_t> assignment_of;  // the issue pointer of an override -> its --set
  for (std::size_t i = 0; i < options.overrides.size(); ++i) {
    const std::string& assignment = options.overrides[i];
    try {
      auto [pointer, value] = ParseAssignment(assignment);
      if (overrides.contains(pointer)) {
        ordered.emplace_back(i, "--set " + assignment + ": " + pointer + " is already set by an earlier --set");
        continue;
      }
      assignment_of["/overrides/" + PointerToken(pointer)] = i;
      overrides[pointer] = std::move(value);
    } catch (const InputError& error) {
      ordered.emplace_back(i, error.what());
    }
  }

  std::optional<PresetLibrary> library;
  json source;
  if (NamesScenarioFile(options.scenario)) {
    source["scenario"] = ReadJsonFile(options.scenario);
  } else {
    library.emplace(FindPresetsDirectory());
    source["preset"] = options.scenario;
  }
  source["overrides"] = std::move(overrides);
  // Unlike the server's loader, a preset file that is not JSON is reported as such (Load throws
  // InputError naming the file), not as an unknown preset.
  const PresetLoader presets = [&library](const std::string& name) -> std::optional<json> {
    if (!library || !library->Contains(name)) return std::nullopt;
    return library->Load(name);
  };
  ValidationIssues issues;
  SourcedScenario sourced = ScenarioFromSource(source, "", presets, issues);
  if (sourced.unknown_preset)
    throw InputError("'" + options.scenario + "' is neither a scenario file nor a known preset (presets: " +
                     PresetList(*library) + ")");
  for (const ValidationIssue& issue : issues.issues()) {
    const auto found = assignment_of.find(issue.pointer);
    if (found == assignment_of.end()) {
      ordered.emplace_back(options.overrides.size(), "--set: " + issue.Message());  // e.g. too many of them
    } else {
      ordered.emplace_back(found->second, "--set " + options.overrides[found->second] + ": " + issue.rule);
    }
  }
  if (!ordered.empty()) {
    std::stable_sort(ordered.begin(), ordered.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (auto& entry : ordered) refused.push_back(std::move(entry.second));
    return std::nullopt;
  }
  return std::move(sourced.scenario);
}

}  // namespace

bool NamesScenarioFile(const std::string& argument) {
  std::error_code code;
  if (argument.find('/') != std::string::npos || std::filesystem::exists(argument, code)) return true;
  std::string extension = std::filesystem::path(argument).extension().string();
  for (char& c : extension) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return extension == ".json";
}

std::pair<std::string, json> ParseAssignment(const std::string& assignment) {
  const auto equals = assignment.find('=');
  if (equals == std::string::npos)
    throw InputError("--set " + assignment + ": expected /pointer=value, e.g. --set /controller/params/k1=2");
  const std::string pointer = assignment.substr(0, equals);
  const std::string text = assignment.substr(equals + 1);
  const std::string where = "--set " + assignment + ": ";
  json value;
  try {
    value = json::parse(text);
  } catch (const json::parse_error&) {
    value = text;  // a bare word: --set /plant/type=diffdrive
  }
  std::string rule;
  if (!SplitPointer(pointer, rule)) throw InputError(where + "'" + pointer + "' " + rule);
  return {pointer, std::move(value)};
}

void ApplyOverride(json& scenario, const std::string& assignment) {
  auto [pointer, value] = ParseAssignment(assignment);
  // The same rules as the API's overrides (server/scenarios/scenario_overrides.h): a typo in a parent is
  // reported rather than silently creating an object the scenario then rejects as unknown.
  if (auto refused = ApplyPointerOverride(scenario, pointer, std::move(value)))
    throw InputError("--set " + assignment + ": " + *refused);
}

json OutcomeJson(const Scenario& scenario, const RunOutcome& outcome) {
  return {{"scenario", scenario.name},        {"seed", scenario.seed},
          {"status", ToString(outcome.status)}, {"message", outcome.message},
          {"end_time", outcome.end_time},      {"steps", outcome.steps},
          {"samples", outcome.samples},        {"wall_seconds", outcome.wall_seconds},
          {"metrics", outcome.metrics}};
}

void BindControllerCommand(const std::string& command_line, Simulation& simulation, const nlohmann::json& scenario) {
  ExternalController* external = ExternalControllerOf(simulation);
  if (!external && command_line.empty()) return;
  if (!external)
    throw InputError("--controller-cmd starts an external controller, but the scenario's controller is \"" +
                     simulation.controller().type() + "\" (use {\"type\": \"external\"})");
  if (command_line.empty())
    throw InputError("the scenario's controller is external: give its command with --controller-cmd \"python3 my_law.py\"");
  external->Bind({[command_line] { return std::make_unique<ChildProcessLink>(command_line); }, 0, scenario, command_line});
}

int ExitCodeOf(RunStatus status) { return status == RunStatus::kFinished ? kExitFinished : kExitRunEndedOtherwise; }

int RunCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err) {
  RunOptions options;
  try {
    options = ParseOptions(args);
  } catch (const InputError& error) {
    err << "wmrlab run: " << error.what() << "\n" << kUsage << "\n";
    return kExitBadInput;
  }
  if (options.help) {
    PrintHelp(out);
    return kExitFinished;
  }

  Scenario scenario;
  std::unique_ptr<Simulation> simulation;
  std::unique_ptr<SampleFileWriter> samples;
  try {
    // Every assignment is tried, so that all the refused ones are reported together (the rules
    // of server/scenarios/scenario_source.h: all problems at once, nothing created on the way).
    std::vector<std::string> refused;
    std::optional<json> document = SourcedScenarioJson(options, refused);
    if (!document) {
      err << "wmrlab run: " << refused.size() << (refused.size() == 1 ? " --set assignment" : " --set assignments")
          << " cannot be applied to " << options.scenario << ":\n";
      for (const auto& message : refused) err << message << "\n";
      return kExitBadInput;
    }
    PreparedRun prepared = PrepareRun(*document);  // validated and built once
    scenario = std::move(prepared.scenario);
    simulation = std::move(prepared.simulation);
    BindControllerCommand(options.controller_command, *simulation, prepared.canonical);
    // Opened before the run so that a bad path costs no simulation time.
    if (!options.samples.empty()) samples = MakeSampleFileWriter(options.samples);
  } catch (const ValidationError& error) {
    const auto& issues = error.issues();
    err << "wmrlab run: " << options.scenario << " is not a valid scenario (" << issues.size()
        << (issues.size() == 1 ? " problem" : " problems") << "):\n";
    for (const auto& issue : issues) err << issue.Message() << "\n";
    return kExitBadInput;
  } catch (const InputError& error) {
    err << "wmrlab run: " << error.what() << "\n";
    return kExitBadInput;
  }

  std::vector<SampleSink*> sinks;
  if (samples) sinks.push_back(samples.get());
  RunOutcome outcome;
  {
    StopOnSignal stop_on_signal(*simulation);
    outcome = simulation->Run(sinks);
  }
  json printed = OutcomeJson(scenario, outcome);
  printed["name"] = options.labels.value("name", scenario.name);
  printed["tags"] = options.labels.value("tags", json::array());
  printed["note"] = options.labels.value("note", std::string());
  out << DumpJson(printed) << std::endl;
  if (samples && !samples->error().empty()) {
    err << "wmrlab run: " << samples->error() << "\n";
    return kExitBadInput;
  }
  if (outcome.status != RunStatus::kFinished)
    err << "wmrlab run: the run ended " << ToString(outcome.status) << " at t = " << outcome.end_time
        << " s: " << outcome.message << "\n";
  return ExitCodeOf(outcome.status);
}

}  // namespace wmrlab

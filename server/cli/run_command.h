#pragma once
// `wmrlab run <scenario.json | preset-name> [--samples FILE.csv|FILE.json] [--set /pointer=value ...]
//   [--name NAME] [--tag TAG ...] [--note TEXT]
//   [--controller-cmd "python3 my_law.py"]` (the command of an external controller: BindControllerCommand)
//
// Runs one scenario headless (paced only if its realtime_factor asks), prints the outcome and
// metrics as one JSON object on one line of stdout, and writes the recorded samples when asked.
// Bad input is reported on stderr, one validation message per line. Ctrl-C stops the run
// within one integration step and still prints what was reached (status "stopped").
//
// Exit status: 0 the run finished, 1 it ended otherwise (diverged, controller_failed,
// stopped), 2 bad input or usage.

#include <iosfwd>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/scenario.h"
#include "sim/simulator.h"
#include "sim/sink.h"

namespace wmrlab {

enum ExitCode : int {
  kExitFinished = 0,
  kExitRunEndedOtherwise = 1,
  kExitBadInput = 2,
};

// `args` are the words after "run".
int RunCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err);

// Parts, exposed for tests and for the batch command to come.

// True when `argument` names a file rather than a preset: it exists, contains '/', or ends in .json.
bool NamesScenarioFile(const std::string& argument);

// One "/pointer=value" word of --set as its pointer and value. The value is read as JSON ("3",
// "true", "[1,2]", "\"text\"") and, when it is not JSON, taken as a bare string
// (--set /controller/type=rmpc). Throws InputError naming the assignment when there is no '='
// or the pointer is malformed. RunCommand hands the pairs to the scenario source
// (server/scenarios/scenario_source.h) as its overrides and reports every refused one.
std::pair<std::string, nlohmann::json> ParseAssignment(const std::string& assignment);

// Applies "/pointer=value" to `scenario` under server/scenarios/scenario_overrides.h's rules
// (nothing is created along the pointer). Throws InputError naming the assignment when the
// pointer is malformed or cannot be set.
void ApplyOverride(nlohmann::json& scenario, const std::string& assignment);

// The object printed on stdout: {"scenario", "seed", "status", "message", "end_time", "steps",
// "samples", "wall_seconds", "metrics"}.
nlohmann::json OutcomeJson(const Scenario& scenario, const RunOutcome& outcome);

int ExitCodeOf(RunStatus status);

// --controller-cmd: hands the simulation's external controller a child process running
// `command_line` (nothing to do for another controller without one). Throws InputError when
// the option and the scenario's controller do not go together.
void BindControllerCommand(const std::string& command_line, Simulation& simulation, const nlohmann::json& scenario);

}  // namespace wmrlab

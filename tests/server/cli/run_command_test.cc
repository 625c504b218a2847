// `wmrlab run` end to end: the built binary (WMRLAB_BINARY) is run as a user would, and its exit
// code, stdout JSON, stderr messages and sample files are checked. --set overrides are also
// tested in-process.

#include "server/cli/run_command.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/scenarios/json_file.h"
#include "fake_external_controller_path.h"  // generated: WMRLAB_FAKE_EXTERNAL_CONTROLLER
#include "wmrlab_binary_path.h"  // generated: WMRLAB_BINARY

extern char** environ;

namespace wmrlab {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::StartsWith;

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

struct Result {
  int exit_code = -1;
  std::string out, err;
};

class RunCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("wmrlab_run_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "presets");
    Write("presets/quick-circle.json", Tracking().dump(2));
    Write("presets/other.json", Tracking().dump());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path Path(const std::string& name) const { return dir_ / name; }
  std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }

  // A short closed-loop run with the built-in unicycle, circle and kanayama.
  static json Tracking() {
    return json::parse(R"({
      "name": "quick circle",
      "plant": {"type": "unicycle", "params": {"initial_pose": [1.6, 0.4, 1.4]}},
      "reference": {"type": "circle", "params": {"center": [0.5, 0.5], "radius": 1, "rate": 0.2}},
      "controller": {"type": "kanayama", "params": {"period": 0.01}},
      "sensor_noise": {"position_std": 0.001},
      "duration": 2, "dt": 0.001, "seed": 3
    })");
  }

  // Runs the binary with `args`, WMRLAB_PRESETS_DIR pointing at the test's presets.
  Result Run(const std::vector<std::string>& args) const {
    std::vector<std::string> words = {WMRLAB_BINARY};
    words.insert(words.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& word : words) argv.push_back(word.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    const std::string out_path = Path("stdout.txt").string(), err_path = Path("stderr.txt").string();
    posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const std::string presets = "WMRLAB_PRESETS_DIR=" + Path("presets").string();
    std::vector<char*> env;
    for (char** e = environ; *e; ++e)
      if (std::string(*e).rfind("WMRLAB_PRESETS_DIR=", 0) != 0) env.push_back(*e);
    env.push_back(const_cast<char*>(presets.c_str()));
    env.push_back(nullptr);
    pid_t pid = 0;
    Result result;
    if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), env.data()) != 0) return result;
    posix_spawn_file_actions_destroy(&actions);
    if (on_spawn_) on_spawn_(pid);
    int status = 0;
    waitpid(pid, &status, 0);
    result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    result.out = ReadText(out_path);
    result.err = ReadText(err_path);
    return result;
  }

  // The one JSON object on stdout (a single line).
  static json Stdout(const Result& result) {
    const auto lines = Lines(result.out);
    EXPECT_EQ(lines.size(), 1u) << result.out;
    return lines.empty() ? json() : json::parse(lines[0]);
  }

  std::filesystem::path dir_;
  std::function<void(pid_t)> on_spawn_;
};

// --- the program ---------------------------------------------------------------------------

TEST_F(RunCommandTest, VersionAndHelp) {
  const Result version = Run({"--version"});
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_THAT(version.out, StartsWith("wmrlab 0.1.0"));
  const Result help = Run({"--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.out, HasSubstr("  run "));
  const Result run_help = Run({"run", "--help"});
  EXPECT_EQ(run_help.exit_code, 0);
  EXPECT_THAT(run_help.out, HasSubstr("--samples FILE"));
  EXPECT_THAT(run_help.out, HasSubstr("other, quick-circle"));  // the presets found
}

TEST_F(RunCommandTest, UsageErrorsExitWithTwo) {
  const struct {
    std::vector<std::string> args;
    const char* message;  // a part of what stderr must say
  } cases[] = {
      {{}, "usage: wmrlab <command>"},
      {{"fly"}, "wmrlab: unknown command 'fly' (known: run"},
      {{"run"}, "which scenario?"},
      {{"run", "quick-circle", "--fast"}, "unknown option '--fast'"},
      {{"run", "quick-circle", "other"}, "one scenario per run"},
      {{"run", "quick-circle", "--samples"}, "--samples needs a value"},
  };
  for (const auto& usage_error : cases) {
    const Result result = Run(usage_error.args);
    EXPECT_EQ(result.exit_code, 2) << usage_error.message;
    EXPECT_THAT(result.err, HasSubstr(usage_error.message));
  }
}

// --- good runs -----------------------------------------------------------------------------

TEST_F(RunCommandTest, RunsAScenarioFileAndPrintsOneJsonObject) {
  const std::string file = Write("scenario.json", Tracking().dump());
  const Result result = Run({"run", file});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(result.err, "");
  const json outcome = Stdout(result);
  EXPECT_EQ(outcome["status"], "finished");
  EXPECT_EQ(outcome["scenario"], "quick circle");
  EXPECT_EQ(outcome["seed"], 3);
  EXPECT_DOUBLE_EQ(outcome["end_time"].get<double>(), 2.0);
  EXPECT_EQ(outcome["steps"], 2000);
  EXPECT_GE(outcome["wall_seconds"].get<double>(), 0.0);
  ASSERT_TRUE(outcome["metrics"].is_object());
  EXPECT_TRUE(outcome["metrics"].contains("errors")) << outcome["metrics"].dump();
  for (const char* key : {"status", "message", "end_time", "steps", "samples", "wall_seconds", "metrics"})
    EXPECT_TRUE(outcome.contains(key)) << key;
}

// --controller-cmd starts the scenario's external controller (controllers/external): here the
// tests' fake, which computes Kanayama's law; the option and the controller type go together.
TEST_F(RunCommandTest, ControllerCmdStartsTheExternalController) {
  json scenario = Tracking();
  scenario["controller"] = {{"type", "external"},
                            {"params", {{"period", 0.01}, {"parameters", {{"k1", 1.0}, {"k2", 4.0}, {"k3", 2.0}}}}}};
  const std::string file = Write("external.json", scenario.dump());
  const std::string fake = std::string(WMRLAB_FAKE_EXTERNAL_CONTROLLER);
  const Result ran = Run({"run", file, "--controller-cmd", fake + " kanayama"});
  EXPECT_EQ(ran.exit_code, 0) << ran.err;
  EXPECT_EQ(Stdout(ran)["status"], "finished");
  const Result gone = Run({"run", file, "--controller-cmd", fake + " exit"});
  EXPECT_EQ(gone.exit_code, 1);
  EXPECT_EQ(Stdout(gone)["status"], "controller_failed");
  EXPECT_THAT(gone.err, ::testing::HasSubstr("controller disconnected at t = 0.5 s"));
  const Result missing = Run({"run", file});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, ::testing::HasSubstr("--controller-cmd"));
  const Result built_in = Run({"run", Write("built-in.json", Tracking().dump()), "--controller-cmd", fake + " kanayama"});
  EXPECT_EQ(built_in.exit_code, 2);
  EXPECT_THAT(built_in.err, ::testing::HasSubstr("\"kanayama\""));
}

TEST_F(RunCommandTest, RunsAPresetByName) {
  const Result result = Run({"run", "quick-circle"});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(Stdout(result)["status"], "finished");
}

TEST_F(RunCommandTest, SameScenarioTwiceGivesTheSameMetrics) {
  const Result first = Run({"run", "quick-circle"});
  const Result second = Run({"run", "quick-circle"});
  json a = Stdout(first), b = Stdout(second);
  a.erase("wall_seconds");
  b.erase("wall_seconds");
  // Solve times are wall-clock measurements; kanayama has none, so everything must agree.
  EXPECT_EQ(a, b);
}

TEST_F(RunCommandTest, WritesCsvSamplesWithAHeaderOfChannelNames) {
  const std::string csv = Path("samples.csv").string();
  const Result result = Run({"run", "quick-circle", "--samples", csv});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  const auto lines = Lines(ReadText(csv));
  ASSERT_GE(lines.size(), 2u);
  EXPECT_THAT(lines[0], StartsWith("t,x,y,theta,u0,u1,x_ref,y_ref,theta_ref,v_ref,omega_ref,x_e,y_e,theta_e"));
  EXPECT_EQ(lines.size() - 1, Stdout(result)["samples"].get<std::size_t>());
  EXPECT_THAT(lines[1], StartsWith("0,1.6,0.4,1.4,"));
  // Every row has as many fields as the header.
  const auto fields = [](const std::string& line) { return std::count(line.begin(), line.end(), ',') + 1; };
  for (const auto& line : lines) ASSERT_EQ(fields(line), fields(lines[0])) << line;
}

TEST_F(RunCommandTest, WritesColumnarJsonSamples) {
  json scenario = Tracking();
  scenario["record"] = {{"rate", 10}, {"channels", {"x", "y", "u0"}}};
  const std::string file = Write("scenario.json", scenario.dump());
  const std::string samples = Path("samples.json").string();
  const Result result = Run({"run", file, "--samples=" + samples});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  const json document = json::parse(ReadText(samples));
  EXPECT_EQ(document["channels"], json({"t", "x", "y", "u0"}));
  EXPECT_EQ(document["data"]["x"].size(), 21u);  // 2 s at 10 Hz, both ends
  EXPECT_EQ(document["data"]["t"].back(), 2.0);
  EXPECT_EQ(Stdout(result)["samples"], 21);
}

TEST_F(RunCommandTest, SetOverridesFieldsBeforeValidation) {
  const Result result = Run({"run", "quick-circle", "--set", "/seed=8", "--set=/duration=0.5", "--set",
                             "/name=\"renamed\"", "--set", "/controller/params/k1=2.5"});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  const json outcome = Stdout(result);
  EXPECT_EQ(outcome["seed"], 8);
  EXPECT_EQ(outcome["scenario"], "renamed");
  EXPECT_EQ(outcome["steps"], 500);
}

TEST_F(RunCommandTest, SetOverridesAScenarioFileLikeAPreset) {
  // A file goes through the same scenario source as a preset: {"scenario": ..., "overrides"}.
  const std::string file = Write("tracking.json", Tracking().dump());
  const Result result = Run({"run", file, "--set", "/seed=9", "--set", "/duration=0.5"});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(Stdout(result)["seed"], 9);
  EXPECT_EQ(Stdout(result)["steps"], 500);
}

TEST_F(RunCommandTest, ASecondSetOfTheSamePointerIsRefused) {
  const Result result = Run({"run", "quick-circle", "--set", "/seed=3", "--set", "/seed=4"});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_THAT(result.err, HasSubstr("1 --set assignment cannot be applied"));
  EXPECT_THAT(result.err, HasSubstr("--set /seed=4: /seed is already set by an earlier --set"));
  EXPECT_TRUE(result.out.empty());
}

// --- runs that end otherwise -----------------------------------------------------------------

TEST_F(RunCommandTest, DivergedRunExitsWithOneAndStillPrintsItsMetrics) {
  json scenario = Tracking();
  scenario["controller"] = json::parse(R"({"type": "open-loop", "params": {"commands": [[0, 0.1, 0], [0.5, 1e300, 0]]}})");
  const std::string file = Write("diverge.json", scenario.dump());
  const std::string csv = Path("diverge.csv").string();
  const Result result = Run({"run", file, "--samples", csv});
  EXPECT_EQ(result.exit_code, 1) << result.err;
  const json outcome = Stdout(result);
  EXPECT_EQ(outcome["status"], "diverged");
  EXPECT_NEAR(outcome["end_time"].get<double>(), 0.501, 1e-9);
  EXPECT_THAT(result.err, HasSubstr("the run ended diverged at t = 0.501 s"));
  // The samples before the divergence are kept, all finite.
  const auto lines = Lines(ReadText(csv));
  ASSERT_GE(lines.size(), 40u);
  EXPECT_THAT(ReadText(csv), ::testing::Not(HasSubstr("inf")));
}

TEST_F(RunCommandTest, InterruptStopsTheRunAndReportsStopped) {
  json scenario = Tracking();
  scenario["duration"] = 600;
  scenario["realtime_factor"] = 1;  // paced: 600 s of wall time unless interrupted
  const std::string file = Write("long.json", scenario.dump());
  on_spawn_ = [](pid_t pid) {
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    kill(pid, SIGINT);
  };
  const auto start = std::chrono::steady_clock::now();
  const Result result = Run({"run", file});
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(30));
  EXPECT_EQ(result.exit_code, 1) << result.err;
  const json outcome = Stdout(result);
  EXPECT_EQ(outcome["status"], "stopped");
  EXPECT_GT(outcome["end_time"].get<double>(), 0.0);
  EXPECT_LT(outcome["end_time"].get<double>(), 600.0);
}

// --- bad input -----------------------------------------------------------------------------

TEST_F(RunCommandTest, InvalidScenarioListsEveryProblemOnePerLine) {
  json scenario = Tracking();
  scenario["duration"] = -1;
  scenario["seed"] = 0.5;
  scenario["controller"]["params"]["k1"] = -2;
  scenario["colour"] = "red";
  const std::string file = Write("bad.json", scenario.dump());
  const Result result = Run({"run", file});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_EQ(result.out, "");
  const auto lines = Lines(result.err);
  ASSERT_EQ(lines.size(), 5u) << result.err;
  EXPECT_EQ(lines[0], "wmrlab run: " + file + " is not a valid scenario (4 problems):");
  EXPECT_THAT(lines, ::testing::Contains("/controller/params/k1: must be > 0, got -2"));
  EXPECT_THAT(lines, ::testing::Contains("/duration: must be in (0, 86400] s, got -1"));
  EXPECT_THAT(lines, ::testing::Contains("/seed: must be an integer in [0, 9007199254740992], got 0.5"));
  EXPECT_THAT(lines, ::testing::Contains(StartsWith("/colour: is not a known key")));
}

TEST_F(RunCommandTest, ASetOverrideIsValidatedLikeTheFile) {
  const Result result = Run({"run", "quick-circle", "--set", "/dt=1"});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_THAT(result.err, HasSubstr("/dt: must be in [1e-05, 0.1] s, got 1"));
  const Result malformed = Run({"run", "quick-circle", "--set", "dt=1"});
  EXPECT_EQ(malformed.exit_code, 2);
  EXPECT_THAT(malformed.err, HasSubstr("must be a JSON pointer starting with /"));
}

TEST_F(RunCommandTest, EveryRefusedSetIsReportedAndNothingIsCreated) {
  // The rules of every scenario source (server/scenarios/scenario_source.h): all problems at
  // once, and a pointer never creates the objects along it.
  const Result result = Run({"run", "quick-circle", "--set", "/controllr/params/k1=2", "--set", "/seed=3", "--set",
                             "/sensor_noise/position_std/x=1", "--set", "dt=1"});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_THAT(result.err, HasSubstr("3 --set assignments cannot be applied"));
  EXPECT_THAT(result.err, HasSubstr("--set /controllr/params/k1=2: the scenario has no key \"controllr\""));
  EXPECT_THAT(result.err, HasSubstr("--set /sensor_noise/position_std/x=1: /sensor_noise/position_std is a number"));
  EXPECT_THAT(result.err, HasSubstr("--set dt=1: 'dt' must be a JSON pointer"));
  EXPECT_TRUE(result.out.empty());
}

TEST_F(RunCommandTest, NotJsonReportsLineAndColumn) {
  const std::string file = Write("broken.json", "{\n  \"name\": \"x\",\n  \"duration\": 10\n  \"dt\": 0.001\n}\n");
  const Result result = Run({"run", file});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_THAT(result.err, HasSubstr(file + ": not valid JSON: parse error at line 4, column 6"));
}

TEST_F(RunCommandTest, UnknownPresetListsTheKnownOnes) {
  const Result result = Run({"run", "quick-square"});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_THAT(result.err,
              HasSubstr("'quick-square' is neither a scenario file nor a known preset (presets: other, quick-circle)"));
}

TEST_F(RunCommandTest, MissingFileIsReported) {
  const Result result = Run({"run", Path("absent.json").string()});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_THAT(result.err, HasSubstr("absent.json: cannot open: No such file or directory"));
}

TEST_F(RunCommandTest, BadSamplesPathFailsBeforeRunning) {
  const Result txt = Run({"run", "quick-circle", "--samples", Path("out.txt").string()});
  EXPECT_EQ(txt.exit_code, 2);
  EXPECT_EQ(txt.out, "");  // nothing ran
  EXPECT_THAT(txt.err, HasSubstr("out.txt: the samples file must end in .csv or .json"));
  const Result nowhere = Run({"run", "quick-circle", "--samples", Path("no/such/out.csv").string()});
  EXPECT_EQ(nowhere.exit_code, 2);
  EXPECT_THAT(nowhere.err, HasSubstr("out.csv: cannot write"));
}

TEST_F(RunCommandTest, ABuildTimeProblemIsAValidationMessage) {
  json scenario = Tracking();
  scenario["record"] = {{"channels", {"x", "speed"}}};
  const std::string file = Write("channels.json", scenario.dump());
  const Result result = Run({"run", file});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_THAT(result.err, HasSubstr("/record/channels/1: must be a channel of this simulation (t, x, y"));
}

// --- --set in-process ------------------------------------------------------------------------

TEST(ApplyOverride, SetsAddsAKeyAndAppends) {
  json scenario = {{"controller", {{"type", "kanayama"}, {"params", json::object()}}},
                   {"disturbances", json::array()},
                   {"record", json::object()}};
  ApplyOverride(scenario, "/controller/params/k1=2");
  ApplyOverride(scenario, "/controller/type=rmpc");  // a bare word is a string
  ApplyOverride(scenario, "/disturbances/-={\"type\": \"sine\", \"params\": {}}");
  ApplyOverride(scenario, "/disturbances/0/params/amplitude=0.5");
  ApplyOverride(scenario, "/record/channels=[\"x\",\"y\"]");
  ApplyOverride(scenario, "/a~1b=true");
  ApplyOverride(scenario, "/expr=1=2");  // only the first '=' separates
  EXPECT_EQ(scenario["controller"]["params"]["k1"], 2);
  EXPECT_EQ(scenario["controller"]["type"], "rmpc");
  EXPECT_EQ(scenario["disturbances"][0], json::parse(R"({"type": "sine", "params": {"amplitude": 0.5}})"));
  EXPECT_EQ(scenario["record"]["channels"], json({"x", "y"}));
  EXPECT_EQ(scenario["a/b"], true);
  EXPECT_EQ(scenario["expr"], "1=2");
}

TEST(ApplyOverride, RefusesWhatCannotBeSet) {
  json scenario = {{"duration", 5}, {"disturbances", json::array({json::object()})}};
  const auto message = [&](const std::string& assignment) {
    try {
      ApplyOverride(scenario, assignment);
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(message("duration"), "--set duration: expected /pointer=value, e.g. --set /controller/params/k1=2");
  EXPECT_EQ(message("duration=3"),
            "--set duration=3: 'duration' must be a JSON pointer starting with /, such as /controller/params/k1");
  EXPECT_EQ(message("/duration/x=3"),
            "--set /duration/x=3: /duration is a number, not an object or array, so the pointer cannot lead through it");
  EXPECT_EQ(message("/disturbances/5=1"),
            "--set /disturbances/5=1: /disturbances is an array of 1 elements: an override replaces an element at 0..0 "
            "or appends one at 1 or -, not at \"5\"");
  EXPECT_EQ(message("/disturbances/100000000=1"),
            "--set /disturbances/100000000=1: /disturbances is an array of 1 elements: an override replaces an element "
            "at 0..0 or appends one at 1 or -, not at \"100000000\"");
  EXPECT_EQ(message("/disturbances/x/type=1"),
            "--set /disturbances/x/type=1: /disturbances is an array of 1 elements and \"x\" is not an index into it "
            "(an index is 0, or digits without a leading zero)");
  EXPECT_EQ(message("/controller/params/k1=2"),  // parents are not created: a typo is reported
            "--set /controller/params/k1=2: the scenario has no key \"controller\" (an override adds a key only at the "
            "end of its pointer)");
  EXPECT_EQ(message("/a~2=1"),
            "--set /a~2=1: '/a~2' must be a well-formed JSON pointer: '~' must be followed by 0 (for ~) or 1 (for /)");
  EXPECT_EQ(scenario["disturbances"].size(), 1u);
  EXPECT_EQ(scenario["duration"], 5);  // untouched by the refusals
}

TEST(NamesScenarioFile, TellsFilesFromPresetNames) {
  EXPECT_TRUE(NamesScenarioFile("my.json"));
  EXPECT_TRUE(NamesScenarioFile("dir/file"));
  EXPECT_TRUE(NamesScenarioFile("./x"));
  EXPECT_FALSE(NamesScenarioFile("rmpc-kinematic"));
}

}  // namespace
}  // namespace wmrlab

// Scenario parsing and validation (sim/scenario.h) against small registries declared here, so
// the rules are checked independently of which plants and controllers exist. Each bad
// scenario starts from a valid one, breaks one thing, and must produce exactly the one message
// expected (pointer, rule and value).

#include "sim/scenario.h"

#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "sim/controller.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using ::testing::ElementsAre;
using ::testing::UnorderedElementsAreArray;

// Registries with a few entries whose schemas exercise every kind of check. The factories are
// never called: parsing only resolves parameters.
struct TestCatalog {
  PlantCatalog plants;
  ReferenceCatalog references;
  DisturbanceCatalog disturbances;
  FactoryTable<Controller, NothingDeclared> controllers;

  TestCatalog() {
    plants.Add({"unicycle", "kinematic test plant",
                ParameterSchema{RealArray("initial_pose", {0, 0, 0}, 3, "m, m, rad", "start pose"),
                                AtLeast(Real("max_speed", 0, "m/s", "0 = none"), 0)},
                nullptr, nullptr});
    references.Add({"circle", "test circle",
                    ParameterSchema{Positive(Real("radius", 1, "m", "radius")), Real("speed", 0.5, "m/s", "speed")},
                    nullptr, nullptr});
    disturbances.Add({"sine", "test sine torque",
                      ParameterSchema{Real("amplitude", 1, "N m", "amplitude"),
                                      Positive(Real("frequency", 1, "Hz", "frequency"))},
                      nullptr, nullptr});
    controllers.Add({"kanayama", "test gains",
                     ParameterSchema{Positive(Real("k1", 1, "1/s", "")), Positive(Real("k2", 1, "1/m^2", "")),
                                     Positive(Real("k3", 1, "1/s", "")), AtLeast(Real("period", 0, "s", ""), 0)},
                     nullptr, nullptr});
    controllers.Add({"mpc", "test counts",
                     ParameterSchema{AtLeast(Integer("horizon", 10, "steps"), 1),
                                     Choice("algorithm", "slsqp", {"slsqp", "cobyla"}, "solver"),
                                     Boolean("warm_start", true, "")},
                     nullptr, nullptr});
  }

  ScenarioCatalog catalog() const {
    return {plants, references, disturbances,
            [this](const json& spec, const std::string& pointer, ValidationIssues& issues) {
              return controllers.ResolveSpec(spec, pointer, issues);
            }};
  }
};

json ValidScenario() {
  return json::parse(R"({
    "name": "circle test",
    "plant": {"type": "unicycle", "params": {"initial_pose": [0.5, 0, 0]}},
    "reference": {"type": "circle", "params": {"radius": 2}},
    "controller": {"type": "kanayama", "params": {"k1": 2}},
    "disturbances": [{"type": "sine", "params": {"amplitude": 0.1}}],
    "sensor_noise": {"position_std": 0.01},
    "duration": 10, "dt": 0.001, "seed": 7, "realtime_factor": 0,
    "record": {"rate": 50, "channels": ["t", "x"]}
  })");
}

class ScenarioTest : public ::testing::Test {
 protected:
  std::vector<std::string> Messages(const json& input) {
    Scenario scenario;
    std::vector<std::string> messages;
    const ValidationIssues issues = ParseScenario(input, registries_.catalog(), scenario);
    for (const auto& issue : issues.issues()) messages.push_back(issue.Message());
    return messages;
  }
  // The valid scenario with the value at `pointer` replaced (or removed when `value` is absent).
  std::vector<std::string> MessagesWith(const std::string& pointer, const json& value) {
    json input = ValidScenario();
    input[json::json_pointer(pointer)] = value;
    return Messages(input);
  }
  Scenario Parse(const json& input) {
    Scenario scenario;
    const ValidationIssues issues = ParseScenario(input, registries_.catalog(), scenario);
    EXPECT_TRUE(issues.empty()) << issues.Message();
    return scenario;
  }

  TestCatalog registries_;
};

TEST_F(ScenarioTest, ValidScenarioParsesWithDefaultsFilled) {
  const Scenario s = Parse(ValidScenario());
  EXPECT_EQ(s.name, "circle test");
  EXPECT_EQ(s.plant.type, "unicycle");
  EXPECT_EQ(s.plant.params["max_speed"], 0);  // default filled
  EXPECT_EQ(s.controller.params["k1"], 2);
  EXPECT_EQ(s.controller.params["k3"], 1);
  ASSERT_EQ(s.disturbances.size(), 1u);
  EXPECT_EQ(s.disturbances[0].params["frequency"], 1);
  EXPECT_DOUBLE_EQ(s.sensor_noise.position_std, 0.01);
  EXPECT_DOUBLE_EQ(s.sensor_noise.heading_std, 0.0);
  EXPECT_DOUBLE_EQ(s.duration, 10);
  EXPECT_EQ(s.seed, 7u);
  EXPECT_DOUBLE_EQ(s.record.rate, 50);
  EXPECT_THAT(s.record.channels, ElementsAre("t", "x"));
}

TEST_F(ScenarioTest, OnlyComponentsAreRequired) {
  const Scenario s = Parse(json::parse(R"({"plant": {"type": "unicycle"}, "reference": {"type": "circle"},
                                           "controller": {"type": "mpc", "params": {}}})"));
  const Scenario defaults;
  EXPECT_EQ(s.name, defaults.name);
  EXPECT_EQ(s.duration, defaults.duration);
  EXPECT_EQ(s.dt, defaults.dt);
  EXPECT_EQ(s.seed, defaults.seed);
  EXPECT_TRUE(s.disturbances.empty());
  EXPECT_EQ(s.controller.params["horizon"], 10);
}

TEST_F(ScenarioTest, CanonicalJsonRoundTrips) {
  const Scenario s = Parse(ValidScenario());
  const json canonical = ToJson(s);
  // Every key is present in the canonical form, defaults included.
  for (const char* key : {"name", "description", "plant", "reference", "controller", "disturbances", "sensor_noise",
                          "duration", "dt", "seed", "realtime_factor", "record", "settling_bands", "metric_options"})
    EXPECT_TRUE(canonical.contains(key)) << key;
  EXPECT_EQ(canonical["controller"]["params"]["k2"], 1);
  EXPECT_EQ(canonical["sensor_noise"]["velocity_std"], 0.0);
  const Scenario again = Parse(canonical);
  EXPECT_EQ(again, s);
  // Through text too (what the store does): doubles survive the dump exactly.
  EXPECT_EQ(Parse(json::parse(canonical.dump())), s);
  EXPECT_EQ(ToJson(again), canonical);
}

TEST_F(ScenarioTest, RoundTripKeepsAwkwardDoublesAndBigSeeds) {
  json input = ValidScenario();
  input["dt"] = 0.1 / 3.0;
  input["duration"] = 1.0 / 7.0;
  input["seed"] = 9007199254740992ULL;  // 2^53, the largest allowed
  input["record"]["rate"] = 0;
  const Scenario s = Parse(input);
  EXPECT_EQ(s.seed, 9007199254740992ULL);
  EXPECT_EQ(Parse(json::parse(ToJson(s).dump())), s);
}

TEST_F(ScenarioTest, SeedMayBeAnyNonNegativeWholeNumber) {
  json input = ValidScenario();
  input["seed"] = 3.0;  // a whole float
  EXPECT_EQ(Parse(input).seed, 3u);
  input["seed"] = 12;  // a signed integer, as JSON built in code holds it
  EXPECT_EQ(Parse(input).seed, 12u);
  input["seed"] = 0;
  EXPECT_EQ(Parse(input).seed, 0u);
}

// --- one broken thing, one message --------------------------------------------------------

TEST_F(ScenarioTest, RejectsNonObject) {
  EXPECT_THAT(Messages(json::array()), ElementsAre("/: a scenario must be a JSON object, got []"));
  EXPECT_THAT(Messages("scenario"), ElementsAre("/: a scenario must be a JSON object, got \"scenario\""));
}

TEST_F(ScenarioTest, RejectsUnknownTopLevelKey) {
  EXPECT_THAT(MessagesWith("/durration", 5),
              ElementsAre("/durration: is not a known key (known: name, description, plant, reference, controller, "
                          "disturbances, sensor_noise, duration, dt, seed, realtime_factor, record, settling_bands, "
                          "metric_options)"));
}

TEST_F(ScenarioTest, RejectsMissingComponents) {
  json input = ValidScenario();
  input.erase("plant");
  input.erase("controller");
  EXPECT_THAT(Messages(input), ElementsAre("/plant: is required: {\"type\": one of unicycle, \"params\": {...}}",
                                           "/controller: is required: {\"type\": ..., \"params\": {...}}"));
}

TEST_F(ScenarioTest, RejectsUnknownPlantType) {
  EXPECT_THAT(MessagesWith("/plant/type", "tank"), ElementsAre("/plant/type: must be one of: unicycle, got \"tank\""));
}

TEST_F(ScenarioTest, RejectsMissingControllerType) {
  EXPECT_THAT(MessagesWith("/controller", json{{"params", json::object()}}),
              ElementsAre("/controller/type: is required (one of: kanayama, mpc)"));
}

TEST_F(ScenarioTest, RejectsUnknownKeyInComponentSpec) {
  EXPECT_THAT(MessagesWith("/reference/parameters", json::object()),
              ElementsAre("/reference/parameters: is not a known key (known: type, params)"));
}

TEST_F(ScenarioTest, RejectsUnknownParameter) {
  EXPECT_THAT(MessagesWith("/controller/params/k4", 1),
              ElementsAre("/controller/params/k4: is not a known parameter (known: k1, k2, k3, period)"));
}

TEST_F(ScenarioTest, RejectsParamsThatAreNotAnObject) {
  EXPECT_THAT(MessagesWith("/controller/params", json::array({1})),
              ElementsAre("/controller/params: must be an object, got [1]"));
}

TEST_F(ScenarioTest, RejectsOutOfRangeGain) {
  EXPECT_THAT(MessagesWith("/controller/params/k1", -2), ElementsAre("/controller/params/k1: must be > 0, got -2"));
}

TEST_F(ScenarioTest, RejectsStringWhereNumberExpected) {
  EXPECT_THAT(MessagesWith("/controller/params/k1", "3"),
              ElementsAre("/controller/params/k1: must be a finite number, got \"3\""));
  EXPECT_THAT(MessagesWith("/duration", "30"), ElementsAre("/duration: must be a number in (0, 86400] s, got \"30\""));
  EXPECT_THAT(MessagesWith("/duration", true), ElementsAre("/duration: must be a number in (0, 86400] s, got true"));
}

TEST_F(ScenarioTest, RejectsFractionWhereIntegerExpected) {
  json input = ValidScenario();
  input["controller"] = {{"type", "mpc"}, {"params", {{"horizon", 0.01}}}};
  EXPECT_THAT(Messages(input), ElementsAre("/controller/params/horizon: must be an integer, got 0.01"));
}

TEST_F(ScenarioTest, RejectsNegativeCount) {
  json input = ValidScenario();
  input["controller"] = {{"type", "mpc"}, {"params", {{"horizon", -5}}}};
  EXPECT_THAT(Messages(input), ElementsAre("/controller/params/horizon: must be >= 1, got -5"));
}

TEST_F(ScenarioTest, RejectsBadChoiceAndBoolean) {
  json input = ValidScenario();
  input["controller"] = {{"type", "mpc"}, {"params", {{"algorithm", "ipopt"}, {"warm_start", 1}}}};
  EXPECT_THAT(Messages(input), ElementsAre("/controller/params/algorithm: must be one of: slsqp, cobyla, got \"ipopt\"",
                                           "/controller/params/warm_start: must be true or false, got 1"));
}

TEST_F(ScenarioTest, RejectsWrongArrayLength) {
  EXPECT_THAT(MessagesWith("/plant/params/initial_pose", json::array({0, 0})),
              ElementsAre("/plant/params/initial_pose: must have exactly 3 elements, got [0,0]"));
}

TEST_F(ScenarioTest, RejectsDurationOutsideItsRange) {
  EXPECT_THAT(MessagesWith("/duration", -1), ElementsAre("/duration: must be in (0, 86400] s, got -1"));
  EXPECT_THAT(MessagesWith("/duration", 0), ElementsAre("/duration: must be in (0, 86400] s, got 0"));
  EXPECT_THAT(MessagesWith("/duration", 86401), ElementsAre("/duration: must be in (0, 86400] s, got 86401"));
}

TEST_F(ScenarioTest, RejectsNonFiniteNumberBuiltInCode) {
  // Text JSON cannot carry NaN, but a scenario assembled in code (or by --set) can.
  EXPECT_THAT(MessagesWith("/duration", std::nan("")), ElementsAre("/duration: must be a number in (0, 86400] s, got null"));
}

TEST_F(ScenarioTest, RejectsDtOutsideItsRange) {
  EXPECT_THAT(MessagesWith("/dt", 1e-6), ElementsAre("/dt: must be in [1e-05, 0.1] s, got 1e-06"));
  EXPECT_THAT(MessagesWith("/dt", 0.5), ElementsAre("/dt: must be in [1e-05, 0.1] s, got 0.5"));
}

TEST_F(ScenarioTest, RejectsTooManySteps) {
  json input = ValidScenario();
  input["duration"] = 86400;
  input["dt"] = 1e-4;
  input["record"]["rate"] = 0;
  EXPECT_THAT(Messages(input), ElementsAre("/duration: must be at most 200000000 integration steps (duration / dt), "
                                           "got 86400 s / 0.0001 s = 864000000 steps"));
}

TEST_F(ScenarioTest, RejectsBadSeeds) {
  const std::string rule = "/seed: must be an integer in [0, 9007199254740992], got ";
  EXPECT_THAT(MessagesWith("/seed", -5), ElementsAre(rule + "-5"));
  EXPECT_THAT(MessagesWith("/seed", 0.01), ElementsAre(rule + "0.01"));
  EXPECT_THAT(MessagesWith("/seed", "3"), ElementsAre(rule + "\"3\""));
  EXPECT_THAT(MessagesWith("/seed", 9007199254740993ULL), ElementsAre(rule + "9007199254740993"));
  EXPECT_THAT(MessagesWith("/seed", 1e300), ElementsAre(rule + "1e+300"));
}

TEST_F(ScenarioTest, ReadsSettlingBandsAndBoundsEach) {
  json input = ValidScenario();
  input["settling_bands"] = {0.1, 0.2, 0.05};
  EXPECT_EQ(Parse(input).settling_bands, (std::vector<double>{0.1, 0.2, 0.05}));
  EXPECT_EQ(ToJson(Parse(input))["settling_bands"], input["settling_bands"]);
  EXPECT_EQ(Parse(ValidScenario()).settling_bands, (std::vector<double>{0.05, 0.05, 0.05, 0.05}));
  const std::string rule = "must be a finite number > 0 (m, or rad for theta_e), got ";
  EXPECT_THAT(MessagesWith("/settling_bands", json::array({0.1, 0, -1, "x"})),
              ElementsAre("/settling_bands/1: " + rule + "0", "/settling_bands/2: " + rule + "-1",
                          "/settling_bands/3: " + rule + "\"x\""));
  EXPECT_THAT(MessagesWith("/settling_bands", 0.1),
              ElementsAre("/settling_bands: must be an array of band widths > 0, got 0.1"));
  EXPECT_THAT(MessagesWith("/settling_bands", std::vector<double>(17, 0.1)),
              ElementsAre("/settling_bands: must have at most 16 entries, got 17 entries"));
}

// Issue 16: the metrics' later start and the sum-over-samples reading, bounded like every number.
TEST_F(ScenarioTest, MetricOptionsAreReadBoundedAndRoundTrip) {
  json input = ValidScenario();
  EXPECT_EQ(Parse(input).metric_options, MetricOptions{});
  input["metric_options"] = {{"start_time", 2.0}, {"sample_period", 1e-3}};
  const Scenario s = Parse(input);
  EXPECT_EQ(s.metric_options.start_time, 2.0);
  EXPECT_EQ(s.metric_options.sample_period, 1e-3);
  EXPECT_EQ(Parse(ToJson(s)), s);
  EXPECT_THAT(MessagesWith("/metric_options", json{{"start_time", -1.0}}),
              ElementsAre(::testing::HasSubstr("/metric_options/start_time: must be in [0, ")));
  EXPECT_THAT(MessagesWith("/metric_options", json{{"sample_period", 2.0}}),
              ElementsAre("/metric_options/sample_period: must be in [0, 1] s, got 2.0"));
  EXPECT_THAT(MessagesWith("/metric_options", json{{"start", 2.0}}),
              ElementsAre(::testing::HasSubstr("/metric_options/start: is not a known key")));
}

TEST_F(ScenarioTest, DescribesEveryFieldOfTheTableInOrder) {
  const json rows = DescribeScenarioFields();
  std::vector<std::string> keys;
  for (const auto& row : rows) keys.push_back(row["key"]);
  EXPECT_EQ(keys, (std::vector<std::string>{"name", "description", "plant", "reference", "controller", "disturbances",
                                            "sensor_noise", "duration", "dt", "seed", "realtime_factor", "record",
                                            "settling_bands", "metric_options"}));
  EXPECT_TRUE(rows[2]["default"].is_null());  // plant is required
  EXPECT_EQ(rows[7]["default"], 30.0);
  EXPECT_EQ(rows[7]["rule"], "in (0, 86400] s");
  EXPECT_EQ(rows[11]["fields"][0]["key"], "rate");
}

TEST_F(ScenarioTest, RejectsRealtimeFactorOutsideItsRange) {
  EXPECT_THAT(MessagesWith("/realtime_factor", 2000),
              ElementsAre("/realtime_factor: must be in [0, 1000] (0 = as fast as possible), got 2000"));
  EXPECT_THAT(MessagesWith("/realtime_factor", -1),
              ElementsAre("/realtime_factor: must be in [0, 1000] (0 = as fast as possible), got -1"));
}

TEST_F(ScenarioTest, RejectsBadNames) {
  EXPECT_THAT(MessagesWith("/name", std::string(201, 'a')),
              ElementsAre("/name: must be at most 200 characters, got 201 characters"));
  // 200 two-byte characters are 400 bytes but 200 characters: accepted.
  std::string greek;
  for (int i = 0; i < 200; ++i) greek += "\xCE\xB8";
  EXPECT_TRUE(MessagesWith("/name", greek).empty());
  EXPECT_THAT(MessagesWith("/name", "a\x01" "b"),
              ElementsAre("/name: must not contain control characters (tab, newline included), got \"a\\u0001b\""));
  EXPECT_THAT(MessagesWith("/name", "two\nlines"),
              ElementsAre("/name: must not contain control characters (tab, newline included), got \"two\\nlines\""));
  EXPECT_THAT(MessagesWith("/name", 5), ElementsAre("/name: must be a string, got 5"));
  EXPECT_THAT(MessagesWith("/name", "bad \xFF byte"),
              ElementsAre("/name: must be valid UTF-8, got \"bad \xEF\xBF\xBD byte\""));
  EXPECT_THAT(MessagesWith("/name", "surrogate \xED\xA0\x80"),
              ElementsAre(::testing::StartsWith("/name: must be valid UTF-8")));
}

TEST_F(ScenarioTest, DescriptionMayHaveLinesButNoOtherControls) {
  EXPECT_TRUE(MessagesWith("/description", "line one\n\tline two").empty());
  EXPECT_THAT(MessagesWith("/description", "bell\x07"),
              ElementsAre("/description: must not contain control characters other than tab and newline, "
                          "got \"bell\\u0007\""));
}

TEST_F(ScenarioTest, RejectsTooManyDisturbances) {
  json list = json::array();
  for (int i = 0; i < 65; ++i) list.push_back({{"type", "sine"}});
  EXPECT_THAT(MessagesWith("/disturbances", list),
              ElementsAre("/disturbances: must have at most 64 entries, got 65 entries"));
  list.erase(list.begin());
  EXPECT_TRUE(MessagesWith("/disturbances", list).empty());
}

TEST_F(ScenarioTest, RejectsDisturbancesThatAreNotAList) {
  EXPECT_THAT(MessagesWith("/disturbances", json{{"type", "sine"}}),
              ElementsAre("/disturbances: must be an array of {\"type\", \"params\"} objects, "
                          "got {\"type\":\"sine\"}"));
}

TEST_F(ScenarioTest, RejectsBadDisturbanceEntry) {
  json input = ValidScenario();
  input["disturbances"].push_back({{"type", "sine"}, {"params", {{"frequency", 0}}}});
  input["disturbances"].push_back({{"type", "gust"}});
  EXPECT_THAT(Messages(input), ElementsAre("/disturbances/1/params/frequency: must be > 0, got 0",
                                           "/disturbances/2/type: must be one of: sine, got \"gust\""));
}

TEST_F(ScenarioTest, RejectsBadSensorNoise) {
  EXPECT_THAT(MessagesWith("/sensor_noise/heading_std", -0.1),
              ElementsAre("/sensor_noise/heading_std: must be >= 0 rad, got -0.1"));
  EXPECT_THAT(MessagesWith("/sensor_noise/position", 0.1),
              ElementsAre("/sensor_noise/position: is not a known key (known: position_std, heading_std, "
                          "velocity_std)"));
  EXPECT_THAT(MessagesWith("/sensor_noise", 0.1),
              ElementsAre("/sensor_noise: must be an object {position_std, heading_std, velocity_std}, got 0.1"));
}

TEST_F(ScenarioTest, RejectsBadRecordSection) {
  EXPECT_THAT(MessagesWith("/record/rates", 10),
              ElementsAre("/record/rates: is not a known key (known: rate, channels)"));
  EXPECT_THAT(MessagesWith("/record/rate", -1),
              ElementsAre("/record/rate: must be >= 0 Hz (0 = one sample per control tick), got -1"));
  EXPECT_THAT(MessagesWith("/record/rate", 2000), ElementsAre("/record/rate: must be <= 1/dt = 1000 Hz, got 2000"));
  EXPECT_THAT(MessagesWith("/record/channels", "x"),
              ElementsAre("/record/channels: must be an array of channel names, got \"x\""));
  EXPECT_THAT(MessagesWith("/record/channels", json::array({"x", 3, "", "x"})),
              ElementsAre("/record/channels/1: must be a channel name (a non-empty string), got 3",
                          "/record/channels/2: must be a channel name (a non-empty string), got \"\"",
                          "/record/channels/3: repeats a channel listed before, got \"x\""));
}

TEST_F(ScenarioTest, RecordRateLimitFollowsDt) {
  json input = ValidScenario();
  input["dt"] = 0.01;
  input["record"]["rate"] = 200;
  EXPECT_THAT(Messages(input), ElementsAre("/record/rate: must be <= 1/dt = 100 Hz, got 200"));
  input["record"]["rate"] = 100;
  EXPECT_TRUE(Messages(input).empty());
}

TEST_F(ScenarioTest, PointerTokensAreEscaped) {
  EXPECT_THAT(MessagesWith("/controller/params/a~1b", 1),
              ElementsAre("/controller/params/a~1b: is not a known parameter (known: k1, k2, k3, period)"));
}

// --- everything at once -------------------------------------------------------------------

TEST_F(ScenarioTest, ListsEveryProblemAtOnce) {
  const json input = json::parse(R"({
    "name": 12,
    "plant": {"type": "unicycle", "params": {"initial_pose": [0, "x", 0], "max_speed": -1}},
    "reference": {"type": "spiral"},
    "controller": {"type": "kanayama", "params": {"k1": -2, "k2": "fast"}, "extra": 1},
    "disturbances": [{"type": "sine", "params": {"frequency": -3}}],
    "sensor_noise": {"position_std": -1, "colour": "pink"},
    "duration": -1, "dt": 1, "seed": -5, "realtime_factor": 1e9,
    "record": {"rate": -2, "channels": [1]},
    "colour": "blue"
  })");
  EXPECT_THAT(Messages(input),
              UnorderedElementsAreArray({
                  "/colour: is not a known key (known: name, description, plant, reference, controller, "
                  "disturbances, sensor_noise, duration, dt, seed, realtime_factor, record, settling_bands, metric_options)",
                  "/name: must be a string, got 12",
                  "/plant/params/initial_pose/1: must be a finite number, got \"x\"",
                  "/plant/params/max_speed: must be >= 0, got -1",
                  "/reference/type: must be one of: circle, got \"spiral\"",
                  "/controller/extra: is not a known key (known: type, params)",
                  "/controller/params/k1: must be > 0, got -2",
                  "/controller/params/k2: must be a finite number, got \"fast\"",
                  "/disturbances/0/params/frequency: must be > 0, got -3",
                  "/sensor_noise/colour: is not a known key (known: position_std, heading_std, velocity_std)",
                  "/sensor_noise/position_std: must be >= 0 m, got -1",
                  "/duration: must be in (0, 86400] s, got -1",
                  "/dt: must be in [1e-05, 0.1] s, got 1",
                  "/seed: must be an integer in [0, 9007199254740992], got -5",
                  "/realtime_factor: must be in [0, 1000] (0 = as fast as possible), got 1000000000.0",
                  "/record/rate: must be >= 0 Hz (0 = one sample per control tick), got -2",
                  "/record/channels/0: must be a channel name (a non-empty string), got 1",
              }));
}

TEST_F(ScenarioTest, MissingControllerResolverIsReported) {
  Scenario scenario;
  const ScenarioCatalog catalog{registries_.plants, registries_.references, registries_.disturbances, nullptr};
  const auto issues = ParseScenario(ValidScenario(), catalog, scenario);
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues.issues()[0].pointer, "/controller");
}

}  // namespace
}  // namespace wmrlab

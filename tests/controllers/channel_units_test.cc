// Every channel a run records carries its SI unit: for each shipped preset (and the controllers
// no preset uses) the built simulation's layout names a unit for every channel, and the
// cascade's prefixed and formation-dmpc's suffixed diagnostics keep their parts' units.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "controllers/cascade_controller.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using nlohmann::json;

json ReadPreset(const std::filesystem::path& path) {
  std::ifstream file(path);
  return json::parse(file);
}

std::vector<std::filesystem::path> PresetFiles() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets"))
    if (entry.path().extension() == ".json") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::map<std::string, std::string> UnitsByName(const ChannelLayout& layout) {
  std::map<std::string, std::string> units;
  for (std::size_t i = 0; i < layout.names.size(); ++i) units[layout.names[i]] = layout.units[i];
  return units;
}

// Fails for each channel of the layout without a unit; returns how many channels it checked.
std::size_t ExpectEveryChannelHasAUnit(const ChannelLayout& layout) {
  EXPECT_EQ(layout.units.size(), layout.names.size());
  for (std::size_t i = 0; i < layout.names.size() && i < layout.units.size(); ++i)
    EXPECT_FALSE(layout.units[i].empty()) << "channel " << layout.names[i] << " has no unit";
  return layout.names.size();
}

TEST(ChannelUnits, EveryChannelOfEveryShippedPresetHasAUnit) {
  const auto files = PresetFiles();
  ASSERT_GE(files.size(), 17u) << "the presets directory lost presets";
  std::size_t channels = 0;
  for (const auto& file : files) {
    SCOPED_TRACE(file.filename().string());
    const auto simulation = BuildSimulation(ParseScenario(ReadPreset(file)));
    channels += ExpectEveryChannelHasAUnit(simulation->layout());
  }
  std::printf("%zu presets, %zu channels, each with a unit\n", files.size(), channels);
}

// The controllers and plant inputs no preset combines: a unit for θ̂1, θ̂2 depends on the input.
TEST(ChannelUnits, ControllersNoPresetUsesDeclareUnitsToo) {
  const json line = {{"type", "line"}, {"params", {{"start", {0.0, 0.0}}, {"heading", 0.0}, {"speed", 0.2}}}};
  const json unicycle = {{"type", "unicycle"}, {"params", json::object()}};
  const json torque_robot = {{"type", "diffdrive"}, {"params", json::object()}};
  const json motor_robot = {{"type", "diffdrive"}, {"params", {{"motors", true}}}};
  const json cases[] = {
      {{"plant", unicycle}, {"controller", {{"type", "heading"}, {"params", json::object()}}}},
      {{"plant", unicycle},
       {"controller", {{"type", "open-loop"}, {"params", {{"commands", {{0.0, 0.1, 0.0}}}}}}}},
      {{"plant", torque_robot}, {"controller", {{"type", "computed-torque"}, {"params", json::object()}}}},
      {{"plant", torque_robot}, {"controller", {{"type", "arfl-pid"}, {"params", json::object()}}}},
      {{"plant", motor_robot}, {"controller", {{"type", "arfl-pid"}, {"params", json::object()}}}},
  };
  std::vector<std::string> theta1_units;
  for (json scenario : cases) {
    SCOPED_TRACE(scenario.dump());
    scenario["reference"] = line;
    scenario["duration"] = 1.0;
    const auto simulation = BuildSimulation(ParseScenario(scenario));
    ExpectEveryChannelHasAUnit(simulation->layout());
    const auto units = UnitsByName(simulation->layout());
    if (units.count("theta1_hat")) theta1_units.push_back(units.at("theta1_hat") + ", " + units.at("theta2_hat"));
  }
  // ν̇ = ξ(ν) + Θ Π u: θ's unit is the acceleration's over the input's (N·m, then V).
  EXPECT_EQ(theta1_units, (std::vector<std::string>{"1/(kg·m), 1/(kg·m²)", "m/(V·s²), rad/(V·s²)"}));
}

TEST(ChannelUnits, TheCascadesPrefixesKeepTheUnitsOfItsParts) {
  const auto simulation =
      BuildSimulation(ParseScenario(ReadPreset(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets/rmpc-cascade.json")));
  const auto units = UnitsByName(simulation->layout());
  const auto& cascade = dynamic_cast<const CascadeController&>(simulation->controller());
  std::size_t checked = 0;
  for (const auto& [prefix, part] :
       {std::pair<std::string, const Controller*>{"outer.", &cascade.outer()}, {"inner.", &cascade.inner()}}) {
    const auto channels = part->diagnostic_channels();
    ASSERT_FALSE(channels.empty()) << prefix;
    for (const ChannelSpec& channel : channels) {
      ASSERT_TRUE(units.count(prefix + channel.name)) << prefix + channel.name;
      EXPECT_EQ(units.at(prefix + channel.name), channel.unit) << prefix + channel.name;
      ++checked;
    }
  }
  EXPECT_EQ(units.at("outer.tube_measure"), "m");
  EXPECT_EQ(units.at("outer.terminal_measure"), "m/s");
  EXPECT_EQ(units.at("inner.v_error"), "m/s");
  EXPECT_EQ(units.at("inner.omega_integral"), "rad");
  EXPECT_EQ(checked, 8u);  // rmpc's 4, computed-torque's 4
  // The outer rmpc's solver channels, with the units it declares.
  EXPECT_EQ(units.at("solve_us"), "µs");
  EXPECT_EQ(units.at("solver_cost"), "1");
}

TEST(ChannelUnits, FormationSuffixesKeepTheUnitsOfEachRobot) {
  const auto simulation =
      BuildSimulation(ParseScenario(ReadPreset(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets/formation-five.json")));
  const auto units = UnitsByName(simulation->layout());
  const std::map<std::string, std::string> per_robot = {{"solve_us", "µs"},
                                                        {"solver_status", "1"},
                                                        {"solver_failed", "1"},
                                                        {"input_set", "1"},
                                                        {"terminal_measure", "m/s"}};
  int robots = 0;
  for (; units.count("solve_us_r" + std::to_string(robots)); ++robots)
    for (const auto& [name, unit] : per_robot) {
      const std::string channel = name + "_r" + std::to_string(robots);
      ASSERT_TRUE(units.count(channel)) << channel;
      EXPECT_EQ(units.at(channel), unit) << channel;
    }
  EXPECT_EQ(robots, 5);
  // The status codes are named where the channel is declared.
  bool described = false;
  for (const ChannelSpec& channel : simulation->controller().diagnostic_channels())
    if (channel.name == "solver_status_r3") described = channel.description.find("nlopt_result") != std::string::npos;
  EXPECT_TRUE(described);
}

}  // namespace
}  // namespace wmrlab

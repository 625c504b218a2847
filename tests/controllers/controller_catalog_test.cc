// The controller catalog's declared needs and the one check that reads them.
#include "controllers/controller_catalog.h"

#include <set>
#include <string>

#include <gtest/gtest.h>

#include "sim/catalog.h"
#include "tests/controllers/closed_loop_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;

PlantPorts PortsOf(const json& plant_spec) { return testing::MakePlant(plant_spec)->ports(); }

TEST(ControllerCatalog, PlantsSayWhatTheyTakeAndMeasure) {
  const PlantPorts unicycle = PortsOf({{"type", "unicycle"}});
  EXPECT_EQ(unicycle.command, kBodyVelocities);
  EXPECT_EQ(unicycle.measured, std::vector<std::string>({kPoseSignal}));
  EXPECT_EQ(PortsOf({{"type", "diffdrive"}}).command, kWheelTorques);
  EXPECT_EQ(PortsOf({{"type", "diffdrive"}}).measured, std::vector<std::string>({kPoseSignal, kVelocitySignal}));
  EXPECT_EQ(PortsOf({{"type", "diffdrive"}, {"params", {{"motors", true}}}}).command, kMotorVoltages);
  EXPECT_EQ(PortsOf({{"type", "velcmd"}, {"params", {{"measure_velocity", false}}}}).measured,
            std::vector<std::string>({kPoseSignal}));
  EXPECT_EQ(PortsOf({{"type", "wmm"}}).command, kJointTorques);
  const json two = {{"robots", {{{"plant", {{"type", "unicycle"}}}},
                                {{"plant", {{"type", "unicycle"}}}, {"leader", 0}, {"distance", 1.0}, {"bearing", 3.0}}}}};
  const PlantPorts group = PortsOf({{"type", "group"}, {"params", two}});
  EXPECT_EQ(group.command, "body velocities per robot");
  EXPECT_EQ(group.measured, std::vector<std::string>({kPoseSignal, kRobotPosesSignal}));
}

// A typo in a controller's needs would refuse every plant: every word must be one a plant says.
TEST(ControllerCatalog, EveryNeedIsInThePlantsWords) {
  const std::set<std::string> commands = {kBodyVelocities, kWheelTorques, kMotorVoltages, kJointTorques,
                                          "body velocities per robot"};
  const std::set<std::string> signals = {kPoseSignal, kVelocitySignal, kJointStateSignal, kEndEffectorSensors,
                                         kRobotPosesSignal};
  for (const auto& [name, entry] : Controllers().entries()) {
    for (const auto& plant : entry.declares.plants) EXPECT_NE(Plants().Find(plant), nullptr) << name << ": " << plant;
    for (const auto& command : entry.declares.commands) EXPECT_TRUE(commands.count(command)) << name << ": " << command;
    for (const auto& signal : entry.declares.measures) EXPECT_TRUE(signals.count(signal)) << name << ": " << signal;
  }
}

TEST(ControllerCatalog, OneCheckReportsEveryUnmetNeedInOneForm) {
  ControllerCatalog::Entry entry;
  entry.name = "test-law";
  entry.declares = {.plants = {"diffdrive"}, .commands = {kWheelTorques}, .measures = {kPoseSignal, kVelocitySignal}};
  const auto blind_motors = testing::MakePlant({{"type", "diffdrive"}, {"params", {{"motors", true}, {"measure_velocity", false}}}});
  EXPECT_EQ(CheckControllerFits(entry, *blind_motors).Message(),
            "/controller/type: must fit the scenario's plant (test-law commands wheel torques; the plant \"diffdrive\" "
            "takes motor voltages), got \"test-law\"\n"
            "/controller/type: must fit the scenario's plant (test-law reads velocity; the plant \"diffdrive\" "
            "measures pose), got \"test-law\"");
  const auto unicycle = testing::MakePlant({{"type", "unicycle"}});
  // A plant it does not drive says only that: its other needs are in that plant's words.
  EXPECT_EQ(CheckControllerFits(entry, *unicycle, "/controller/params/inner/type").Message(),
            "/controller/params/inner/type: must fit the scenario's plant (test-law drives plants diffdrive; the "
            "plant is \"unicycle\"), got \"test-law\"");
  EXPECT_TRUE(CheckControllerFits(entry, *testing::MakePlant({{"type", "diffdrive"}})).empty());
  entry.declares = {};  // asks nothing: fits anything
  EXPECT_TRUE(CheckControllerFits(entry, *unicycle).empty());
}

TEST(ControllerCatalog, TheCatalogJsonCarriesTheNeeds) {
  const json catalog = Controllers().CatalogJson();
  for (const auto& item : catalog) {
    ASSERT_TRUE(item.contains("needs")) << item["name"];
    EXPECT_TRUE(item["needs"].contains("plants")) << item["name"];
  }
  for (const auto& item : Plants().CatalogJson()) EXPECT_FALSE(item.contains("needs")) << item["name"];
}

}  // namespace
}  // namespace wmrlab

#include "sim/group_plant.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "sim/catalog.h"
#include "sim/simulator.h"

namespace wmrlab {
namespace {

nlohmann::json Robot(const nlohmann::json& type, const nlohmann::json& pose) {
  return {{"plant", {{"type", type}, {"params", {{"initial_pose", pose}}}}}};
}

nlohmann::json Follower(const nlohmann::json& type, const nlohmann::json& pose, int leader, double L, double psi) {
  nlohmann::json robot = Robot(type, pose);
  robot["leader"] = leader;
  robot["distance"] = L;
  robot["bearing"] = psi;
  return robot;
}

std::unique_ptr<GroupPlant> MakeGroup(const nlohmann::json& params) {
  ValidationIssues issues;
  const nlohmann::json resolved = Plants().ResolveSpec({{"type", "group"}, {"params", params}}, "/plant", issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  auto plant = Plants().Find("group")->make(resolved["params"]);
  return std::unique_ptr<GroupPlant>(dynamic_cast<GroupPlant*>(plant.release()));
}

ValidationIssues ResolveIssues(const nlohmann::json& params) {
  ValidationIssues issues;
  Plants().ResolveSpec({{"type", "group"}, {"params", params}}, "/plant", issues);
  return issues;
}

bool HasIssueAt(const ValidationIssues& issues, const std::string& pointer) {
  for (const auto& issue : issues.issues())
    if (issue.pointer == pointer) return true;
  return false;
}

TEST(GroupPlant, DefaultsArePaper001sLeaderAndFollower) {
  auto group = MakeGroup(nullptr);
  ASSERT_EQ(group->robot_count(), 2);
  EXPECT_EQ(group->link(1).leader, 0);
  EXPECT_DOUBLE_EQ(group->link(1).distance, 0.5);
  EXPECT_DOUBLE_EQ(group->link(1).bearing, 3 * M_PI / 2);
  const Eigen::VectorXd x = group->InitialState();
  EXPECT_TRUE(group->RobotPose(x, 0).isApprox(Eigen::Vector3d(0, 0, M_PI / 2)));
  EXPECT_TRUE(group->RobotPose(x, 1).isApprox(Eigen::Vector3d(1, -1, M_PI / 2)));
  // ψ + θ_i = 2π: the slot is 0.5 m along +x from the leader, i.e. to its right.
  const Eigen::Vector3d slot = FormationSlot(group->RobotPose(x, 0), group->link(1));
  EXPECT_NEAR(slot.x(), 0.5, 1e-15);
  EXPECT_NEAR(slot.y(), 0.0, 1e-15);
  EXPECT_NEAR(slot.z(), M_PI / 2, 1e-15);
}

TEST(GroupPlant, ChannelsKeepTheLeadsNamesAndPrefixTheOthers) {
  auto group = MakeGroup({{"robots", {Robot("unicycle", {0, 0, 0}), Follower("diffdrive", {-1, 0, 0}, 0, 1.0, M_PI),
                                      Follower("unicycle", {-2, 0, 0}, 1, 1.0, M_PI)}}});
  const std::vector<std::string> states = {"x",    "y",       "theta",   "r1_x", "r1_y", "r1_theta",
                                           "r1_v", "r1_omega", "r2_x", "r2_y", "r2_theta"};
  EXPECT_EQ(group->state_names(), states);
  const std::vector<std::string> inputs = {"u0", "u1", "r1_u0", "r1_u1", "r2_u0", "r2_u1"};
  EXPECT_EQ(group->input_names(), inputs);
  const std::vector<std::string> outputs = {"formation_error_r1", "formation_error_r2", "min_distance"};
  EXPECT_EQ(group->output_names(), outputs);
  EXPECT_EQ(group->state_offset(2), 8);
  EXPECT_EQ(group->input_offset(2), 4);
}

TEST(GroupPlant, DerivativeIsEachRobotsOwn) {
  auto group = MakeGroup({{"robots", {Robot("unicycle", {0.3, -0.2, 0.4}), Follower("diffdrive", {-1, 0.5, 1.0}, 0, 1.0, M_PI)}}});
  Eigen::VectorXd x = group->InitialState();
  x[6] = 0.4;   // r1_v
  x[7] = -0.2;  // r1_omega
  Eigen::VectorXd u(4);
  u << 0.7, -0.3, 1.5, -0.5;
  PlantDisturbance disturbance;
  Eigen::VectorXd dx(group->state_size());
  group->Derivative(0.0, x, u, disturbance, dx);

  const Plant& unicycle = group->robot(0);
  Eigen::VectorXd x0 = x.head(3), u0 = u.head(2), dx0(3);
  unicycle.Derivative(0.0, x0, u0, disturbance, dx0);
  EXPECT_EQ(dx.head(3), dx0);
  const Plant& diffdrive = group->robot(1);
  Eigen::VectorXd x1 = x.segment(3, 5), u1 = u.tail(2), dx1(5);
  diffdrive.Derivative(0.0, x1, u1, disturbance, dx1);
  EXPECT_EQ(dx.segment(3, 5), dx1);
  EXPECT_NEAR(dx[0], 0.7 * std::cos(0.4), 1e-15);
  EXPECT_NEAR(dx[2], -0.3, 1e-15);
}

TEST(GroupPlant, ObservesEveryPoseWithItsOwnNoise) {
  // Two robots at the same pose: without noise the same reading, with noise different draws.
  auto group = MakeGroup({{"robots", {Robot("unicycle", {1, 2, 0.5}), Follower("unicycle", {1, 2, 0.5}, 0, 0.5, M_PI)}}});
  const Eigen::VectorXd x = group->InitialState();
  Observation clean;
  group->Observe(0.0, x, SensorNoise{}, 0, clean);
  ASSERT_EQ(clean.extra.size(), 6);
  EXPECT_EQ(clean.extra.head<3>(), clean.extra.tail<3>());
  EXPECT_EQ(clean.pose, clean.extra.head<3>());

  SensorNoise noise;
  noise.position_std = 0.01;
  noise.stream = NoiseStream(7, 1);
  Observation first, again;
  group->Observe(0.0, x, noise, 3, first);
  group->Observe(0.0, x, noise, 3, again);
  EXPECT_EQ(first.extra, again.extra);  // reproducible for an observation number
  EXPECT_GT(std::fabs(first.extra[0] - first.extra[3]), 1e-6);  // but each robot draws its own
  EXPECT_EQ(first.pose, first.extra.head<3>());
}

TEST(GroupPlant, FormationErrorAndMinimumDistance) {
  auto group = MakeGroup({{"robots", {Robot("unicycle", {0, 0, M_PI / 2}), Follower("unicycle", {1, -1, M_PI / 2}, 0, 0.5, 3 * M_PI / 2),
                                      Follower("unicycle", {0.3, 0.4, 0}, 0, 0.5, M_PI)}}});
  const Eigen::VectorXd x = group->InitialState();
  double out[3];
  group->Outputs(0.0, x, out);
  // Follower 1: slot [0.5, 0], robot [1, −1]: √(0.25 + 1).
  EXPECT_NEAR(out[0], std::sqrt(1.25), 1e-15);
  // Follower 2: slot 0.5 m behind a leader heading +y, [0, −0.5]; robot [0.3, 0.4].
  EXPECT_NEAR(out[1], std::hypot(0.3, 0.9), 1e-15);
  // Closest pair: lead and robot 2, 0.5 m apart.
  EXPECT_NEAR(out[2], 0.5, 1e-15);
}

TEST(GroupPlant, RefusesCyclesUnknownKeysAndNestedGroups) {
  const ValidationIssues issues = ResolveIssues(
      {{"robots", {Robot("unicycle", {0, 0, 0}), Follower("unicycle", {1, 0, 0}, 1, 0.5, M_PI),
                   {{"plant", {{"type", "group"}}}, {"leader", 0}, {"speed", 1}},
                   Follower("unicycle", {1, 0, 0}, 0, -0.5, M_PI)}}});
  EXPECT_TRUE(HasIssueAt(issues, "/plant/params/robots/1/leader")) << issues.Message();
  EXPECT_TRUE(HasIssueAt(issues, "/plant/params/robots/2/plant/type")) << issues.Message();
  EXPECT_TRUE(HasIssueAt(issues, "/plant/params/robots/2/speed")) << issues.Message();
  EXPECT_TRUE(HasIssueAt(issues, "/plant/params/robots/3/distance")) << issues.Message();
  EXPECT_TRUE(HasIssueAt(ResolveIssues({{"robots", {Robot("unicycle", {0, 0, 0})}}}), "/plant/params/robots"));
  EXPECT_TRUE(HasIssueAt(ResolveIssues({{"robots", {Robot("unicycle", {0, 0, 0}), 3}}}), "/plant/params/robots/1"));
}

TEST(GroupPlant, TakesUpTo32RobotsAndNamesTheBoundBeyond) {
  // A line of robots, each 0.5 m behind the previous one.
  const auto line = [](int count) {
    nlohmann::json robots = nlohmann::json::array({Robot("unicycle", {0, 0, 0})});
    for (int k = 1; k < count; ++k) robots.push_back(Follower("unicycle", {-0.5 * k, 0, 0}, k - 1, 0.5, M_PI));
    return nlohmann::json{{"robots", robots}};
  };
  EXPECT_TRUE(ResolveIssues(line(20)).empty()) << ResolveIssues(line(20)).Message();
  EXPECT_TRUE(ResolveIssues(line(32)).empty()) << ResolveIssues(line(32)).Message();
  const ValidationIssues too_many = ResolveIssues(line(33));
  ASSERT_TRUE(HasIssueAt(too_many, "/plant/params/robots")) << too_many.Message();
  EXPECT_NE(too_many.Message().find("between 2 and 32"), std::string::npos) << too_many.Message();
  EXPECT_EQ(MakeGroup(line(32))->robot_count(), 32);
}

TEST(GroupPlant, LeaderDefaultsToThePreviousRobot) {
  nlohmann::json third = Robot("unicycle", {-2, 0, 0});
  auto group = MakeGroup({{"robots", {Robot("unicycle", {0, 0, 0}), Robot("unicycle", {-1, 0, 0}), third}}});
  EXPECT_EQ(group->link(1).leader, 0);
  EXPECT_EQ(group->link(2).leader, 1);
}

}  // namespace
}  // namespace wmrlab

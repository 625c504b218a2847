#include "sim/references.h"

#include <cmath>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "sim/catalog.h"

namespace wmrlab {
namespace {

using nlohmann::json;

std::unique_ptr<Reference> Make(const std::string& type, const json& params) {
  const auto* entry = References().Find(type);
  EXPECT_NE(entry, nullptr) << type;
  ValidationIssues issues;
  const json resolved = References().ResolveSpec({{"type", type}, {"params", params}}, "/reference", issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return entry->make(resolved["params"]);
}

ValidationIssues Problems(const std::string& type, const json& params) {
  ValidationIssues issues;
  References().ResolveSpec({{"type", type}, {"params", params}}, "/reference", issues);
  return issues;
}

// Checks at time t that the reference's reported derivatives agree with central differences of
// its own pose, velocity and speed/turn rate, and that θ_r, v_r, ω_r agree with the path.
// Piecewise references (curvature jumps) skip the differences that straddle a jump.
void ExpectConsistentAt(const Reference& reference, double t, bool piecewise, const std::string& label) {
  constexpr double h = 1e-5;
  const ReferencePoint before = reference.At(t - h), now = reference.At(t), after = reference.At(t + h);
  SCOPED_TRACE(label + " at t = " + std::to_string(t));
  EXPECT_DOUBLE_EQ(now.t, t);
  const bool straddles_jump = piecewise && (before.omega != after.omega || before.v != after.v);
  const double scale = 1.0 + now.velocity.norm() + now.acceleration.norm() + std::fabs(now.omega);

  // Position -> velocity: position is C¹ everywhere, even across curvature jumps.
  const Eigen::Vector3d pose_rate = (after.pose - before.pose) / (2 * h);
  EXPECT_NEAR(pose_rate.x(), now.velocity.x(), 1e-6 * scale);
  EXPECT_NEAR(pose_rate.y(), now.velocity.y(), 1e-6 * scale);
  // Heading -> turn rate, unwrapped: a 2π jump would show up here as a huge rate.
  if (!straddles_jump) {
    EXPECT_NEAR(pose_rate.z(), now.omega, 1e-6 * scale);
    const Eigen::Vector2d accel = (after.velocity - before.velocity) / (2 * h);
    EXPECT_NEAR(accel.x(), now.acceleration.x(), 1e-5 * scale);
    EXPECT_NEAR(accel.y(), now.acceleration.y(), 1e-5 * scale);
    EXPECT_NEAR((after.v - before.v) / (2 * h), now.dv, 1e-5 * scale);
    EXPECT_NEAR((after.omega - before.omega) / (2 * h), now.domega, 1e-5 * scale);
  } else {
    // Heading is still continuous across the jump.
    EXPECT_LT(std::fabs(after.pose.z() - before.pose.z()), 2 * h * (std::fabs(before.omega) + std::fabs(after.omega)) + 1e-12);
  }

  // Speed and heading are the path's.
  const double speed = now.velocity.norm();
  EXPECT_NEAR(std::fabs(now.v), speed, 1e-12 * scale);
  if (speed > 1e-9) {
    const double path_direction = std::atan2(now.velocity.y(), now.velocity.x());
    const double expected = now.v >= 0 ? path_direction : path_direction + M_PI;
    EXPECT_NEAR(WrapAngle(now.pose.z() - expected), 0.0, 1e-9);
    const double curvature_rate =
        (now.velocity.x() * now.acceleration.y() - now.velocity.y() * now.acceleration.x()) / (speed * speed);
    EXPECT_NEAR(now.omega, curvature_rate, 1e-9 * scale);
  }
}

// Dense sampling: the pose never jumps by more than the reference's own rates allow.
void ExpectContinuous(const Reference& reference, double duration, const std::string& label) {
  constexpr double step = 1e-3;
  ReferencePoint previous = reference.At(0.0);
  for (double t = step; t <= duration; t += step) {
    const ReferencePoint now = reference.At(t);
    const double max_speed = std::max(std::fabs(previous.v), std::fabs(now.v));
    const double max_rate = std::max(std::fabs(previous.omega), std::fabs(now.omega));
    ASSERT_LE((now.pose.head<2>() - previous.pose.head<2>()).norm(), 1.001 * max_speed * step + 1e-12)
        << label << " at t = " << t;
    ASSERT_LE(std::fabs(now.pose.z() - previous.pose.z()), 1.001 * max_rate * step + 1e-12) << label << " at t = " << t;
    previous = now;
  }
}

struct Case {
  std::string type;
  json params;
  double duration;
  bool piecewise;
};

std::vector<Case> AllCases() {
  return {
      {"unicycle", json::object(), 200.0, false},
      {"unicycle", {{"initial_pose", {1.0, -2.0, 3.0}}, {"v", 0.7}, {"omega", -0.9}}, 30.0, false},
      {"unicycle", {{"v", 0.5}, {"omega", 0.0}}, 30.0, false},
      {"unicycle", {{"v", -0.3}, {"omega", 0.2}}, 30.0, false},
      {"line", {{"start", {1.0, 2.0}}, {"heading", -2.5}, {"speed", 0.4}}, 20.0, false},
      {"circle", json::object(), 300.0, false},
      {"circle", {{"center", {-1.0, 2.0}}, {"radius", 0.5}, {"rate", -0.8}, {"phase", 1.0}}, 30.0, false},
      {"sine", json::object(), 400.0, false},
      {"sine", {{"origin", {0.5, -0.5}}, {"speed", 0.3}, {"amplitude", 0.8}, {"frequency", 1.3}}, 30.0, false},
      {"rectangle", json::object(), 90.0, true},
      {"rectangle", {{"width", 1.0}, {"height", 3.0}, {"corner_radius", 0.5}, {"speed", 0.5}, {"clockwise", true}}, 40.0, true},
      {"figure-eight", json::object(), 150.0, false},
      {"figure-eight", {{"center", {1.0, 1.0}}, {"size", 2.0}, {"period", 20.0}}, 50.0, false},
      {"waypoints", json::object(), 50.0, true},
      {"waypoints", {{"points", {{0.0, 0.0}, {1.0, 0.1}, {1.1, 1.0}, {-1.0, 0.9}, {-1.0, -1.0}}}, {"speed", 0.5},
                     {"corner_radius", 0.4}}, 20.0, true},
  };
}

TEST(References, EveryTypeIsRegisteredAndItsDefaultsResolve) {
  for (const std::string type : {"unicycle", "line", "circle", "sine", "rectangle", "figure-eight", "waypoints"}) {
    ASSERT_NE(References().Find(type), nullptr) << type;
    EXPECT_TRUE(Problems(type, nullptr).empty()) << type << ": " << Problems(type, nullptr).Message();
    EXPECT_EQ(Make(type, json::object())->type(), type);
  }
}

TEST(References, DerivativesAgreeWithFiniteDifferences) {
  for (const auto& c : AllCases()) {
    const auto reference = Make(c.type, c.params);
    const std::string label = c.type + " " + c.params.dump();
    // Irregular times so no check lands exactly on a segment joint by construction.
    for (double t = 0.013; t < c.duration; t += c.duration / 157.3) ExpectConsistentAt(*reference, t, c.piecewise, label);
  }
}

TEST(References, PoseIsContinuousAndHeadingUnwrapped) {
  for (const auto& c : AllCases()) ExpectContinuous(*Make(c.type, c.params), c.duration, c.type + " " + c.params.dump());
}

TEST(References, UnicycleIsPaper000ReferenceInClosedForm) {
  const auto reference = Make("unicycle", json::object());
  const ReferencePoint start = reference->At(0.0);
  EXPECT_NEAR((start.pose - Eigen::Vector3d(0, 0, M_PI / 3)).norm(), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(start.v, 0.015);
  EXPECT_DOUBLE_EQ(start.omega, 0.04);
  // A circle of radius v/ω about the point left of the start pose.
  const double radius = 0.015 / 0.04;
  const Eigen::Vector2d center = radius * Eigen::Vector2d(-std::sin(M_PI / 3), std::cos(M_PI / 3));
  for (double t : {1.0, 10.0, 77.7, 157.0}) {
    const ReferencePoint p = reference->At(t);
    EXPECT_NEAR((p.pose.head<2>() - center).norm(), radius, 1e-12);
    EXPECT_NEAR(p.pose.z(), M_PI / 3 + 0.04 * t, 1e-12);
  }
  // The series branch for tiny turns joins the closed form smoothly.
  const auto almost_straight = Make("unicycle", {{"v", 1.0}, {"omega", 1e-7}});
  const auto straight = Make("unicycle", {{"v", 1.0}, {"omega", 0.0}});
  for (double t : {1.0, 100.0, 999.0, 2000.0}) {
    const Eigen::Vector2d a = almost_straight->At(t).pose.head<2>(), b = straight->At(t).pose.head<2>();
    // The lateral drift of a 1e-7 rad/s turn is v ω t²/2.
    const double drift = 0.5 * 1e-7 * t * t;
    EXPECT_NEAR((a - b).norm(), drift, 1e-3 * drift + 1e-12) << t;
  }
}

TEST(References, CircleIsPaper002Circle) {
  const auto reference = Make("circle", json::object());
  for (double t : {0.0, 3.0, 40.0, 125.6}) {
    const ReferencePoint p = reference->At(t);
    EXPECT_NEAR(p.pose.x(), 0.5 + std::cos(0.05 * t), 1e-14);
    EXPECT_NEAR(p.pose.y(), 0.5 + std::sin(0.05 * t), 1e-14);
    EXPECT_NEAR(p.v, 0.05, 1e-15);
    EXPECT_NEAR(p.omega, 0.05, 1e-15);
  }
  // Clockwise: heading is the polar angle minus π/2.
  const auto clockwise = Make("circle", {{"rate", -0.5}, {"phase", 0.3}});
  EXPECT_NEAR(clockwise->At(2.0).pose.z(), 0.3 - 1.0 - M_PI_2, 1e-14);
  EXPECT_EQ(Problems("circle", {{"rate", 0}}).Message(),
            "/reference/params/rate: must be non-zero (a circle needs motion to have a heading), got 0");
}

TEST(References, SineIsPaper000TwoTimeScaleReference) {
  const auto reference = Make("sine", json::object());
  const double w = M_PI / 180.0;
  for (double t : {0.0, 45.0, 90.0, 200.0}) {
    const ReferencePoint p = reference->At(t);
    EXPECT_NEAR(p.pose.x(), t, 1e-12);
    EXPECT_NEAR(p.pose.y(), std::sin(w * t), 1e-14);
    EXPECT_NEAR(p.pose.z(), std::atan(w * std::cos(w * t)), 1e-14);  // paper 000's θ_r
  }
}

TEST(References, RectangleStaysOnTheRoundedRectangleAndGainsOneTurnPerLap) {
  const double width = 2.0, height = 1.0, radius = 0.2, speed = 0.2;
  const auto reference = Make("rectangle", {{"center", {1.0, 2.0}}});
  const double perimeter = 2 * (width - 2 * radius) + 2 * (height - 2 * radius) + 2 * M_PI * radius;
  const double lap = perimeter / speed;
  const ReferencePoint start = reference->At(0.0), one_lap = reference->At(lap);
  EXPECT_NEAR((start.pose.head<2>() - Eigen::Vector2d(1.0, 1.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((one_lap.pose.head<2>() - start.pose.head<2>()).norm(), 0.0, 1e-9);
  EXPECT_NEAR(one_lap.pose.z() - start.pose.z(), 2 * M_PI, 1e-9);
  EXPECT_NEAR(reference->At(3 * lap).pose.z(), 6 * M_PI, 1e-9);
  int on_arcs = 0;
  for (double t = 0; t < 2 * lap; t += 0.01) {
    const ReferencePoint p = reference->At(t);
    // Distance to the rectangle shrunk by the radius is the radius exactly (rounded-rectangle boundary).
    const Eigen::Vector2d local = p.pose.head<2>() - Eigen::Vector2d(1.0, 2.0);
    const Eigen::Vector2d outside(std::max(std::fabs(local.x()) - (0.5 * width - radius), 0.0),
                                  std::max(std::fabs(local.y()) - (0.5 * height - radius), 0.0));
    EXPECT_NEAR(outside.norm(), radius, 1e-9) << t;
    // ω_r is 0 on the sides and speed / radius on the corners, nothing between.
    const bool on_arc = std::fabs(p.omega - speed / radius) < 1e-12;
    EXPECT_TRUE(on_arc || p.omega == 0.0) << t << " " << p.omega;
    on_arcs += on_arc;
    EXPECT_DOUBLE_EQ(p.v, speed);
  }
  // The corners take 2πr of the perimeter.
  EXPECT_NEAR(on_arcs * 0.01 / (2 * lap), 2 * M_PI * radius / perimeter, 0.01);
  EXPECT_EQ(Problems("rectangle", {{"corner_radius", 0.6}}).Message(),
            "/reference/params/corner_radius: must be <= half the shorter side (0.500000 m), got 0.6");
}

TEST(References, FigureEightClosesEveryPeriodWithoutNetTurn) {
  const auto reference = Make("figure-eight", {{"size", 1.5}, {"period", 30.0}});
  const ReferencePoint start = reference->At(0.0);
  EXPECT_NEAR(start.pose.norm() - M_PI / 4, 0.0, 1e-12);  // at the centre, heading north-east
  for (int k = 1; k <= 5; ++k) {
    const ReferencePoint p = reference->At(30.0 * k);
    EXPECT_NEAR((p.pose - start.pose).norm(), 0.0, 1e-9) << k;
  }
  double lowest = 1e9, highest = -1e9, min_speed = 1e9;
  for (double t = 0; t < 30.0; t += 0.01) {
    const ReferencePoint p = reference->At(t);
    lowest = std::min(lowest, p.pose.z());
    highest = std::max(highest, p.pose.z());
    min_speed = std::min(min_speed, p.v);
    EXPECT_LE(std::fabs(p.pose.x()), 1.5 + 1e-12);
    EXPECT_LE(std::fabs(p.pose.y()), 0.75 + 1e-12);
  }
  // The heading swings through [−5π/4, π/4] and back: a continuous range wider than 2π would mean a wrap.
  EXPECT_NEAR(lowest, -5 * M_PI / 4, 1e-3);
  EXPECT_NEAR(highest, M_PI / 4, 1e-3);
  EXPECT_GT(min_speed, 0.0);
}

TEST(References, WaypointsFilletTheCornersAndHoldTheLastPoint) {
  // Legs 2, 2, 2 with right-angle left turns; fillet radius 0.5 fits.
  const json params = {{"points", {{0.0, 0.0}, {2.0, 0.0}, {2.0, 2.0}, {0.0, 2.0}}}, {"speed", 0.5}, {"corner_radius", 0.5}};
  const auto reference = Make("waypoints", params);
  const double length = 6.0 - 4 * 0.5 + 2 * (M_PI / 2) * 0.5;
  const double arrival = length / 0.5;
  EXPECT_NEAR((reference->At(0.0).pose - Eigen::Vector3d(0, 0, 0)).norm(), 0.0, 1e-15);
  const ReferencePoint almost = reference->At(arrival - 1e-9), end = reference->At(arrival + 1.0);
  EXPECT_NEAR((almost.pose - Eigen::Vector3d(0, 2, M_PI)).norm(), 0.0, 1e-8);
  EXPECT_NEAR((end.pose - Eigen::Vector3d(0, 2, M_PI)).norm(), 0.0, 1e-12);
  EXPECT_EQ(end.v, 0.0);
  EXPECT_EQ(end.omega, 0.0);
  EXPECT_EQ(end.velocity.norm(), 0.0);
  EXPECT_EQ(reference->At(1e6).pose, end.pose);
  // The path cuts each corner by r(√2 − 1): its nearest approach to (2, 0) is that far.
  double nearest = 1e9;
  for (double t = 0; t < arrival; t += 1e-3)
    nearest = std::min(nearest, (reference->At(t).pose.head<2>() - Eigen::Vector2d(2, 0)).norm());
  EXPECT_NEAR(nearest, 0.5 * (std::sqrt(2.0) - 1.0), 1e-6);

  // A short leg shrinks the fillet to fit: half of the 0.2 m leg for a right angle is r = 0.1.
  const auto tight = Make("waypoints", {{"points", {{0.0, 0.0}, {1.0, 0.0}, {1.0, 0.2}}}, {"speed", 0.1}, {"corner_radius", 1.0}});
  double max_rate = 0;
  for (double t = 0; t < 20; t += 1e-3) max_rate = std::max(max_rate, tight->At(t).omega);
  EXPECT_NEAR(max_rate, 0.1 / 0.1, 1e-9);
}

TEST(References, WaypointsValidationNamesEveryProblem) {
  EXPECT_EQ(Problems("waypoints", {{"points", {{0.0, 0.0}}}}).Message(),
            "/reference/params/points: must hold at least two points, got [[0.0,0.0]]");
  const ValidationIssues issues =
      Problems("waypoints", {{"points", {{0.0, 0.0}, {1.0, 0.0}, {1.0, 0.0}, {1.0, 1.0}, {1.0, 0.0}, {0.0, 0.0, 1.0}}}});
  EXPECT_EQ(issues.Message(), "/reference/params/points/5: must be a point [x, y], got [0.0,0.0,1.0]");
  EXPECT_EQ(Problems("waypoints", {{"points", {{0.0, 0.0}, {1.0, 0.0}, {1.0, 0.0}, {1.0, 1.0}, {1.0, 0.0}}}}).Message(),
            "/reference/params/points/2: must differ from the previous point, got [1.0,0.0]\n"
            "/reference/params/points/3: must not make the path turn back on itself (turn must be < 179 degrees), "
            "got [1.0,1.0]");
  EXPECT_EQ(Problems("waypoints", {{"points", {{0.0, "a"}, {1.0, 0.0}}}, {"speed", -1}}).Message(),
            "/reference/params/points/0/1: must be a finite number, got \"a\"\n"
            "/reference/params/speed: must be > 0, got -1");
}

}  // namespace
}  // namespace wmrlab

// The `sequence` reference: a trajectory that changes shape mid-run (paper 004).
#include <cmath>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "sim/catalog.h"

namespace wmrlab {
namespace {

using nlohmann::json;

std::unique_ptr<Reference> MakeSequence(const json& params) {
  ValidationIssues issues;
  const json resolved = References().ResolveSpec({{"type", "sequence"}, {"params", params}}, "/reference", issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return References().Find("sequence")->make(resolved["params"]);
}

const json kLineCircleSine = {
    {"segments",
     {{{"duration", 10.0}, {"reference", {{"type", "line"}, {"params", {{"start", {1.0, 2.0}}, {"heading", 0.5}, {"speed", 0.3}}}}}},
      {{"duration", 12.0},
       {"reference", {{"type", "circle"}, {"params", {{"center", {5.0, 5.0}}, {"radius", 1.5}, {"rate", -0.25}}}}}},
      {{"duration", 5.0},
       {"reference", {{"type", "sine"}, {"params", {{"speed", 0.4}, {"amplitude", 0.5}, {"frequency", 0.5}}}}}}}}};

TEST(SequenceReference, FirstSegmentIsUsedAsGiven) {
  const auto sequence = MakeSequence(kLineCircleSine);
  for (double t : {0.0, 3.0, 9.99}) {
    const ReferencePoint p = sequence->At(t);
    EXPECT_NEAR(p.pose.x(), 1.0 + 0.3 * t * std::cos(0.5), 1e-12);
    EXPECT_NEAR(p.pose.y(), 2.0 + 0.3 * t * std::sin(0.5), 1e-12);
    EXPECT_DOUBLE_EQ(p.pose.z(), 0.5);
    EXPECT_DOUBLE_EQ(p.t, t);
  }
}

TEST(SequenceReference, PositionAndHeadingAreContinuousAtEveryJoint) {
  const auto sequence = MakeSequence(kLineCircleSine);
  for (double joint : {10.0, 22.0}) {
    const ReferencePoint before = sequence->At(joint - 1e-9), after = sequence->At(joint);
    EXPECT_LT((after.pose.head<2>() - before.pose.head<2>()).norm(), 1e-8) << joint;
    EXPECT_NEAR(after.pose.z(), before.pose.z(), 1e-8) << joint;
    // The path direction after the joint is the heading before it.
    EXPECT_NEAR(std::atan2(after.velocity.y(), after.velocity.x()), WrapAngle(before.pose.z()), 1e-8);
  }
  // The shape changes: speed 0.3 on the line, 0.375 on the circle (1.5 · 0.25), turning clockwise.
  EXPECT_NEAR(sequence->At(15.0).v, 0.375, 1e-12);
  EXPECT_NEAR(sequence->At(15.0).omega, -0.25, 1e-12);
  EXPECT_NEAR(sequence->At(5.0).omega, 0.0, 1e-12);
}

TEST(SequenceReference, LaterSegmentsAreRigidMotionsOfTheirReference) {
  // Inside a segment, the reported derivatives agree with differences of the pose and the speed,
  // curvature and their rates are those of the untransformed segment; the last runs on past its end.
  const auto sequence = MakeSequence(kLineCircleSine);
  ValidationIssues issues;
  const auto sine = References().Find("sine")->make(
      References().ResolveSpec({{"type", "sine"}, {"params", {{"speed", 0.4}, {"amplitude", 0.5}, {"frequency", 0.5}}}},
                               "/r", issues)["params"]);
  constexpr double h = 1e-5;
  for (double t : {13.0, 18.5, 23.0, 26.0, 40.0}) {
    const ReferencePoint before = sequence->At(t - h), now = sequence->At(t), after = sequence->At(t + h);
    const Eigen::Vector3d rate = (after.pose - before.pose) / (2 * h);
    EXPECT_NEAR(rate.x(), now.velocity.x(), 1e-7) << t;
    EXPECT_NEAR(rate.y(), now.velocity.y(), 1e-7) << t;
    EXPECT_NEAR(rate.z(), now.omega, 1e-7) << t;
    EXPECT_NEAR(((after.velocity - before.velocity) / (2 * h) - now.acceleration).norm(), 0.0, 1e-6) << t;
    if (t > 22.0) {
      const ReferencePoint local = sine->At(t - 22.0);
      EXPECT_NEAR(now.v, local.v, 1e-12);
      EXPECT_NEAR(now.omega, local.omega, 1e-12);
      EXPECT_NEAR(now.dv, local.dv, 1e-12);
      EXPECT_NEAR(now.domega, local.domega, 1e-12);
    }
  }
}

TEST(SequenceReference, DefaultsResolveAndBadSegmentsAreAllReported) {
  EXPECT_NE(MakeSequence(json::object()), nullptr);
  ValidationIssues issues;
  References().ResolveSpec(
      {{"type", "sequence"},
       {"params",
        {{"segments",
          {{{"duration", 0.0}, {"reference", {{"type", "line"}}}},
           {{"reference", {{"type", "spiral"}}}},
           {{"duration", 3.0}, {"reference", {{"type", "circle"}, {"params", {{"radius", -1.0}}}}}, {"speed", 1}}}},
         {"extra", 1}}}},
      "/reference", issues);
  const std::string message = issues.Message();
  for (const std::string pointer :
       {"/reference/params/segments/0/duration", "/reference/params/segments/1/duration",
        "/reference/params/segments/1/reference/type", "/reference/params/segments/2/reference/params/radius",
        "/reference/params/segments/2/speed", "/reference/params/extra"})
    EXPECT_NE(message.find(pointer), std::string::npos) << pointer << " in " << message;
  ValidationIssues empty;
  References().ResolveSpec({{"type", "sequence"}, {"params", {{"segments", json::array()}}}}, "/reference", empty);
  EXPECT_NE(empty.Message().find("/reference/params/segments"), std::string::npos);
}

}  // namespace
}  // namespace wmrlab

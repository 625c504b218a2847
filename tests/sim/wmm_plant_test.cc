#include "sim/wmm_plant.h"

#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "sim/catalog.h"
#include "sim/integrator.h"
#include "sim/involute_helix_reference.h"

namespace wmrlab {
namespace {

using nlohmann::json;

std::unique_ptr<Plant> MakeWmm(const json& overrides = json::object()) {
  ValidationIssues issues;
  const json resolved = Plants().ResolveSpec({{"type", "wmm"}, {"params", overrides}}, "/plant", issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return Plants().Find("wmm")->make(resolved["params"]);
}

const WmmPlant& AsWmm(const std::unique_ptr<Plant>& plant) { return dynamic_cast<const WmmPlant&>(*plant); }

struct Configuration {
  Eigen::Vector3d pose;
  double theta1, theta2;
  Vector4 rates;
};

Configuration RandomConfiguration(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), elevation(-1.4, 1.4), rate(-3.0, 3.0), position(-5, 5);
  return {{position(rng), position(rng), angle(rng)}, angle(rng), elevation(rng), {rate(rng), rate(rng), rate(rng), rate(rng)}};
}

TEST(WmmModel, ReducedInertiaIsSymmetricPositiveDefinite) {
  const WmmModel model{WmmGeometry{}};
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const Configuration c = RandomConfiguration(rng);
    WmmTerms terms;
    model.Evaluate(c.pose, c.theta1, c.theta2, c.rates, terms);
    EXPECT_LT((terms.mass - terms.mass.transpose()).norm(), 1e-12 * terms.mass.norm());
    const Eigen::SelfAdjointEigenSolver<Matrix4> eigen(terms.mass);
    EXPECT_GT(eigen.eigenvalues().minCoeff(), 1e-5) << "trial " << trial;
    // Rotating the whole robot about z changes nothing: M̃ does not depend on the heading.
    WmmTerms turned;
    model.Evaluate({c.pose.x(), c.pose.y(), c.pose.z() + 1.0}, c.theta1, c.theta2, c.rates, turned);
    EXPECT_LT((turned.mass - terms.mass).norm(), 1e-12);
  }
}

TEST(WmmModel, InertiaRateMinusTwiceCoriolisIsSkewSymmetric) {
  const WmmModel model{WmmGeometry{}};
  std::mt19937 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    const Configuration c = RandomConfiguration(rng);
    WmmTerms terms, ahead, behind;
    model.Evaluate(c.pose, c.theta1, c.theta2, c.rates, terms);
    // dM̃/dt along the motion by central differences (φ̇ from the wheel rates, θ̇_1, θ̇_2).
    const double phi_rate = model.PlatformVelocity(c.rates[0], c.rates[1])[1], h = 1e-6;
    model.Evaluate({c.pose.x(), c.pose.y(), c.pose.z() + h * phi_rate}, c.theta1 + h * c.rates[2],
                   c.theta2 + h * c.rates[3], c.rates, ahead);
    model.Evaluate({c.pose.x(), c.pose.y(), c.pose.z() - h * phi_rate}, c.theta1 - h * c.rates[2],
                   c.theta2 - h * c.rates[3], c.rates, behind);
    const Matrix4 mass_rate = (ahead.mass - behind.mass) / (2 * h);
    const Matrix4 n = mass_rate - 2.0 * terms.coriolis;
    EXPECT_LT((n + n.transpose()).norm(), 1e-6 * (1.0 + terms.coriolis.norm())) << "trial " << trial << "\n" << n;
    // And the Coriolis term is not trivially zero (the test would pass for C̃ = Ṁ/2 = 0 otherwise).
    if (trial == 0) {
      EXPECT_GT(terms.coriolis.norm(), 1e-3);
    }
  }
}

TEST(WmmModel, UnconstrainedChristoffelMatrixGivesSkewSymmetry) {
  const WmmModel model{WmmGeometry{}};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> rate(-2, 2);
  const Configuration c = RandomConfiguration(rng);
  Eigen::Matrix<double, 7, 1> pdot;
  for (int i = 0; i < 7; ++i) pdot[i] = rate(rng);
  Matrix7 mass, coriolis, ahead, behind, unused;
  model.Unconstrained(c.pose.z(), c.theta1, c.theta2, pdot, mass, coriolis);
  const double h = 1e-6;
  model.Unconstrained(c.pose.z() + h * pdot[2], c.theta1 + h * pdot[5], c.theta2 + h * pdot[6], pdot, ahead, unused);
  model.Unconstrained(c.pose.z() - h * pdot[2], c.theta1 - h * pdot[5], c.theta2 - h * pdot[6], pdot, behind, unused);
  const Matrix7 n = (ahead - behind) / (2 * h) - 2.0 * coriolis;
  EXPECT_LT((n + n.transpose()).norm(), 1e-6);
}

TEST(WmmPlant, EnergyIsConservedWithoutTorqueGravityAndFriction) {
  auto plant = MakeWmm({{"gravity", 0.0}, {"initial_rates", {2.0, -1.0, 1.5, 0.8}}, {"initial_q", {0, 0, 0.3, 0.4}},
                        {"wall_x", 1e3}});
  Eigen::VectorXd x = plant->InitialState();
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  const PlantDisturbance none;
  const double energy0 = plant->KineticEnergy(x);
  ASSERT_GT(energy0, 0.01);
  Rk4Workspace w;
  w.Resize(x.size());
  auto f = [&](double t, const Eigen::VectorXd& s, Eigen::VectorXd& dx) { plant->Derivative(t, s, u, none, dx); };
  double max_drift = 0;
  for (int k = 0; k < 3000; ++k) {
    Rk4Step(f, k * 1e-3, 1e-3, x, w);
    max_drift = std::max(max_drift, std::fabs(plant->KineticEnergy(x) - energy0));
  }
  EXPECT_LT(max_drift / energy0, 1e-8);
  // The motion is not trivial: the arm swung and the platform turned.
  EXPECT_GT(std::fabs(x[5] - 0.3), 0.5);
  EXPECT_GT(std::fabs(x[2]), 0.5);
}

TEST(WmmPlant, GravityPullsLinkTwoDown) {
  auto plant = MakeWmm();
  Eigen::VectorXd x = plant->InitialState(), dx(17);
  plant->Derivative(0, x, Eigen::VectorXd::Zero(4), PlantDisturbance{}, dx);
  EXPECT_LT(dx[10], -1.0);  // θ̈_2 < 0 with the arm horizontal
}

TEST(WmmPlant, ContactForceIsZeroBeforeTheWallAndOpposesPenetrationAfterIt) {
  auto plant = MakeWmm();
  const WmmPlant& wmm = AsWmm(plant);
  const Eigen::Vector3d no_disturbance = Eigen::Vector3d::Zero();
  const WmmContact before = wmm.Contact({1.99, 0.3, 0.3}, {0.5, 0, 0}, no_disturbance);
  EXPECT_FALSE(before.in_contact);
  EXPECT_EQ(before.force.norm(), 0.0);
  const WmmContact after = wmm.Contact({2.01, 0.3, 0.3}, {0.5, 0, 0}, no_disturbance);
  EXPECT_TRUE(after.in_contact);
  EXPECT_NEAR(after.force.x(), -(500.0 * 0.01 + 20.0 * 0.5), 1e-9);
  EXPECT_NEAR(after.penetration, 0.01, 1e-12);
  // Withdrawing fast, the wall does not pull.
  const WmmContact leaving = wmm.Contact({2.001, 0.3, 0.3}, {-1.0, 0, 0}, no_disturbance);
  EXPECT_FALSE(leaving.in_contact);
  EXPECT_EQ(leaving.force.norm(), 0.0);
  // In contact the disturbance is replaced by the wall; outside it the disturbance acts.
  const Eigen::Vector3d disturbance(5, 4, 3);
  EXPECT_EQ(wmm.Contact({1.5, 0, 0}, {0, 0, 0}, disturbance).force, disturbance);
  EXPECT_EQ(wmm.Contact({2.01, 0, 0}, {0, 0, 0}, disturbance).force.y(), 0.0);

  // Dynamics: an end effector pushed into the wall decelerates in x; away from it, it does not.
  const Eigen::Vector3d ee0 = wmm.model().EndEffector(Eigen::Vector3d::Zero(), 0, 0);
  for (const double wall : {ee0.x() - 0.01, ee0.x() + 0.5}) {
    auto pushed = MakeWmm({{"wall_x", wall}, {"gravity", 0.0}, {"initial_rates", {4.0, 4.0, 0, 0}}});
    const WmmPlant& p = AsWmm(pushed);
    Vector4 qddot;
    Eigen::Vector3d acceleration, force;
    p.Accelerations(pushed->InitialState(), Vector4::Zero(), Eigen::Vector3d::Zero(), qddot, acceleration, force);
    if (wall < ee0.x()) {
      EXPECT_LT(force.x(), 0.0);
      EXPECT_LT(acceleration.x(), -0.1);
    } else {
      EXPECT_EQ(force.x(), 0.0);
      EXPECT_NEAR(acceleration.x(), 0.0, 1e-9);
    }
  }
}

TEST(WmmPlant, SensorsReportEndEffectorAndNoisyForce) {
  auto plant = MakeWmm({{"force_noise_std", 0.5}, {"initial_q", {0, 0, 0.28, 0}}});
  Eigen::VectorXd x = plant->InitialState();
  x[14] = 3.0;  // force sensor state
  SensorNoise noise;
  noise.stream = NoiseStream(1, 2);
  Observation obs;
  double sum = 0, sum_sq = 0;
  const int n = 2000;
  for (int k = 0; k < n; ++k) {
    plant->Observe(0, x, noise, static_cast<std::uint64_t>(k), obs);
    const double e = obs.extra[kObservationForce] - 3.0;
    sum += e;
    sum_sq += e * e;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.05);
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.5, 0.05);
  const Eigen::Vector3d ee = obs.extra.segment<3>(kObservationEe);
  EXPECT_NEAR(ee.x(), 0.145 + 0.11 * std::cos(0.28), 1e-12);
  EXPECT_NEAR(ee.y(), 0.11 * std::sin(0.28), 1e-12);
  EXPECT_NEAR(ee.z(), 0.31, 1e-12);
}

TEST(WmmPlant, ForceDisturbancesRouteToTheEndEffector) {
  // The paper's disturbance is three sines with target "force"; seeded Gaussian noise is the
  // gaussian disturbance with the same target.
  ValidationIssues issues;
  const json sine = Disturbances().ResolveSpec(
      {{"type", "sine"}, {"params", {{"target", "force"}, {"channel", 1}, {"amplitude", 4.0}, {"frequency", 0.8 * M_PI}, {"phase", M_PI / 2}}}},
      "/disturbances/0", issues);
  const json noise = Disturbances().ResolveSpec(
      {{"type", "gaussian"}, {"params", {{"target", "force"}, {"weights", {1.0, 1.0, 1.0}}, {"std", 0.5}, {"hold", 0.01}}}},
      "/disturbances/1", issues);
  ASSERT_TRUE(issues.empty()) << issues.Message();
  const auto cosine = Disturbances().Find("sine")->make(sine["params"], 1, 0);
  const auto gaussian = Disturbances().Find("gaussian")->make(noise["params"], 1, 1);
  PlantDisturbance d;
  cosine->AddTo(0.25, d);
  EXPECT_NEAR(d.force.y(), 4.0 * std::cos(0.8 * M_PI * 0.25), 1e-12);
  EXPECT_EQ(d.force.x(), 0.0);
  EXPECT_EQ(d.torque.norm(), 0.0);
  PlantDisturbance n1, n2;
  gaussian->AddTo(0.5, n1);
  gaussian->AddTo(0.5, n2);
  EXPECT_GT(n1.force.norm(), 0.0);
  EXPECT_EQ(n1.force, n2.force);  // a pure function of t for the seed
  d.Clear();
  EXPECT_EQ(d.force.norm(), 0.0);
}

TEST(InvoluteHelixReference, StartsAtRestAtItsStartAndIsConsistent) {
  InvoluteHelixParams p;
  const InvoluteHelixReference reference(p);
  const ReferencePoint start = reference.At(0);
  ASSERT_EQ(start.extra.size(), kReferenceEeSize);
  EXPECT_NEAR((start.extra.head<3>() - p.start).norm(), 0.0, 1e-12);
  EXPECT_NEAR(start.extra.segment<3>(3).norm(), 0.0, 1e-12);
  EXPECT_NEAR(start.pose.z(), p.start_heading, 1e-12);
  // Velocity and acceleration are the derivatives of position and velocity.
  for (const double t : {0.5, 3.0, 12.0, 18.4}) {
    const double h = 1e-5;
    const ReferencePoint a = reference.At(t - h), b = reference.At(t + h), m = reference.At(t);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR((b.extra[i] - a.extra[i]) / (2 * h), m.extra[3 + i], 1e-6);
      EXPECT_NEAR((b.extra[3 + i] - a.extra[3 + i]) / (2 * h), m.extra[6 + i], 1e-5);
    }
    EXPECT_NEAR((b.pose.z() - a.pose.z()) / (2 * h), m.omega, 1e-6);
    EXPECT_NEAR(std::atan2(m.velocity.y(), m.velocity.x()), WrapAngle(m.pose.z()), 1e-9);
  }
  // The preset's path reaches past the wall at x = 2 m near t = 18.5 s and not before 17 s.
  double first_past = -1;
  for (int k = 0; k <= 2500; ++k) {
    if (reference.At(k * 0.01).extra[0] >= 2.0) {
      first_past = k * 0.01;
      break;
    }
  }
  EXPECT_GT(first_past, 17.0);
  EXPECT_LT(first_past, 19.0);
}

}  // namespace
}  // namespace wmrlab

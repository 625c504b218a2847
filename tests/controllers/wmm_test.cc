// Paper 003 on the wmm: the EKF against a textbook Kalman filter, the joint reference against
// the forward kinematics, and pid / smc / dcic closing the loop on the wmm-helix presets with
// our measured ranking (the preset descriptions quote these figures).

#include <cmath>
#include <cstring>
#include <map>
#include <random>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "controllers/numerics/extended_kalman_filter.h"
#include "controllers/models/wmm_joint_reference.h"
#include "sim/involute_helix_reference.h"
#include "sim/wmm_plant.h"
#include "tests/controllers/scenario_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::RecordedRun;

TEST(ExtendedKalmanFilter, MatchesTheKalmanFilterOnALinearSystem) {
  // A damped oscillator with a constant bias, position and bias-free velocity measured.
  const int n = 3, m = 2;
  const double h = 0.01;
  Eigen::MatrixXd a(n, n), hm(m, n), q = 1e-4 * Eigen::MatrixXd::Identity(n, n), r(m, m);
  a << 1, h, 0, -4 * h, 1 - 0.2 * h, h, 0, 0, 1;
  hm << 1, 0, 0, 0, 1, 0;
  r << 0.01, 0, 0, 0.04;
  Eigen::VectorXd x_true(n), x_kf = Eigen::VectorXd::Zero(n);
  x_true << 1.0, 0.0, 0.3;
  Eigen::MatrixXd p_kf = Eigen::MatrixXd::Identity(n, n);
  ExtendedKalmanFilter ekf(n, m);
  ekf.Reset(x_kf, p_kf);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  double error_kf = 0, error_raw = 0;
  for (int k = 0; k < 500; ++k) {
    x_true = a * x_true;
    Eigen::VectorXd z = hm * x_true;
    z[0] += 0.1 * noise(rng);
    z[1] += 0.2 * noise(rng);
    // Textbook filter, standard covariance update.
    x_kf = a * x_kf;
    p_kf = a * p_kf * a.transpose() + q;
    const Eigen::MatrixXd s = hm * p_kf * hm.transpose() + r;
    const Eigen::MatrixXd gain = p_kf * hm.transpose() * s.inverse();
    x_kf += gain * (z - hm * x_kf);
    p_kf = (Eigen::MatrixXd::Identity(n, n) - gain * hm) * p_kf;
    // The EKF with the linear model's f, F, h, H.
    ekf.Predict(a * ekf.state(), a, q);
    ASSERT_TRUE(ekf.Update(z, hm * ekf.state(), hm, r));
    ASSERT_LT((ekf.state() - x_kf).norm(), 1e-9) << "step " << k;
    ASSERT_LT((ekf.covariance() - p_kf).norm(), 1e-9) << "step " << k;
    if (k >= 100) {
      error_kf += std::pow(ekf.state()[0] - x_true[0], 2);
      error_raw += std::pow(z[0] - x_true[0], 2);
    }
  }
  EXPECT_LT(error_kf, 0.5 * error_raw);  // and it filters
}

TEST(ExtendedKalmanFilter, RefusesAnUpdateWithoutPositiveDefiniteInnovation) {
  ExtendedKalmanFilter ekf(2, 1);
  ekf.Reset(Eigen::VectorXd::Zero(2), Eigen::MatrixXd::Zero(2, 2));
  Eigen::MatrixXd hm(1, 2);
  hm << 1, 0;
  EXPECT_FALSE(ekf.Update(Eigen::VectorXd::Ones(1), Eigen::VectorXd::Zero(1), hm, Eigen::MatrixXd::Zero(1, 1)));
  EXPECT_EQ(ekf.state().norm(), 0.0);
}

TEST(WmmJointReference, ForwardKinematicsOfTheJointReferenceIsTheEndEffectorReference) {
  const WmmGeometry geometry;
  const WmmModel model(geometry);
  const InvoluteHelixReference helix{InvoluteHelixParams{}};
  const double h = 1e-3;
  WmmJointReference ik(geometry, 0.0, h);
  ik.Reset(0.0, 0.0, 0.0);
  // Integrate the platform along the wheel references; its arm then must put the end effector
  // on the helix (the reference is only a reference if the robot can follow it).
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();
  double worst = 0;
  for (int k = 0; k <= 20000; ++k) {
    const JointReference& r = ik.Update(helix.At(k * h));
    ASSERT_TRUE(r.valid);
    const Eigen::Vector3d ee = model.EndEffector(pose, r.q[2], r.q[3]);
    worst = std::max(worst, (ee - r.ee).norm());
    EXPECT_LT((pose - r.platform_pose).head<2>().norm(), 1e-3) << "t = " << k * h;
    const Eigen::Vector2d platform = model.PlatformVelocity(r.rate[0], r.rate[1]);
    // Midpoint rule on the unicycle.
    const double heading = pose.z() + 0.5 * h * platform[1];
    pose += h * Eigen::Vector3d(platform[0] * std::cos(heading), platform[0] * std::sin(heading), platform[1]);
  }
  EXPECT_LT(worst, 1e-3);
}

TEST(WmmControllers, RefuseAPlantThatIsNotAWmm) {
  const json preset = testing::LoadPreset("wmm-helix-pid");
  for (const char* controller : {"pid", "smc", "dcic"}) {
    json scenario = testing::LoadPreset("arfl-circle");
    scenario["controller"] = {{"type", controller}, {"params", json::object()}};
    try {
      ParseScenario(scenario);
      ADD_FAILURE() << controller << " accepted a velcmd plant";
    } catch (const ValidationError& e) {
      EXPECT_NE(std::string(e.what()).find("drives plants wmm; the plant is \"velcmd\""), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(preset["plant"]["type"], "wmm");
}

// The three presets run once for the tests below.
class WmmHelix : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (const char* name : {"wmm-helix-pid", "wmm-helix-smc", "wmm-helix"}) {
      runs_[name] = testing::RunScenario(testing::LoadPreset(name));
    }
  }
  static const RecordedRun& Run(const std::string& name) { return runs_.at(name); }
  static double Metric(const std::string& preset, const std::string& channel, const std::string& key) {
    return Run(preset).outcome.metrics.at("errors").at(channel).at(key).get<double>();
  }
  static double LargestError(const std::string& preset) {
    double worst = 0;
    for (const char* d : {"ee_x_e", "ee_y_e", "ee_z_e"}) worst = std::max(worst, Metric(preset, d, "e_max"));
    return worst;
  }
  static double Chattering(const std::string& preset) {
    return Run(preset).outcome.metrics.at("chattering_l2").get<double>();
  }
  static std::map<std::string, RecordedRun> runs_;
};
std::map<std::string, RecordedRun> WmmHelix::runs_;

TEST_F(WmmHelix, EveryControllerClosesTheLoopThroughTheWallContact) {
  for (const char* name : {"wmm-helix-pid", "wmm-helix-smc", "wmm-helix"}) {
    const RecordedRun& run = Run(name);
    ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << name << ": " << run.outcome.message;
    // The end effector met the wall (about 2 cm of the path lies past it) and was pushed back.
    EXPECT_GT(run.MaxAbs("penetration"), 0.01) << name;
    EXPECT_GT(run.MaxAbs("wall_force"), 5.0) << name;
    // Tracking after the start transient: within 6 cm everywhere (smc's chattering is the worst).
    for (const char* d : {"ee_x_e", "ee_y_e", "ee_z_e"}) EXPECT_LT(run.MaxAbs(d, 2.0), 0.06) << name << " " << d;
    // The end effector went round the helix: it ended near the reference's end, far from its start.
    EXPECT_GT(std::hypot(run.Last("ee_x") - 0.255, run.Last("ee_y")), 1.0) << name;
  }
}

TEST_F(WmmHelix, MeasuredRanking) {
  // Paper 003 claims dcic < smc < pid in tracking error and dcic lowest in L²(τ). Measured
  // (preset descriptions): pid and dcic track within millimetres after the start, smc's sign
  // law sampled at 1 kHz chatters to centimetres; dcic has the lowest L²(τ), smc the highest.
  const double pid = LargestError("wmm-helix-pid"), smc = LargestError("wmm-helix-smc"), dcic = LargestError("wmm-helix");
  EXPECT_LT(dcic, smc);
  EXPECT_LT(pid, smc);
  // All three start 16° off on joint 1: the whole-run e_max in y is that start error for pid and dcic.
  EXPECT_NEAR(Metric("wmm-helix-pid", "ee_y_e", "e_max"), 0.11 * std::sin(16 * M_PI / 180), 2e-3);
  EXPECT_NEAR(Metric("wmm-helix", "ee_y_e", "e_max"), 0.11 * std::sin(16 * M_PI / 180), 2e-3);
  // Along x, the wall's normal, dcic yields by design (impedance) and pid is stiffer.
  EXPECT_LT(Run("wmm-helix-pid").MaxAbs("ee_x_e", 2.0), Run("wmm-helix").MaxAbs("ee_x_e", 2.0));
  // dcic's inner loop holds the corrected target x_o = x_d + Δx to within the compliance.
  EXPECT_LT(Run("wmm-helix").MaxAbs("inner_error_x", 2.0), 0.5 * Run("wmm-helix").MaxAbs("ee_x_e", 2.0));
  // L²(τ): dcic < pid < smc, smc by orders of magnitude (its switching at the full gain R).
  EXPECT_LT(Chattering("wmm-helix"), Chattering("wmm-helix-pid"));
  EXPECT_LT(100 * Chattering("wmm-helix-pid"), Chattering("wmm-helix-smc"));
}

TEST_F(WmmHelix, KalmanEstimatesAreBetterThanTheRawSensors) {
  const json plant = testing::LoadPreset("wmm-helix")["plant"]["params"];
  const double rate_noise = plant["rate_noise_std"].get<double>(), force_noise = plant["force_noise_std"].get<double>();
  const double encoder_noise = plant["encoder_noise_std"].get<double>();
  const RecordedRun& run = Run("wmm-helix");
  for (const char* joint : {"theta_r_dot", "theta_l_dot", "theta_1_dot", "theta_2_dot"}) {
    const auto f = testing::DifferenceFigures(run, std::string("est_") + joint, joint, 1.0);
    EXPECT_LT(f.rms, 0.5 * rate_noise) << joint;
  }
  for (const char* joint : {"theta_1", "theta_2"}) {
    const auto f = testing::DifferenceFigures(run, std::string("est_") + joint, joint, 1.0);
    EXPECT_LT(f.rms, 0.5 * encoder_noise) << joint;
  }
  for (const char* axis : {"x", "y", "z"}) {
    const auto f = testing::DifferenceFigures(run, std::string("est_force_") + axis, std::string("force_sensor_") + axis, 1.0);
    EXPECT_LT(f.rms, force_noise) << axis;
  }
}

TEST_F(WmmHelix, RunsAreDeterministic) {
  // The whole series, every channel of every row, bit for bit (memcmp: NaN-safe).
  const RecordedRun again = testing::RunScenario(testing::LoadPreset("wmm-helix-pid"));
  const RecordedRun& first = Run("wmm-helix-pid");
  EXPECT_EQ(again.layout.names, first.layout.names);
  ASSERT_EQ(again.rows.size(), first.rows.size());
  for (std::size_t i = 0; i < first.rows.size(); ++i) {
    ASSERT_EQ(again.rows[i].size(), first.rows[i].size()) << "row " << i;
    ASSERT_EQ(std::memcmp(again.rows[i].data(), first.rows[i].data(), first.rows[i].size() * sizeof(double)), 0)
        << "row " << i << " differs";
  }
}

}  // namespace
}  // namespace wmrlab

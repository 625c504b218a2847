// The plant's tracking channels (Plant::tracking_error_names, tracking_reference_names,
// Tracking): recorded after the pose errors; the tracking errors get the run's error metrics,
// accumulated at every step.

#include <cmath>

#include <gtest/gtest.h>

#include "sim/sample_recorder.h"
#include "sim/simulator.h"

namespace wmrlab {
namespace {

// ẋ = u along x; reports its distance to the reference's extra[0] as a tracking error, and that target.
class LinePlant final : public Plant {
 public:
  std::string type() const override { return "line"; }
  int state_size() const override { return 3; }
  int input_size() const override { return 1; }
  const std::vector<std::string>& state_names() const override {
    static const std::vector<std::string> names = {"x", "y", "theta"};
    return names;
  }
  const std::vector<std::string>& input_names() const override {
    static const std::vector<std::string> names = {"u0"};
    return names;
  }
  const nlohmann::json& parameters() const override { return params_; }
  Eigen::VectorXd InitialState() const override { return Eigen::VectorXd::Zero(3); }
  void Derivative(double, const Eigen::VectorXd&, const Eigen::VectorXd& u, const PlantDisturbance&,
                  Eigen::VectorXd& dx) const override {
    dx.setZero();
    dx[0] = u[0];
  }
  void Observe(double t, const Eigen::VectorXd& x, const SensorNoise&, std::uint64_t, Observation& out) const override {
    out.t = t;
    out.pose = x.head<3>();
  }
  const std::vector<std::string>& tracking_error_names() const override {
    static const std::vector<std::string> names = {"target_e"};
    return names;
  }
  const std::vector<std::string>& tracking_reference_names() const override {
    static const std::vector<std::string> names = {"target"};
    return names;
  }
  void Tracking(double, const Eigen::VectorXd& x, const ReferencePoint& r, std::span<double> out) const override {
    out[0] = r.extra.size() > 0 ? r.extra[0] - x[0] : 0.0;
    out[1] = r.extra.size() > 0 ? r.extra[0] : 0.0;
  }

 private:
  nlohmann::json params_ = nlohmann::json::object();
};

class TargetReference final : public Reference {
 public:
  std::string type() const override { return "target"; }
  ReferencePoint At(double t) const override {
    ReferencePoint point;
    point.t = t;
    point.extra.resize(1);
    point.extra[0] = 1.0;
    return point;
  }
};

class ConstantCommand final : public Controller {
 public:
  std::string type() const override { return "constant"; }
  double period() const override { return 0; }
  int command_size() const override { return 1; }
  std::vector<ChannelSpec> diagnostic_channels() const override { return {{"marker", "1"}}; }
  void Reset(const Observation&, const ReferencePoint&) override {}
  void Compute(const ControllerInput&, ControllerOutput& out) override {
    out.command[0] = 0.5;
    out.diagnostics[0] = 7;
  }
  nlohmann::json parameters() const override { return nlohmann::json::object(); }
  ValidationIssues ValidateChanges(const nlohmann::json&, const std::string&) const override { return {}; }
  void ApplyChanges(const nlohmann::json&) override {}
};

TEST(PlantTracking, AreRecordedAfterThePoseErrorsAndGetErrorMetrics) {
  RunSettings config;
  config.duration = 1.0;
  config.dt = 1e-3;
  config.record.rate = 10;
  Simulation simulation(std::make_unique<LinePlant>(), std::make_unique<TargetReference>(),
                        std::make_unique<ConstantCommand>(), {}, SensorNoise{}, config);
  const auto& names = simulation.layout().names;
  const int theta_e = simulation.layout().IndexOf("theta_e");
  ASSERT_GE(theta_e, 0);
  EXPECT_EQ(names.at(static_cast<std::size_t>(theta_e) + 1), "target_e");
  EXPECT_EQ(names.at(static_cast<std::size_t>(theta_e) + 2), "target");
  EXPECT_EQ(names.at(static_cast<std::size_t>(theta_e) + 3), "marker");
  SampleRecorder recorder;
  SampleSink* sinks[] = {&recorder};
  const RunOutcome outcome = simulation.Run(sinks);
  ASSERT_EQ(outcome.status, RunStatus::kFinished);
  // x = 0.5 t: the error 1 − 0.5 t against the target 1.
  const auto error = recorder.Column("target_e"), target = recorder.Column("target"), t = recorder.Column("t");
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(error[i], 1.0 - 0.5 * t[i], 1e-9);
    EXPECT_EQ(target[i], 1.0);
  }
  const auto& metrics = outcome.metrics.at("errors").at("target_e");
  EXPECT_NEAR(metrics.at("e_max").get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(metrics.at("mean").get<double>(), 0.75, 1e-3);        // ∫(1 − t/2) dt over [0, 1]
  EXPECT_NEAR(metrics.at("s2").get<double>(), 7.0 / 12.0, 1e-3);    // ∫(1 − t/2)² dt
  EXPECT_NEAR(metrics.at("final").get<double>(), 0.5, 1e-9);
  EXPECT_FALSE(outcome.metrics.at("errors").contains("target"));
}

}  // namespace
}  // namespace wmrlab

#include "controllers/two_time_scale_controller.h"

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include "controllers/models/disturbance_truth.h"
#include "controllers/models/plant_models.h"
#include "controllers/schema_tuned_controller.h"
#include "sim/diffdrive_plant.h"

namespace wmrlab {

namespace {

class TwoTimeScaleController final : public SchemaTunedController {
 public:
  TwoTimeScaleController(const nlohmann::json& params, const ControllerContext& context)
      : SchemaTunedController(Schema(), params), period_(params.at("period").get<double>()),
        model_scale_(params.at("model_scale").get<double>()), epsilon_(params.at("epsilon").get<double>()) {
    model_ = DiffDriveModelOf(context.plant);
    input_matrix_inverse_ = model_.InputMatrix().inverse();
    step_ = period_ > 0 ? period_ : context.dt;
    if (!(epsilon_ > 0.5 * step_)) {
      throw ValidationError("/controller/params/epsilon",
                            "must be > half the control step (" + std::to_string(0.5 * step_) +
                                " s): the discrete estimator w ← (1 − h/ε) w − h Δ is unstable otherwise",
                            &params.at("epsilon"));
    }
    true_disturbance_ = DisturbanceTruth(params.at("true_disturbance"), context.seed);
    ReadTunables();
  }

  static const ParameterSchema& Schema() {
    static const ParameterSchema schema{
        Tunable(Positive(Real("k1", 2.0, "1/s", "kinematic gain on the along-track error x_e"))),
        Tunable(Positive(Real("k2", 4.0, "1/m²", "kinematic gain on the cross-track error y_e (times v_r)"))),
        Tunable(Positive(Real("k3", 4.0, "1/s", "kinematic gain on sin θ_e"))),
        Tunable(Positive(Real("q2", 5.0, "1/s", "Q2: gain on the forward velocity error v − v_d"))),
        Tunable(Positive(Real("q3", 5.0, "1/s", "Q3: gain on the turn-rate error ω − ω_d"))),
        Positive(Real("epsilon", 0.02, "s", "fast time scale ε of the disturbance estimator (> period / 2)")),
        Tunable(AtLeast(Real("filter_time_constant", 0.0, "s", "low-pass filter on l (paper 000 Fig. 5); 0 = none"), 0.0)),
        AtLeast(Real("period", 0.0, "s", "control period; 0 = every integration step"), 0.0),
        Positive(Real("model_scale", 1.0, "", "the controller's M̄ and C̄ are the plant's times this (1 = exact)")),
        DisturbanceTruth::Spec(),
    };
    return schema;
  }

  static nlohmann::json Resolve(const nlohmann::json& params, const std::string& pointer,
                                                 ValidationIssues& issues) {
    nlohmann::json resolved = Schema().Resolve(params, pointer, issues);
    DisturbanceTruth::Resolve(resolved, pointer, issues);
    return resolved;
  }

  std::string type() const override { return "two-time-scale"; }
  double period() const override { return period_; }
  int command_size() const override { return 2; }
  // l = (ẑ − z)/ε with z = ν: an acceleration, like the lumped disturbance Δ it estimates.
  std::vector<ChannelSpec> diagnostic_channels() const override {
    std::vector<ChannelSpec> channels = {{"v_d", "m/s", "virtual velocity ν_d (Kanayama's law)"},
                                         {"omega_d", "rad/s", "virtual velocity ν_d (Kanayama's law)"},
                                         {"v_d_rate", "m/s²", "ν̇_d along the measured motion"},
                                         {"omega_d_rate", "rad/s²", "ν̇_d along the measured motion"},
                                         {"v_error", "m/s", "ν − ν_d"},
                                         {"omega_error", "rad/s", "ν − ν_d"},
                                         {"l_v", "m/s²", "raw estimator output l = (ẑ − z)/ε"},
                                         {"l_omega", "rad/s²", "raw estimator output l = (ẑ − z)/ε"},
                                         {"l_applied_v", "m/s²", "l as applied (low-pass filtered when the filter is on)"},
                                         {"l_applied_omega", "rad/s²", "l as applied (low-pass filtered when the filter is on)"},
                                         {"disturbance_estimate_v", "m/s²", "Δ̂ = −l_applied"},
                                         {"disturbance_estimate_omega", "rad/s²", "Δ̂ = −l_applied"},
                                         {"tau_d_estimate_right", "N·m", "τ̂_d = B̄⁻¹ M̂ l_applied"},
                                         {"tau_d_estimate_left", "N·m", "τ̂_d = B̄⁻¹ M̂ l_applied"}};
    true_disturbance_.AppendChannels(channels);
    return channels;
  }

  void Reset(const Observation&, const ReferencePoint&) override {
    estimator_state_.setZero();
    filtered_.setZero();
    first_tick_ = true;
  }

  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    const Eigen::VectorXd& measured = in.observation.velocity;
    if (measured.size() < 2) {
      out.failed = true;
      out.failure_message = "two-time-scale: the observation carries no velocity";
      return;
    }
    const Eigen::Vector2d nu(measured[0], measured[1]);
    const ReferencePoint& r = in.reference;
    const Eigen::Vector3d e = TrackingError(in.observation.pose, r.pose);
    const double c = std::cos(e.z()), s = std::sin(e.z());
    const Eigen::Vector2d desired(r.v * c + k1_ * e.x(), r.omega + k2_ * r.v * e.y() + k3_ * s);
    const double x_rate = nu[1] * e.y() - nu[0] + r.v * c;
    const double y_rate = -nu[1] * e.x() + r.v * s;
    const double heading_rate = r.omega - nu[1];
    const Eigen::Vector2d desired_rate(r.dv * c - r.v * s * heading_rate + k1_ * x_rate,
                                       r.domega + k2_ * (r.dv * e.y() + r.v * y_rate) + k3_ * c * heading_rate);
    const Eigen::Vector2d velocity_error = nu - desired;
    const Eigen::Vector2d nominal(desired_rate[0] + e.x() - q2_ * velocity_error[0],
                                  desired_rate[1] + s - q3_ * velocity_error[1]);

    // The estimator starts at ẑ = z: no estimate before the first measurement.
    if (first_tick_) estimator_state_ = nu;
    const Eigen::Vector2d l = (estimator_state_ - nu) / epsilon_;
    if (filter_time_constant_ > 0) {
      const double keep = first_tick_ ? 0.0 : std::exp(-step_ / filter_time_constant_);
      filtered_ = l + keep * (filtered_ - l);
    } else {
      filtered_ = l;
    }
    const Eigen::Vector2d u = nominal + filtered_;
    // dẑ/dt = −(ẑ − z)/ε + u, explicit Euler over the coming interval (u is held over it).
    estimator_state_ += step_ * (-(estimator_state_ - nu) / epsilon_ + u);
    first_tick_ = false;

    const Eigen::Vector2d inertia = model_scale_ * model_.Inertia();
    const Eigen::Vector2d force = inertia.cwiseProduct(u) + model_scale_ * model_.CoriolisTimesVelocity(nu);
    const Eigen::Vector2d torque = input_matrix_inverse_ * force;
    const Eigen::Vector2d command = model_.motors ? model_.VoltageFor(torque, nu) : torque;
    out.command[0] = command[0];
    out.command[1] = command[1];

    const Eigen::Vector2d torque_estimate = input_matrix_inverse_ * inertia.cwiseProduct(filtered_);
    Eigen::Index k = 0;
    for (double value : {desired[0], desired[1], desired_rate[0], desired_rate[1], velocity_error[0], velocity_error[1],
                         l[0], l[1], filtered_[0], filtered_[1], -filtered_[0], -filtered_[1], torque_estimate[0],
                         torque_estimate[1]})
      out.diagnostics[k++] = value;
    true_disturbance_.Write(in.observation.t, out.diagnostics, k);
  }

 private:
  void ReadTunables() override {
    k1_ = params_.at("k1").get<double>();
    k2_ = params_.at("k2").get<double>();
    k3_ = params_.at("k3").get<double>();
    q2_ = params_.at("q2").get<double>();
    q3_ = params_.at("q3").get<double>();
    filter_time_constant_ = params_.at("filter_time_constant").get<double>();
  }

  DiffDriveModel model_;  // the plant's nominal model
  Eigen::Matrix2d input_matrix_inverse_;
  double period_ = 0.0, step_ = 1e-3;
  double model_scale_ = 1.0, epsilon_ = 0.02;
  double k1_ = 2, k2_ = 4, k3_ = 4, q2_ = 5, q3_ = 5, filter_time_constant_ = 0;
  DisturbanceTruth true_disturbance_;  // diagnostics only

  // Memory restored by Reset.
  Eigen::Vector2d estimator_state_ = Eigen::Vector2d::Zero();  // ẑ
  Eigen::Vector2d filtered_ = Eigen::Vector2d::Zero();         // l_f
  bool first_tick_ = true;
};

}  // namespace

ControllerCatalog::Entry TwoTimeScaleEntry() {
  return ControllerEntry<TwoTimeScaleController>(
      "two-time-scale", {.plants = {"diffdrive"}, .commands = {kWheelTorques, kMotorVoltages}, .measures = {kPoseSignal, kVelocitySignal}},
      "C4 (paper 000 section A, paper 001 eqs. 9-10): Kanayama virtual velocity, backstepped computed torque "
      "u = u* + l with a fast disturbance estimator l = (ẑ − z)/ε, dẑ/dt = −(ẑ − z)/ε + u, and an optional "
      "low-pass filter on l (Fig. 4 no filter, Fig. 5 with filter). diffdrive with measured velocity; records "
      "the disturbance estimate next to a given true disturbance.");
}

}  // namespace wmrlab

#include "controllers/computed_torque_controller.h"

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include "controllers/models/plant_models.h"
#include "controllers/schema_tuned_controller.h"
#include "sim/diffdrive_plant.h"

namespace wmrlab {

namespace {

class ComputedTorqueController final : public SchemaTunedController {
 public:
  // Throws ValidationError when the plant is not a velocity-measuring diffdrive.
  ComputedTorqueController(const nlohmann::json& params, const ControllerContext& context)
      : SchemaTunedController(Schema(), params), period_(params.at("period").get<double>()),
        model_scale_(params.at("model_scale").get<double>()),
        friction_compensation_(params.at("friction_compensation").get<bool>()) {
    model_ = DiffDriveModelOf(context.plant);  // the nominal model, as data (its needs: a diffdrive)
    input_matrix_inverse_ = model_.InputMatrix().inverse();
    step_ = period_ > 0 ? period_ : context.dt;
    ReadTunables();
  }

  static const ParameterSchema& Schema() {
    static const ParameterSchema schema{
        Tunable(AtLeast(RealArray("kp", {10.0, 10.0}, 2, "1/s", "proportional gains on the [v, ω] errors"), 0.0)),
        Tunable(AtLeast(RealArray("ki", {25.0, 25.0}, 2, "1/s²", "integral gains on the [v, ω] errors"), 0.0)),
        AtLeast(Real("period", 0.0, "s", "control period; 0 = every integration step"), 0.0),
        Positive(Real("model_scale", 1.0, "", "the controller's M̄ and C̄ are the plant's times this (1 = exact)")),
        Boolean("friction_compensation", true, "add the plant's nominal friction F(ν) to the torque"),
    };
    return schema;
  }

  std::string type() const override { return "computed-torque"; }
  double period() const override { return period_; }
  int command_size() const override { return 2; }
  std::vector<ChannelSpec> diagnostic_channels() const override {
    return {{"v_error", "m/s", "v_d − v"},
            {"omega_error", "rad/s", "ω_d − ω"},
            {"v_integral", "m", "z_v = ∫(v_d − v) dt"},
            {"omega_integral", "rad", "z_ω = ∫(ω_d − ω) dt"}};
  }

  void Reset(const Observation&, const ReferencePoint&) override { integral_.setZero(); }
  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    const Eigen::VectorXd& measured = in.observation.velocity;
    if (measured.size() < 2) {
      out.failed = true;
      out.failure_message = "computed-torque: the observation carries no velocity";
      return;
    }
    const Eigen::Vector2d nu(measured[0], measured[1]);
    Eigen::Vector2d desired(in.reference.v, in.reference.omega);
    Eigen::Vector2d desired_rate(in.reference.dv, in.reference.domega);
    if (in.desired) {
      desired = {(*in.desired)[0], (*in.desired)[1]};
      desired_rate.setZero();
      if (in.desired_rate) desired_rate = {(*in.desired_rate)[0], (*in.desired_rate)[1]};
    }
    const Eigen::Vector2d error = desired - nu;
    integral_ += step_ * error;
    const Eigen::Vector2d acceleration = desired_rate + kp_.cwiseProduct(error) + ki_.cwiseProduct(integral_);
    Eigen::Vector2d force = model_scale_ * (model_.Inertia().cwiseProduct(acceleration) + model_.CoriolisTimesVelocity(nu));
    if (friction_compensation_) force += model_.Friction(nu);
    const Eigen::Vector2d torque = input_matrix_inverse_ * force;
    const Eigen::Vector2d command = model_.motors ? model_.VoltageFor(torque, nu) : torque;
    out.command[0] = command[0];
    out.command[1] = command[1];
    out.diagnostics[0] = error[0];
    out.diagnostics[1] = error[1];
    out.diagnostics[2] = integral_[0];
    out.diagnostics[3] = integral_[1];
  }

 private:
  void ReadTunables() override {
    const auto kp = ReadRealArray(params_.at("kp"));
    const auto ki = ReadRealArray(params_.at("ki"));
    kp_ = {kp[0], kp[1]};
    ki_ = {ki[0], ki[1]};
  }

  DiffDriveModel model_;      // the plant's nominal model
  double period_ = 0.0;
  double step_ = 1e-3;        // integration interval of z: the period, or the run's dt
  double model_scale_ = 1.0;
  bool friction_compensation_ = true;
  Eigen::Vector2d kp_ = Eigen::Vector2d::Constant(10.0);
  Eigen::Vector2d ki_ = Eigen::Vector2d::Constant(25.0);
  Eigen::Matrix2d input_matrix_inverse_;  // B̄⁻¹
  Eigen::Vector2d integral_ = Eigen::Vector2d::Zero();
};

}  // namespace

ControllerCatalog::Entry ComputedTorqueEntry() {
  return ControllerEntry<ComputedTorqueController>(
      "computed-torque", {.plants = {"diffdrive"}, .commands = {kWheelTorques, kMotorVoltages}, .measures = {kPoseSignal, kVelocitySignal}},
      "Inner velocity loop for the diffdrive: τ = B̄⁻¹(M̂(ν̇_d + K_p e + K_i ∫e) + Ĉ(ν)ν + F̂(ν)), e = ν_d − ν, "
      "with the plant's nominal model (optionally scaled). Tracks a cascade's [v_d, ω_d], or the "
      "reference's [v_r, ω_r] when used alone. Outputs voltages when the plant has DC motors. Needs "
      "measured velocity.");
}

}  // namespace wmrlab

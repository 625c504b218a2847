#include "controllers/wmm_impedance_controller.h"

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "controllers/models/wmm_joint_reference.h"
#include "controllers/models/wmm_plant_model.h"
#include "controllers/models/wmm_state_estimator.h"
#include "controllers/schema_tuned_controller.h"
#include "controllers/wmm_sliding_mode_controller.h"
#include "sim/wmm_model.h"

namespace wmrlab {

namespace {
Eigen::Vector3d Read3(const nlohmann::json& value) {
  const auto v = ReadRealArray(value);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}
constexpr double kPseudoInverseDamping = 1e-6;  // m², regularises JᵀJ near a singularity
}  // namespace

namespace {

class WmmImpedanceController final : public SchemaTunedController {
 public:
  WmmImpedanceController(const nlohmann::json& params, const ControllerContext& context)
      : SchemaTunedController(Schema(), params),
        model_(WmmGeometryOf(context.plant)),
        period_(params.at("period").get<double>()),
        model_scale_(params.at("model_scale").get<double>()) {
    step_ = period_ > 0 ? period_ : context.dt;
    reference_ = WmmJointReference(model_.geometry(), params.at("joint1_target").get<double>(), step_);
    WmmEstimatorNoise noise;
    noise.encoder_std = params.at("encoder_std").get<double>();
    noise.rate_std = params.at("rate_std").get<double>();
    noise.acceleration_std = params.at("acceleration_std").get<double>();
    noise.force_std = params.at("force_std").get<double>();
    noise.process_acceleration_std = params.at("process_acceleration_std").get<double>();
    noise.process_force_std = params.at("process_force_std").get<double>();
    estimator_ = WmmStateEstimator(model_, step_, noise);
    compliant_ = Read3(params.at("compliant"));
    force_feedforward_ = params.at("force_feedforward").get<bool>();
    ReadTunables();
  }

  static const ParameterSchema& Schema() {
    static const ParameterSchema schema = [] {
      ParameterSchema s;
      AddSlidingModeParameters(s, 30.0);
      s.Add(Tunable(Positive(RealArray("impedance_mass", {1.0, 1.0, 1.0}, 3, "kg", "M_i of the target impedance (eq. 13)"))));
      s.Add(Tunable(AtLeast(RealArray("impedance_damping", {100.0, 100.0, 100.0}, 3, "N·s/m", "C_i of the target impedance"), 0.0)));
      s.Add(Tunable(AtLeast(RealArray("impedance_stiffness", {2000.0, 2000.0, 2000.0}, 3, "N/m", "K_i of the target impedance"), 0.0)));
      s.Add(Tunable(RealArray("desired_force", {0.0, 0.0, 0.0}, 3, "N", "F_d, the force to apply to the environment")));
      s.Add(Between(RealArray("compliant", {1.0, 0.0, 0.0}, 3, "", "1 where the impedance loop corrects the reference (x: the wall's normal)"), 0.0, 1.0));
      s.Add(Boolean("force_feedforward", true, "compensate the estimated external force: tau -= J_e^T F_hat"));
      s.Add(Positive(Real("encoder_std", 5e-4, "rad", "EKF: noise of the encoders")));
      s.Add(Positive(Real("rate_std", 0.02, "rad/s", "EKF: noise of the rate sensors")));
      s.Add(Positive(Real("acceleration_std", 0.1, "m/s^2", "EKF: noise of the accelerometer")));
      s.Add(Positive(Real("force_std", 0.2, "N", "EKF: noise of the force sensor")));
      s.Add(Positive(Real("process_acceleration_std", 5.0, "rad/s^2", "EKF: white joint acceleration the model misses")));
      s.Add(Positive(Real("process_force_std", 100.0, "N/sqrt(s)", "EKF: random-walk intensity of the external force")));
      return s;
    }();
    return schema;
  }

  std::string type() const override { return "dcic"; }
  double period() const override { return period_; }
  int command_size() const override { return 4; }
  std::vector<ChannelSpec> diagnostic_channels() const override {
    std::vector<ChannelSpec> channels = WmmReferenceDiagnostics();
    AppendSlidingSurface(channels);
    channels.insert(channels.end(), {{"est_theta_1", "rad", "EKF estimate of arm joint 1"},
                                     {"est_theta_2", "rad", "EKF estimate of arm joint 2"},
                                     {"est_theta_r_dot", "rad/s", "EKF estimate of the right wheel rate"},
                                     {"est_theta_l_dot", "rad/s", "EKF estimate of the left wheel rate"},
                                     {"est_theta_1_dot", "rad/s", "EKF estimate of arm joint 1's rate"},
                                     {"est_theta_2_dot", "rad/s", "EKF estimate of arm joint 2's rate"},
                                     {"est_force_x", "N", "EKF estimate F̂ of the force on the end effector"},
                                     {"est_force_y", "N", "EKF estimate F̂ of the force on the end effector"},
                                     {"est_force_z", "N", "EKF estimate F̂ of the force on the end effector"},
                                     {"feedback_force_x", "N", "F_f = −F̂, the force applied to the environment"},
                                     {"feedback_force_y", "N", "F_f = −F̂, the force applied to the environment"},
                                     {"feedback_force_z", "N", "F_f = −F̂, the force applied to the environment"},
                                     {"impedance_dx", "m", "impedance correction Δx of the end-effector target"},
                                     {"impedance_dy", "m", "impedance correction Δy of the end-effector target"},
                                     {"impedance_dz", "m", "impedance correction Δz of the end-effector target"},
                                     {"inner_error_x", "m", "x_o − x̂, end-effector error against the corrected target"},
                                     {"inner_error_y", "m", "x_o − x̂, end-effector error against the corrected target"},
                                     {"inner_error_z", "m", "x_o − x̂, end-effector error against the corrected target"}});
    return channels;
  }

  void Reset(const Observation& first, const ReferencePoint&) override {
    ResetJointReference(first, reference_);
    estimator_.Reset(first);
    offset_.setZero();
    offset_rate_.setZero();
    last_torque_.setZero();
    first_tick_ = true;
  }

  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    Vector4 measured_q, measured_rate;
    const JointReference* tick = StartWmmTick("dcic", in, reference_, measured_q, measured_rate, out);
    if (!tick) return;
    const JointReference& r = *tick;
    // Inner loop's estimator: the first tick starts from the measurement itself.
    if (!first_tick_ && !estimator_.Step(in.observation, last_torque_)) {
      out.failed = true;
      out.failure_message = "dcic: the Kalman update failed (innovation covariance not positive definite)";
      return;
    }
    first_tick_ = false;
    const Vector4 q = estimator_.q(), rate = estimator_.rate();
    const Eigen::Vector3d force = estimator_.force();

    // Outer loop: impedance on the force the robot applies, F_f = −F̂.
    const Eigen::Vector3d feedback = -force;
    const Eigen::Vector3d offset_acc =
        compliant_.cwiseProduct((desired_force_ - feedback - impedance_damping_.cwiseProduct(offset_rate_) -
                                 impedance_stiffness_.cwiseProduct(offset_))
                                    .cwiseQuotient(impedance_mass_));
    offset_rate_ += step_ * offset_acc;
    offset_ += step_ * offset_rate_;

    WmmTerms terms;
    model_.Evaluate(in.observation.pose, q[2], q[3], rate, terms);
    // The correction goes to the arm only (θ_1, θ_2): a lasting offset of the wheel angles would
    // turn the platform and drift it sideways (the constraint is not integrable).
    const Matrix34& j = terms.ee_jacobian;
    const Eigen::Matrix<double, 3, 2> arm = j.rightCols<2>();
    const Eigen::Matrix2d jtj = arm.transpose() * arm + kPseudoInverseDamping * Eigen::Matrix2d::Identity();
    const Eigen::Matrix<double, 2, 3> arm_pseudo_inverse = jtj.llt().solve(arm.transpose());
    Vector4 q_target = r.q, rate_target = r.rate, acceleration_target = r.acceleration;
    q_target.tail<2>() += arm_pseudo_inverse * offset_;
    rate_target.tail<2>() += arm_pseudo_inverse * offset_rate_;
    acceleration_target.tail<2>() += arm_pseudo_inverse * offset_acc;

    Vector4 surface;
    Vector4 torque = SlidingModeTorque(terms, model_scale_, gains_, q_target, rate_target, acceleration_target, q, rate,
                                       surface);
    if (force_feedforward_) torque -= j.transpose() * force;
    out.command = torque;
    last_torque_ = torque;

    Eigen::Index k = WriteReferenceDiagnostics(r, measured_q, out.diagnostics);
    for (int i = 0; i < 4; ++i) out.diagnostics[k++] = surface[i];
    out.diagnostics[k++] = q[2];
    out.diagnostics[k++] = q[3];
    for (int i = 0; i < 4; ++i) out.diagnostics[k++] = rate[i];
    for (int i = 0; i < 3; ++i) out.diagnostics[k++] = force[i];
    for (int i = 0; i < 3; ++i) out.diagnostics[k++] = feedback[i];
    for (int i = 0; i < 3; ++i) out.diagnostics[k++] = offset_[i];
    // The inner loop's own error: corrected target x_o = x_d + Δx against the estimated end effector.
    const Eigen::Vector3d inner_error = r.ee + offset_ - terms.ee_position;
    for (int i = 0; i < 3; ++i) out.diagnostics[k++] = inner_error[i];
  }

 private:
  void ReadTunables() override {
    gains_ = ReadSlidingModeGains(params_);
    impedance_mass_ = Read3(params_.at("impedance_mass"));
    impedance_damping_ = Read3(params_.at("impedance_damping"));
    impedance_stiffness_ = Read3(params_.at("impedance_stiffness"));
    desired_force_ = Read3(params_.at("desired_force"));
  }

  WmmModel model_;
  double period_ = 0, step_ = 1e-3, model_scale_ = 1;
  SlidingModeGains gains_;
  Eigen::Vector3d impedance_mass_, impedance_damping_, impedance_stiffness_, desired_force_, compliant_;
  bool force_feedforward_ = true;
  WmmJointReference reference_;
  WmmStateEstimator estimator_;
  // Memory restored by Reset.
  Eigen::Vector3d offset_ = Eigen::Vector3d::Zero(), offset_rate_ = Eigen::Vector3d::Zero();
  Vector4 last_torque_ = Vector4::Zero();
  bool first_tick_ = true;
};

}  // namespace

ControllerCatalog::Entry WmmImpedanceEntry() {
  return ControllerEntry<WmmImpedanceController>(
      "dcic", {.plants = {"wmm"}, .commands = {kJointTorques}, .measures = {kJointStateSignal, kEndEffectorSensors}},
      "C6 (paper 003 section III): dual closed-loop impedance control of the wmm. Outer loop M_i dx'' + C_i dx' + "
      "K_i dx = F_d - F_f corrects the end-effector reference (compliant directions), inner loop the sliding-mode "
      "law (boundary layer by default) on the corrected joint reference, fed by an extended Kalman filter over "
      "encoders, rates, an end-effector accelerometer and a force sensor, with the estimated force compensated.");
}

}  // namespace wmrlab

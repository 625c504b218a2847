#include "controllers/wmm_pid_controller.h"

#include <memory>
#include <string>
#include <vector>

#include "controllers/models/wmm_joint_reference.h"
#include "controllers/models/wmm_plant_model.h"
#include "controllers/schema_tuned_controller.h"
#include "sim/wmm_model.h"

namespace wmrlab {

namespace {

class WmmPidController final : public SchemaTunedController {
 public:
  WmmPidController(const nlohmann::json& params, const ControllerContext& context)
      : SchemaTunedController(Schema(), params), model_(WmmGeometryOf(context.plant)), period_(params.at("period").get<double>()) {
    step_ = period_ > 0 ? period_ : context.dt;
    reference_ = WmmJointReference(model_.geometry(), params.at("joint1_target").get<double>(), step_);
    gravity_compensation_ = params.at("gravity_compensation").get<bool>();
    ReadTunables();
  }

  static const ParameterSchema& Schema() {
    static const ParameterSchema schema{
        Tunable(AtLeast(Real("kp", 100.0, "N·m/rad", "proportional gain k_p (paper 003: 100)"), 0.0)),
        Tunable(AtLeast(Real("ki", 20.0, "N·m/(rad·s)", "integral gain k_i (paper 003: 20)"), 0.0)),
        Tunable(AtLeast(Real("kd", 15.0, "N·m·s/rad", "derivative gain k_d (paper 003: 15)"), 0.0)),
        Between(Real("joint1_target", 0.0, "rad", "theta_1* that the inverse kinematics holds joint 1 at"), -1.5, 1.5),
        Boolean("gravity_compensation", false, "add the model's gravity torque G~(q) (the paper's PID has none)"),
        AtLeast(Real("period", 0.0, "s", "control period; 0 = every integration step"), 0.0),
    };
    return schema;
  }

  std::string type() const override { return "pid"; }
  double period() const override { return period_; }
  int command_size() const override { return 4; }
  std::vector<ChannelSpec> diagnostic_channels() const override { return WmmReferenceDiagnostics(); }
  void Reset(const Observation& first, const ReferencePoint&) override {
    ResetJointReference(first, reference_);
    integral_.setZero();
  }

  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    Vector4 q, rate;
    const JointReference* tick = StartWmmTick("pid", in, reference_, q, rate, out);
    if (!tick) return;
    const JointReference& r = *tick;
    const Vector4 error = r.q - q, error_rate = r.rate - rate;
    integral_ += step_ * error;
    Vector4 torque = kp_ * error + ki_ * integral_ + kd_ * error_rate;
    if (gravity_compensation_) {
      WmmTerms terms;
      model_.Evaluate(in.observation.pose, q[2], q[3], rate, terms);
      torque += terms.gravity;
    }
    out.command = torque;
    WriteReferenceDiagnostics(r, q, out.diagnostics);
  }

 private:
  void ReadTunables() override {
    kp_ = params_.at("kp").get<double>();
    ki_ = params_.at("ki").get<double>();
    kd_ = params_.at("kd").get<double>();
  }

  WmmModel model_;
  double period_ = 0, step_ = 1e-3;
  double kp_ = 100, ki_ = 20, kd_ = 15;
  bool gravity_compensation_ = false;
  WmmJointReference reference_;
  Vector4 integral_ = Vector4::Zero();
};

}  // namespace

ControllerCatalog::Entry WmmPidEntry() {
  return ControllerEntry<WmmPidController>(
      "pid", {.plants = {"wmm"}, .commands = {kJointTorques}, .measures = {kJointStateSignal}},
      "C6 (paper 003, section IV baseline): joint-space PID tau = kp e + ki int(e) + kd e' on q = [theta_R, "
      "theta_L, theta_1, theta_2] of the wmm, q_r from the inverse kinematics of the end-effector reference "
      "(joint 1 held at joint1_target, joint 2 from the height, the platform carries the horizontal path).");
}

}  // namespace wmrlab

#include "controllers/wmm_sliding_mode_controller.h"

#include <memory>

#include "controllers/models/wmm_plant_model.h"

namespace wmrlab {

namespace {
Vector4 Read4(const nlohmann::json& value) {
  const auto v = ReadRealArray(value);
  return Vector4(v[0], v[1], v[2], v[3]);
}
}  // namespace

Vector4 SlidingModeTorque(const WmmTerms& terms, double model_scale, const SlidingModeGains& gains,
                          const Vector4& q_target, const Vector4& rate_target, const Vector4& acceleration_target,
                          const Vector4& q, const Vector4& rate, Vector4& surface) {
  const Vector4 error = q_target - q, error_rate = rate_target - rate;
  const Vector4 lambda = gains.lambda2.cwiseQuotient(gains.lambda1);
  surface = gains.lambda1.cwiseProduct(error_rate) + gains.lambda2.cwiseProduct(error);
  const Vector4 reference_rate = rate_target + lambda.cwiseProduct(error);
  const Vector4 reference_acceleration = acceleration_target + lambda.cwiseProduct(error_rate);
  return model_scale * (terms.mass * reference_acceleration + terms.coriolis * reference_rate + terms.gravity) +
         gains.gain.cwiseProduct(SwitchingFunction(surface, gains.boundary_layer));
}

void AddSlidingModeParameters(ParameterSchema& schema, double default_boundary_layer) {
  schema.Add(Tunable(Positive(RealArray("lambda1", {1.0, 1.0, 1.0, 1.0}, 4, "", "Lambda_1 of s = Lambda_1 e' + Lambda_2 e (eq. 15)"))));
  schema.Add(Tunable(Positive(RealArray("lambda2", {10.0, 10.0, 10.0, 10.0}, 4, "1/s", "Lambda_2 of the sliding surface (not in the paper)"))));
  schema.Add(Tunable(AtLeast(RealArray("gain", {150.0, 150.0, 50.0, 50.0}, 4, "N·m",
                                       "switching gain R of tau_s = R sgn(s) (paper 003: diag(150, 150, 50, 50))"),
                             0.0)));
  schema.Add(Tunable(AtLeast(Real("boundary_layer", default_boundary_layer, "rad/s",
                                  "phi of sat(s/phi) in place of sgn(s); 0 = the sign law"),
                             0.0)));
  schema.Add(Between(Real("joint1_target", 0.0, "rad", "theta_1* that the inverse kinematics holds joint 1 at"), -1.5, 1.5));
  schema.Add(Positive(Real("model_scale", 1.0, "", "the controller's M~, C~, G~ are the plant's times this (1 = exact)")));
  schema.Add(AtLeast(Real("period", 0.0, "s", "control period; 0 = every integration step"), 0.0));
}

SlidingModeGains ReadSlidingModeGains(const nlohmann::json& params) {
  SlidingModeGains gains;
  gains.lambda1 = Read4(params.at("lambda1"));
  gains.lambda2 = Read4(params.at("lambda2"));
  gains.gain = Read4(params.at("gain"));
  gains.boundary_layer = params.at("boundary_layer").get<double>();
  return gains;
}

void AppendSlidingSurface(std::vector<ChannelSpec>& channels) {
  channels.insert(channels.end(), {{"s_r", "rad/s", "sliding surface s = Λ1 ė + Λ2 e, right wheel"},
                                   {"s_l", "rad/s", "sliding surface s = Λ1 ė + Λ2 e, left wheel"},
                                   {"s_1", "rad/s", "sliding surface s = Λ1 ė + Λ2 e, arm joint 1"},
                                   {"s_2", "rad/s", "sliding surface s = Λ1 ė + Λ2 e, arm joint 2"}});
}

namespace {

class WmmSlidingModeController final : public SchemaTunedController {
 public:
  WmmSlidingModeController(const nlohmann::json& params, const ControllerContext& context)
      : SchemaTunedController(Schema(), params),
        model_(WmmGeometryOf(context.plant)),
        period_(params.at("period").get<double>()),
        model_scale_(params.at("model_scale").get<double>()),
        gains_(ReadSlidingModeGains(params)) {
    reference_ = WmmJointReference(model_.geometry(), params.at("joint1_target").get<double>(),
                                   period_ > 0 ? period_ : context.dt);
  }

  static const ParameterSchema& Schema() {
    static const ParameterSchema schema = [] {
      ParameterSchema s;
      AddSlidingModeParameters(s, 0.0);
      return s;
    }();
    return schema;
  }

  std::string type() const override { return "smc"; }
  double period() const override { return period_; }
  int command_size() const override { return 4; }
  std::vector<ChannelSpec> diagnostic_channels() const override {
    std::vector<ChannelSpec> channels = WmmReferenceDiagnostics();
    AppendSlidingSurface(channels);
    return channels;
  }

  void Reset(const Observation& first, const ReferencePoint&) override {
    ResetJointReference(first, reference_);
  }

  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    Vector4 q, rate;
    const JointReference* tick = StartWmmTick("smc", in, reference_, q, rate, out);
    if (!tick) return;
    const JointReference& r = *tick;
    WmmTerms terms;
    model_.Evaluate(in.observation.pose, q[2], q[3], rate, terms);
    Vector4 surface;
    out.command = SlidingModeTorque(terms, model_scale_, gains_, r.q, r.rate, r.acceleration, q, rate, surface);
    Eigen::Index k = WriteReferenceDiagnostics(r, q, out.diagnostics);
    for (int i = 0; i < 4; ++i) out.diagnostics[k++] = surface[i];
  }

 private:
  void ReadTunables() override { gains_ = ReadSlidingModeGains(params_); }
  WmmModel model_;
  double period_ = 0, model_scale_ = 1;
  SlidingModeGains gains_;
  WmmJointReference reference_;
};

}  // namespace

ControllerCatalog::Entry WmmSlidingModeEntry() {
  return ControllerEntry<WmmSlidingModeController>(
      "smc", {.plants = {"wmm"}, .commands = {kJointTorques}, .measures = {kJointStateSignal}},
      "C6 (paper 003 eqs. 15-17): joint-space sliding mode on the wmm, s = Lambda1 e' + Lambda2 e, tau = M~ q_s'' + "
      "C~ q_s' + G~ + R sgn(s) (R = diag(150, 150, 50, 50)), or sat(s/phi) with a boundary layer; q_r from the "
      "inverse kinematics of the end-effector reference.");
}

}  // namespace wmrlab

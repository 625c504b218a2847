#include "controllers/feedback_linearization_controller.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <utility>

#include <Eigen/LU>

#include "controllers/models/look_ahead_output.h"

namespace wmrlab {

namespace {

using Variant = FeedbackLinearizationController::Variant;

std::string Number(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}

ParameterSchema BuildSchema(Variant variant) {
  std::vector<ParameterSpec> specs = {
      Positive(Real("look_ahead", 0.2, "m", "distance L of the controlled point ahead of the axle midpoint")),
      Positive(Real("kp", 1.0, "1/s²", "proportional gain k_p of the outer law")),
      Positive(Real("kv", 2.0, "1/s", "derivative gain k_v of the outer law")),
  };
  if (variant == Variant::kPlain)
    specs.push_back(AtLeast(Real("ka", 0.2, "1/s³", "integral gain k_a of the outer law (0 = PD)"), 0.0));
  if (variant == Variant::kAdaptiveRobustPid)
    specs.push_back(Positive(Real("ka", 0.2, "1/s³", "integral gain k_a of the outer law")));
  if (variant != Variant::kPlain)
    specs.push_back(Positive(Real("beta1", 0.5, "1/s", "filtered error E1 = e' + beta1 e (+ beta2 ∫e)")));
  if (variant == Variant::kAdaptiveRobustPid)
    specs.push_back(Positive(Real("beta2", 0.1, "1/s²", "filtered error weight of ∫e")));
  specs.push_back(AtLeast(Real("period", 0.01, "s", "control period; 0 = every integration step"), 0.0));
  specs.push_back(RealArray("nominal", {}, 0, "1/s, 1/s, m/rad², 1/s, 1/m, 1/s",
                            "nominal [theta1, theta2, p1, p2, p3, p4] of v' = xi(v) + Theta u; empty = the plant's own"));
  if (variant != Variant::kPlain) {
    specs.push_back(Tunable(AtLeast(RealArray("adaptation_gain", {20.0, 20.0, 1.0, 20.0, 1.0, 20.0}, 6, "",
                                              "diagonal of Gamma1, the adaptation gain of the parameter estimates"),
                                    0.0)));
    specs.push_back(Tunable(AtLeast(Real("sigma1", 0.01, "", "sigma-modification of the parameter estimates"), 0.0)));
    specs.push_back(Between(Real("min_gain_fraction", 0.1, "",
                                 "projection: theta1_hat, theta2_hat stay >= this fraction of their nominal values"),
                            1e-3, 1.0));
  }
  if (variant == Variant::kAdaptiveRobustPid) {
    specs.push_back(Tunable(AtLeast(RealArray("bound_gain", {1.0, 1.0, 1.0}, 3, "",
                                              "diagonal of Gamma2, the adaptation gain of the bound alpha_hat"),
                                    0.0)));
    specs.push_back(Tunable(AtLeast(Real("sigma2", 0.01, "", "sigma-modification of the bound estimate"), 0.0)));
    specs.push_back(AtLeast(RealArray("bound_initial", {0.0, 0.0, 0.0}, 3, "m/s², 1/s, 1/m",
                                      "alpha0: initial value and sigma-modification centre of the bound rho = Y alpha"),
                            0.0));
    specs.push_back(Tunable(Positive(Real("gamma", 0.01, "m²/s³", "smoothing gamma of the robust term v_R"))));
  }
  return ParameterSchema(std::move(specs));
}

}  // namespace

const char* FeedbackLinearizationController::Name(Variant variant) {
  switch (variant) {
    case Variant::kPlain: return "fl";
    case Variant::kAdaptive: return "adaptive-fl";
    case Variant::kAdaptiveRobustPid: return "arfl-pid";
  }
  return "fl";
}

const ParameterSchema& FeedbackLinearizationController::Schema(Variant variant) {
  static const ParameterSchema plain = BuildSchema(Variant::kPlain);
  static const ParameterSchema adaptive = BuildSchema(Variant::kAdaptive);
  static const ParameterSchema robust = BuildSchema(Variant::kAdaptiveRobustPid);
  switch (variant) {
    case Variant::kPlain: return plain;
    case Variant::kAdaptive: return adaptive;
    case Variant::kAdaptiveRobustPid: return robust;
  }
  return plain;
}

void FeedbackLinearizationController::CheckGains(Variant variant, const nlohmann::json& p, const std::string& pointer,
                                                 ValidationIssues& issues) {
  const double kp = p.at("kp").get<double>(), kv = p.at("kv").get<double>();
  if (variant != Variant::kAdaptive) {
    const double ka = p.at("ka").get<double>();
    if (!(kp * kv > ka))
      issues.Add(pointer + "/ka",
                 "must be < kp·kv = " + Number(kp * kv) +
                     " (rule kp kv > ka: the error polynomial s³ + kv s² + kp s + ka must be Hurwitz; kp = " + Number(kp) +
                     ", kv = " + Number(kv) + ")",
                 &p.at("ka"));
  }
  if (variant == Variant::kPlain) return;
  const double beta1 = p.at("beta1").get<double>();
  if (!(beta1 < kv))
    issues.Add(pointer + "/beta1",
               "must be < kv = " + Number(kv) +
                   " (SPR rule 0 < beta1 < kv: H(s) = E1(s)/disturbance(s) needs lim ω² Re H(jω) = kv − beta1 > 0)",
               &p.at("beta1"));
  if (variant != Variant::kAdaptiveRobustPid || !(beta1 < kv)) return;
  const double ka = p.at("ka").get<double>(), beta2 = p.at("beta2").get<double>();
  if (!(kp * kv > ka)) return;  // already reported
  // Re[N(jω) D(−jω)] = a w² + b w + c in w = ω² ≥ 0, a = kv − β1 > 0, c = β2 ka > 0.
  const double a = kv - beta1, b = beta1 * kp - beta2 * kv - ka, c = beta2 * ka;
  if (b < 0 && b * b >= 4 * a * c) {
    const double worst = std::sqrt(-b / (2 * a));
    issues.Add(pointer + "/beta2",
               "breaks SPR: Re H(jω) ≤ 0 near ω = " + Number(worst) +
                   " rad/s (rule beta1·kp − beta2·kv − ka ≥ 0 or (beta1·kp − beta2·kv − ka)² < 4 (kv − beta1) beta2·ka; "
                   "beta1 = " + Number(beta1) + ", beta2 = " + Number(beta2) + ", kp = " + Number(kp) +
                   ", kv = " + Number(kv) + ", ka = " + Number(ka) + " give beta1·kp − beta2·kv − ka = " + Number(b) +
                   ", 4 (kv − beta1) beta2·ka = " + Number(4 * a * c) + ")",
               &p.at("beta2"));
  }
}

nlohmann::json FeedbackLinearizationController::Resolve(Variant variant, const nlohmann::json& params,
                                                        const std::string& pointer, ValidationIssues& issues) {
  const std::size_t before = issues.size();
  nlohmann::json resolved = Schema(variant).Resolve(params, pointer, issues);
  if (issues.size() != before) return resolved;  // the cross-field rules need every field valid
  const nlohmann::json& nominal = resolved.at("nominal");
  if (!nominal.empty() && nominal.size() != 6) {
    issues.Add(pointer + "/nominal", "must be empty (the plant's own values) or 6 numbers [theta1, theta2, p1, p2, p3, p4]",
               &nominal);
  } else if (!nominal.empty()) {
    for (std::size_t i : {std::size_t{0}, std::size_t{1}})
      if (!(nominal[i].get<double>() > 0))
        issues.Add(pointer + "/nominal/" + std::to_string(i), "must be > 0 (a nominal input gain theta)", &nominal[i]);
  }
  CheckGains(variant, resolved, pointer, issues);
  return resolved;
}

FeedbackLinearizationController::FeedbackLinearizationController(Variant variant, const nlohmann::json& params,
                                                                 const ControllerContext& context)
    : SchemaTunedController(Schema(variant), params), variant_(variant), period_(params.at("period").get<double>()) {
  ValidationIssues issues;
  CheckGains(variant, params, "/controller/params", issues);
  issues.ThrowIfAny();
  const VelocityLevelModel model = VelocityLevelModelOf(context.plant);
  const std::vector<std::string> input_units = context.plant.channel_units().input;
  if (!input_units.empty()) input_unit_ = input_units.front();
  mixing_inverse_ = model.mixing.inverse();
  const auto given = ReadRealArray(params.at("nominal"));
  if (given.size() == 6) {
    for (int i = 0; i < 6; ++i) nominal_[i] = given[static_cast<std::size_t>(i)];
  } else {
    nominal_ = model.parameters;
  }
  step_ = period_ > 0 ? period_ : context.dt;
  look_ahead_ = params.at("look_ahead").get<double>();
  kp_ = params.at("kp").get<double>();
  kv_ = params.at("kv").get<double>();
  if (integrates()) ka_ = params.at("ka").get<double>();
  if (adapts()) {
    beta1_ = params.at("beta1").get<double>();
    min_gain_fraction_ = params.at("min_gain_fraction").get<double>();
  }
  if (robust()) {
    beta2_ = params.at("beta2").get<double>();
    const auto alpha0 = ReadRealArray(params.at("bound_initial"));
    bound_initial_ = {alpha0[0], alpha0[1], alpha0[2]};
  }
  ReadTunables();
  estimate_ = nominal_;
  bound_estimate_ = bound_initial_;
}

void FeedbackLinearizationController::ReadTunables() {
  if (adapts()) {
    const auto gain = ReadRealArray(params_.at("adaptation_gain"));
    for (int i = 0; i < 6; ++i) adaptation_gain_[i] = gain[static_cast<std::size_t>(i)];
    sigma1_ = params_.at("sigma1").get<double>();
  }
  if (robust()) {
    const auto gain = ReadRealArray(params_.at("bound_gain"));
    bound_gain_ = {gain[0], gain[1], gain[2]};
    sigma2_ = params_.at("sigma2").get<double>();
    gamma_ = params_.at("gamma").get<double>();
  }
}

namespace {
// θ1, θ2 multiply the plant's input in ν̇ = ξ(ν) + Θ Π u + δ (v̇ in m/s², ω̇ in rad/s²), so their
// unit is the acceleration's over the input's: velcmd [m/s, rad/s] -> 1/s; diffdrive torques
// (θ1 = 1/(r m̄), θ2 = b/(r Ī)); DC-motor voltages (θ1 = k1/(r m̄), θ2 = k1 b/(r Ī), k1 in N·m/V).
std::pair<std::string, std::string> InputGainUnits(const std::string& input_unit) {
  if (input_unit == "m/s") return {"1/s", "1/s"};
  if (input_unit == "N·m") return {"1/(kg·m)", "1/(kg·m²)"};
  if (input_unit == "V") return {"m/(V·s²)", "rad/(V·s²)"};
  return {"m/s²/(" + input_unit + ")", "rad/s²/(" + input_unit + ")"};
}
}  // namespace

// η and v_R are accelerations of the look-ahead point (ÿ_r − …); E1 = ė + β1 e + β2 ∫e a
// velocity. ρ̂ bounds what v_R cancels (m/s²) and ρ̂ = α̂1 + α̂2 ‖ν‖ + α̂3 ‖ν‖² with ‖ν‖ read as
// m/s (the paper's Y adds v and ω as SI numbers), hence α̂2 in 1/s and α̂3 in 1/m.
std::vector<ChannelSpec> FeedbackLinearizationController::diagnostic_channels() const {
  std::vector<ChannelSpec> channels = {{"look_ahead_x", "m", "look-ahead point y = [x + L cos φ, y + L sin φ]"},
                                       {"look_ahead_y", "m", "look-ahead point y = [x + L cos φ, y + L sin φ]"},
                                       {"look_ahead_error_x", "m", "e = y − y_r"},
                                       {"look_ahead_error_y", "m", "e = y − y_r"},
                                       {"look_ahead_error", "m", "‖e‖"},
                                       {"eta_x", "m/s²", "outer law η (eq. 24)"},
                                       {"eta_y", "m/s²", "outer law η (eq. 24)"}};
  if (integrates())
    channels.insert(channels.end(), {{"integral_x", "m·s", "∫e dt"}, {"integral_y", "m·s", "∫e dt"}});
  if (adapts()) {
    const auto [theta1_unit, theta2_unit] = InputGainUnits(input_unit_);
    channels.insert(channels.end(), {{"filtered_error_x", "m/s", "E1 = ė + β1 e + β2 ∫e (eq. 26)"},
                                     {"filtered_error_y", "m/s", "E1 = ė + β1 e + β2 ∫e (eq. 26)"},
                                     {"theta1_hat", theta1_unit, "estimate of the input gain θ1"},
                                     {"theta2_hat", theta2_unit, "estimate of the input gain θ2"},
                                     {"p1_hat", "m/rad²", "estimate of p1 (v̇ ∋ p1 ω²)"},
                                     {"p2_hat", "1/s", "estimate of p2 (v̇ ∋ −p2 v)"},
                                     {"p3_hat", "1/m", "estimate of p3 (ω̇ ∋ −p3 v ω)"},
                                     {"p4_hat", "1/s", "estimate of p4 (ω̇ ∋ −p4 ω)"}});
  }
  if (robust())
    channels.insert(channels.end(), {{"alpha1_hat", "m/s²", "bound estimate α̂1 (ρ̂ = Y α̂)"},
                                     {"alpha2_hat", "1/s", "bound estimate α̂2, times ‖ν‖"},
                                     {"alpha3_hat", "1/m", "bound estimate α̂3, times ‖ν‖²"},
                                     {"rho_hat", "m/s²", "adaptive bound ρ̂ = Y α̂"},
                                     {"robust_x", "m/s²", "robust term v_R (eq. 45)"},
                                     {"robust_y", "m/s²", "robust term v_R (eq. 45)"}});
  return channels;
}

void FeedbackLinearizationController::Reset(const Observation&, const ReferencePoint&) {
  estimate_ = nominal_;
  bound_estimate_ = bound_initial_;
  integral_.setZero();
  last_mixed_input_.setZero();
  first_tick_ = true;
}

void FeedbackLinearizationController::Compute(const ControllerInput& in, ControllerOutput& out) {
  const Eigen::VectorXd& measured = in.observation.velocity;
  if (measured.size() < 2) {
    out.failed = true;
    out.failure_message = std::string(Name(variant_)) + ": the observation carries no velocity";
    return;
  }
  const Eigen::Vector2d nu(measured[0], measured[1]);
  const LookAheadState state = EvaluateLookAhead(in.observation.pose, nu, look_ahead_);
  const Eigen::Vector2d reference_point(in.reference.pose.x(), in.reference.pose.y());
  const Eigen::Vector2d error = state.point - reference_point;
  const Eigen::Vector2d error_rate = state.velocity - in.reference.velocity;
  const Eigen::Vector2d filtered = error_rate + beta1_ * error + beta2_ * integral_;

  Eigen::Vector2d robust_term = Eigen::Vector2d::Zero();
  double rho = 0;
  if (adapts() && !first_tick_) {
    // ϑ̂̇ = Γ1 (Wᵀ E1 − σ1 (ϑ̂ − ϑ0)), W = T R(ū, ν) with the ū applied over the last interval.
    const Eigen::Matrix<double, 2, 6> regressor = state.jacobian * VelocityRegressorOf(last_mixed_input_, nu);
    const VelocityParameters rate =
        adaptation_gain_.cwiseProduct(regressor.transpose() * filtered - sigma1_ * (estimate_ - nominal_));
    estimate_ += step_ * rate;
    for (int i = 0; i < 2; ++i) estimate_[i] = std::max(estimate_[i], min_gain_fraction_ * nominal_[i]);
  }
  if (robust()) {
    const double speed = nu.norm(), filtered_norm = filtered.norm();
    const Eigen::Vector3d y_bound(1.0, speed, speed * speed);
    if (!first_tick_) {
      bound_estimate_ += step_ * bound_gain_.cwiseProduct(y_bound * filtered_norm - sigma2_ * (bound_estimate_ - bound_initial_));
      bound_estimate_ = bound_estimate_.cwiseMax(0.0);
    }
    rho = y_bound.dot(bound_estimate_);
    robust_term = -filtered * (rho * rho) / (rho * filtered_norm + gamma_);
  }

  const Eigen::Vector2d eta =
      in.reference.acceleration - kp_ * error - kv_ * error_rate - ka_ * integral_ + robust_term;
  const Eigen::Vector2d mixed = LinearizingMixedInput(state, nu, estimate_, eta);
  const Eigen::Vector2d command = mixing_inverse_ * mixed;
  out.command[0] = command[0];
  out.command[1] = command[1];
  last_mixed_input_ = mixed;
  first_tick_ = false;

  Eigen::Index k = 0;
  out.diagnostics[k++] = state.point[0];
  out.diagnostics[k++] = state.point[1];
  out.diagnostics[k++] = error[0];
  out.diagnostics[k++] = error[1];
  out.diagnostics[k++] = error.norm();
  out.diagnostics[k++] = eta[0];
  out.diagnostics[k++] = eta[1];
  if (integrates()) {
    out.diagnostics[k++] = integral_[0];
    out.diagnostics[k++] = integral_[1];
  }
  if (adapts()) {
    out.diagnostics[k++] = filtered[0];
    out.diagnostics[k++] = filtered[1];
    for (int i = 0; i < 6; ++i) out.diagnostics[k++] = estimate_[i];
  }
  if (robust()) {
    for (int i = 0; i < 3; ++i) out.diagnostics[k++] = bound_estimate_[i];
    out.diagnostics[k++] = rho;
    out.diagnostics[k++] = robust_term[0];
    out.diagnostics[k++] = robust_term[1];
  }
  // ∫e over [0, t + period): this tick's error is held for the coming interval.
  if (integrates()) integral_ += step_ * error;
}

namespace {

ControllerCatalog::Entry VariantEntry(Variant variant, std::string description) {
  return {FeedbackLinearizationController::Name(variant), std::move(description),
          FeedbackLinearizationController::Schema(variant),
          [variant](const nlohmann::json& params, const ControllerContext& context) -> std::unique_ptr<Controller> {
            return std::make_unique<FeedbackLinearizationController>(variant, params, context);
          },
          [variant](const nlohmann::json& params, const std::string& pointer, ValidationIssues& issues) {
            return FeedbackLinearizationController::Resolve(variant, params, pointer, issues);
          },
          // velcmd takes velocity references, diffdrive torques or (motors) voltages; paper 002's
          // Assumption 1 is the measured [v, ω].
          {.plants = {"velcmd", "diffdrive"},
           .commands = {kBodyVelocities, kWheelTorques, kMotorVoltages},
           .measures = {kPoseSignal, kVelocitySignal}}};
}

}  // namespace

ControllerCatalog::Entry FlEntry() {
  return VariantEntry(Variant::kPlain,
                      "C5 fl (paper 002's baseline): feedback linearisation of the look-ahead point y = [x + L cos φ, "
                      "y + L sin φ], u = D⁻¹(η − L_f²h) with the fixed nominal parameters, PID outer law "
                      "η = ÿ_r − k_p e − k_v ė − k_a ∫e (k_p k_v > k_a checked). velcmd (velocity references) or "
                      "diffdrive (torques, or voltages with motors); needs measured velocity.");
}

ControllerCatalog::Entry AdaptiveFlEntry() {
  return VariantEntry(Variant::kAdaptive,
                      "C5 adaptive-fl (paper 002's comparison): feedback linearisation of the look-ahead point with "
                      "adapted parameters ϑ̂' = Γ1(Wᵀε − σ1(ϑ̂ − ϑ0)), ε = ė + β1 e, PD outer law (SPR: 0 < β1 < k_v).");
}

ControllerCatalog::Entry ArflPidEntry() {
  return VariantEntry(Variant::kAdaptiveRobustPid,
                      "C5 arfl-pid (paper 002, Theorem 1): adaptive feedback linearisation with a PID outer law, "
                      "filtered error ε = ė + β1 e + β2 ∫e (SPR conditions checked), σ-modification, adaptive bound "
                      "ρ̂ = Y α̂ and robust term v_R = −ε ρ̂²/(ρ̂‖ε‖ + γ).");
}

}  // namespace wmrlab

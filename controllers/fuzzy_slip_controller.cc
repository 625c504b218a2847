#include "controllers/fuzzy_slip_controller.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include "controllers/models/plant_models.h"
#include "controllers/numerics/fuzzy_system.h"
#include "controllers/schema_tuned_controller.h"
#include "sim/catalog.h"
#include "sim/diffdrive_plant.h"
#include "sim/disturbance.h"

namespace wmrlab {

namespace {

const char* KindName(FuzzyKind kind) { return kind == FuzzyKind::kType1 ? "fuzzy-t1" : "fuzzy-it2"; }

const nlohmann::json& EmptyArray() {
  static const nlohmann::json empty = nlohmann::json::array();
  return empty;
}

FuzzyRuleBaseParams RuleBaseParams(FuzzyKind kind, const nlohmann::json& p) {
  FuzzyRuleBaseParams rule_base;
  rule_base.inputs = 2;
  rule_base.sets_per_input = p.at("sets_per_input").get<int>();
  rule_base.width = p.at("width").get<double>();
  rule_base.footprint = kind == FuzzyKind::kIntervalType2 ? p.at("footprint").get<double>() : 0.0;
  rule_base.kind = kind;
  if (kind == FuzzyKind::kIntervalType2 && p.at("type_reduction").get<std::string>() == "nie-tan")
    rule_base.type_reduction = TypeReduction::kNieTan;
  return rule_base;
}

}  // namespace

namespace {

class FuzzySlipController final : public SchemaTunedController {
 public:
  FuzzySlipController(FuzzyKind kind, const nlohmann::json& params, const ControllerContext& context)
      : SchemaTunedController(Schema(kind), params), kind_(kind), period_(params.at("period").get<double>()),
        band_(params.at("lambda_band").get<double>()), model_scale_(params.at("model_scale").get<double>()),
        position_fuzzy_(RuleBaseParams(kind, params), {params.at("position_input_range").get<double>(),
                                                       params.at("position_input_range").get<double>()}),
        velocity_fuzzy_(RuleBaseParams(kind, params), {params.at("velocity_input_range").get<double>(),
                                                       params.at("velocity_input_range").get<double>()}) {
    model_ = DiffDriveModelOf(context.plant);
    step_ = period_ > 0 ? period_ : context.dt;
    wheel_speed_limit_ = params.at("wheel_speed_limit").get<double>();
    forward_band_ = params.at("band").get<std::string>() == "forward";
    rate_filter_time_constant_ = params.at("rate_filter_time_constant").get<double>();
    wheel_matrix_ << 1.0 / model_.r, model_.b / model_.r, 1.0 / model_.r, -model_.b / model_.r;
    inverse_inertia_ = (model_scale_ * model_.Inertia()).cwiseInverse();
    velocity_gain_ = wheel_matrix_ * inverse_inertia_.asDiagonal() * model_.InputMatrix();
    velocity_gain_inverse_ = velocity_gain_.inverse();
    const nlohmann::json& truths = params.at("true_disturbances");
    for (std::size_t i = 0; i < truths.size(); ++i) {
      const auto* entry = Disturbances().Find(truths[i].at("type").get<std::string>());
      // The scenario's list position, so a seeded truth draws the same stream as the plant's.
      if (entry) true_disturbances_.push_back(entry->make(truths[i].at("params"), context.seed, static_cast<int>(i)));
    }
    for (int i = 0; i < 2; ++i) {
      const auto k = static_cast<std::size_t>(i);
      position_weights_[k] = Eigen::VectorXd::Zero(position_fuzzy_.rule_count());
      velocity_weights_[k] = Eigen::VectorXd::Zero(velocity_fuzzy_.rule_count());
      position_basis_[k] = Eigen::VectorXd::Zero(position_fuzzy_.rule_count());
      velocity_basis_[k] = Eigen::VectorXd::Zero(velocity_fuzzy_.rule_count());
    }
    ReadTunables();
  }

  static const ParameterSchema& Schema(FuzzyKind kind) {
    auto make = [](FuzzyKind k) {
      ParameterSchema schema{
          Tunable(Positive(Real("lambda_1", 1.0, "1/s", "Λ1: proportional gain of the position loop"))),
          Tunable(AtLeast(Real("lambda_2", 0.25, "1/s²", "Λ2: integral gain of the position loop"), 0.0)),
          Positive(Real("lambda_band", 0.05, "m",
                        "λ: inside |e_p1| < λ the position law uses e_p1 = ±λ in h (eq. 11 switch near the singularity)")),
          Choice("band", "forward", {"forward", "symmetric"},
                 "where h uses e_p1 = λ: forward = e_p1 < λ (never reverses towards a target behind), symmetric = "
                 "|e_p1| < λ (the paper's band; beyond −λ the law turns the robot round)"),
          Tunable(Positive(Real("velocity_lambda_1", 20.0, "1/s", "Λ1 of the wheel-velocity loop"))),
          Tunable(AtLeast(Real("velocity_lambda_2", 50.0, "1/s²", "Λ2 of the wheel-velocity loop"), 0.0)),
          Tunable(AtLeast(Real("gamma_position", 20.0, "", "adaptation gain γ of the position-loop fuzzy weights"), 0.0)),
          Tunable(AtLeast(Real("gamma_velocity", 20.0, "", "adaptation gain γ of the velocity-loop fuzzy weights"), 0.0)),
          Tunable(AtLeast(Real("leakage", 0.01, "1/s", "σ-modification −σφ in both adaptive laws (0 = the paper's law)"), 0.0)),
          Positive(Real("position_input_range", 0.5, "m", "position error that maps to the outermost fuzzy set")),
          Positive(Real("velocity_input_range", 5.0, "rad/s", "wheel-speed error that maps to the outermost fuzzy set")),
          Between(Integer("sets_per_input", 5, "Gaussian sets per fuzzy input (rules = sets²)"), 2, 9),
          Positive(Real("width", 0.6, "", "Gaussian width σ relative to the spacing of the set centres")),
          Positive(Real("wheel_speed_limit", 30.0, "rad/s", "clamp of the wheel-speed command of the position loop")),
          AtLeast(Real("rate_filter_time_constant", 0.02, "s", "filter on the difference quotient of the wheel-speed command"),
                  0.0),
          Positive(Real("model_scale", 1.0, "", "the controller's M̄ and C̄ are the plant's times this (1 = exact)")),
          AtLeast(Real("period", 0.0, "s", "control period; 0 = every integration step"), 0.0),
          Object("true_disturbances",
                 "optional copy of the scenario's disturbances list, evaluated for the diagnostic channels slip_* and "
                 "tau_d_true_* only (the law never reads it)",
                 nlohmann::json::array()),
      };
      if (k == FuzzyKind::kIntervalType2)
        schema.Add(Between(Real("footprint", 0.3, "",
                                "footprint of uncertainty: the IT2 widths span [σ(1 − fou), σ(1 + fou)] (0 = type-1)"),
                           0.0, 1.0));
      if (k == FuzzyKind::kIntervalType2)
        schema.Add(Choice("type_reduction", "karnik-mendel", {"karnik-mendel", "nie-tan"},
                          "karnik-mendel: the exact centroid (y_l + y_r)/2 over switch points; nie-tan: the closed "
                          "form Σ(f_lower + f_upper)φ / Σ(f_lower + f_upper)"));
      return schema;
    };
    static const ParameterSchema type1 = make(FuzzyKind::kType1);
    static const ParameterSchema type2 = make(FuzzyKind::kIntervalType2);
    return kind == FuzzyKind::kType1 ? type1 : type2;
  }

  static nlohmann::json Resolve(FuzzyKind kind, const nlohmann::json& params, const std::string& pointer,
                                              ValidationIssues& issues) {
    // true_disturbances is a list of disturbance specs: checked here, not by the schema (whose
    // object kind takes objects only).
    nlohmann::json rest = params;
    nlohmann::json truths = EmptyArray();
    if (rest.is_object() && rest.contains("true_disturbances")) {
      const nlohmann::json given = rest["true_disturbances"];
      rest.erase("true_disturbances");
      const std::string at = pointer + "/true_disturbances";
      if (!given.is_array()) {
        issues.Add(at, "must be an array of disturbance specs (the scenario's disturbances list)", &given);
      } else {
        for (std::size_t i = 0; i < given.size(); ++i) {
          nlohmann::json spec = Disturbances().ResolveSpec(given[i], at + "/" + std::to_string(i), issues);
          if (!spec.is_null()) truths.push_back(std::move(spec));
        }
      }
    }
    nlohmann::json resolved = Schema(kind).Resolve(rest, pointer, issues);
    resolved["true_disturbances"] = std::move(truths);
    return resolved;
  }

  std::string type() const override { return kind_ == FuzzyKind::kType1 ? "fuzzy-t1" : "fuzzy-it2"; }
  double period() const override { return period_; }
  int command_size() const override { return 2; }
  // The fuzzy outputs ξᵀφ are sums of dimensionless normalised firing strengths ξ times the
  // weights φ, so a loop's weights carry the unit of what it adds to: wheel speed (rad/s) for
  // the position loop, torque (N·m) for the velocity loop.
  std::vector<ChannelSpec> diagnostic_channels() const override {
    std::vector<ChannelSpec> channels = {
        {"e_p1", "m", "position error e_p = R(θ)ᵀ(p_C − p_M), along the robot"},
        {"e_p2", "m", "position error e_p = R(θ)ᵀ(p_C − p_M), across the robot"},
        {"singular_band", "1", "1 while the band near the singularity e_p1 = 0 is in force, else 0"},
        {"wheel_speed_ref_right", "rad/s", "outer loop's wheel-speed command w_d"},
        {"wheel_speed_ref_left", "rad/s", "outer loop's wheel-speed command w_d"},
        {"wheel_speed_right", "rad/s", "measured wheel speed w = X ν"},
        {"wheel_speed_left", "rad/s", "measured wheel speed w = X ν"},
        {"wheel_speed_error_right", "rad/s", "e_v = w_d − w"},
        {"wheel_speed_error_left", "rad/s", "e_v = w_d − w"},
        {"v_d", "m/s", "forward speed of w_d"},
        {"omega_d", "rad/s", "turn rate of w_d"},
        {"fuzzy_position_right", "rad/s", "position loop's fuzzy term ξ_pᵀφ_p"},
        {"fuzzy_position_left", "rad/s", "position loop's fuzzy term ξ_pᵀφ_p"},
        {"fuzzy_velocity_right", "N·m", "velocity loop's fuzzy term ξ_vᵀφ_v"},
        {"fuzzy_velocity_left", "N·m", "velocity loop's fuzzy term ξ_vᵀφ_v"},
        {"weight_norm_position_right", "rad/s", "‖φ_p‖"},
        {"weight_norm_position_left", "rad/s", "‖φ_p‖"},
        {"weight_norm_velocity_right", "N·m", "‖φ_v‖"},
        {"weight_norm_velocity_left", "N·m", "‖φ_v‖"},
        {"weight_centre_position_right", "rad/s", "φ_p of the zero-error rule"},
        {"weight_centre_position_left", "rad/s", "φ_p of the zero-error rule"},
        {"weight_centre_velocity_right", "N·m", "φ_v of the zero-error rule"},
        {"weight_centre_velocity_left", "N·m", "φ_v of the zero-error rule"},
        // The smoothness measure of issue 16's IT2/T1 study: the real acceleration is M⁻¹ times
        // the torque less smooth plant terms, so the torque's rate carries its rough part.
        {"torque_rate_right", "N·m/s", "(τ_k − τ_(k−1)) / h, the commanded torque's rate (0 on the first tick)"},
        {"torque_rate_left", "N·m/s", "(τ_k − τ_(k−1)) / h, the commanded torque's rate (0 on the first tick)"}};
    if (!true_disturbances_.empty())
      channels.insert(channels.end(), {{"slip_right", "m/s", "the scenario's true right wheel slip"},
                                       {"slip_left", "m/s", "the scenario's true left wheel slip"},
                                       {"slip_lateral", "m/s", "the scenario's true lateral slip"},
                                       {"tau_d_true_right", "N·m", "the scenario's true wheel-torque disturbance"},
                                       {"tau_d_true_left", "N·m", "the scenario's true wheel-torque disturbance"}});
    return channels;
  }

  void Reset(const Observation&, const ReferencePoint&) override {
    for (auto& w : position_weights_) w.setZero();
    for (auto& w : velocity_weights_) w.setZero();
    position_integral_.setZero();
    velocity_integral_.setZero();
    previous_torque_.setZero();
    torque_rate_.setZero();
    first_torque_ = true;
    previous_wheel_ref_.setZero();
    wheel_ref_rate_.setZero();
    first_tick_ = true;
  }

  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    const Eigen::VectorXd& measured = in.observation.velocity;
    if (measured.size() < 2) {
      out.failed = true;
      out.failure_message = std::string(KindName(kind_)) + ": the observation carries no velocity";
      return;
    }
    const Eigen::Vector2d nu(measured[0], measured[1]);
    const Eigen::Vector3d& pose = in.observation.pose;
    const ReferencePoint& ref = in.reference;
    const double c = std::cos(pose.z()), s = std::sin(pose.z());
    const Eigen::Vector2d offset = ref.pose.head<2>() - pose.head<2>();
    const Eigen::Vector2d e_p(c * offset.x() + s * offset.y(), -s * offset.x() + c * offset.y());
    const Eigen::Vector2d ref_velocity_body(c * ref.velocity.x() + s * ref.velocity.y(),
                                            -s * ref.velocity.x() + c * ref.velocity.y());

    // ---- Outer loop: position -> wheel-speed command.
    const bool in_band = forward_band_ ? e_p[0] < band_ : std::fabs(e_p[0]) < band_;
    const double e1_used = in_band ? band_ : e_p[0];
    const Eigen::Matrix2d h = PositionMatrix(e1_used, e_p[1]);
    const Eigen::Matrix2d h_inverse = h.inverse();  // det = −e1_used r²/(2b) ≠ 0
    Eigen::Vector2d fuzzy_position;
    for (int i = 0; i < 2; ++i) {
      const auto k = static_cast<std::size_t>(i);
      fuzzy_position[i] = position_fuzzy_.Evaluate(e_p, position_weights_[k], position_basis_[k]);
    }
    const Eigen::Vector2d feedback = lambda_1_ * e_p + lambda_2_ * position_integral_;
    Eigen::Vector2d wheel_ref = -h_inverse * ref_velocity_body + fuzzy_position - h_inverse * feedback;
    const bool finite = wheel_ref.allFinite();
    for (int i = 0; i < 2; ++i) wheel_ref[i] = finite ? std::clamp(wheel_ref[i], -wheel_speed_limit_, wheel_speed_limit_) : 0.0;
    // φ̇_i = −γ ξ_i (hᵀ e)_i − σ φ_i, explicit Euler over the coming interval.
    const Eigen::Vector2d position_drive = h.transpose() * e_p;
    for (int i = 0; i < 2; ++i) {
      const auto k = static_cast<std::size_t>(i);
      position_weights_[k] += step_ * (-gamma_position_ * position_drive[i] * position_basis_[k] -
                                       leakage_ * position_weights_[k]);
    }
    position_integral_ += step_ * e_p;

    // ---- Inner loop: wheel speeds -> torques.
    const Eigen::Vector2d wheel_speed = wheel_matrix_ * nu;
    const Eigen::Vector2d e_v = wheel_ref - wheel_speed;
    if (first_tick_) {
      previous_wheel_ref_ = wheel_ref;
      wheel_ref_rate_.setZero();
    }
    const Eigen::Vector2d raw_rate = (wheel_ref - previous_wheel_ref_) / step_;
    const double keep = rate_filter_time_constant_ > 0 ? std::exp(-step_ / rate_filter_time_constant_) : 0.0;
    wheel_ref_rate_ = raw_rate + keep * (wheel_ref_rate_ - raw_rate);
    previous_wheel_ref_ = wheel_ref;
    first_tick_ = false;

    Eigen::Vector2d fuzzy_velocity;
    for (int i = 0; i < 2; ++i) {
      const auto k = static_cast<std::size_t>(i);
      fuzzy_velocity[i] = velocity_fuzzy_.Evaluate(e_v, velocity_weights_[k], velocity_basis_[k]);
    }
    const Eigen::Vector2d drift =
        wheel_matrix_ * inverse_inertia_.cwiseProduct(model_scale_ * model_.CoriolisTimesVelocity(nu));
    const Eigen::Vector2d velocity_feedback = velocity_lambda_1_ * e_v + velocity_lambda_2_ * velocity_integral_;
    // h_v = −g, so −h_v⁻¹(Λ1 e + Λ2 ∫e) = g⁻¹(Λ1 e + Λ2 ∫e).
    const Eigen::Vector2d torque =
        velocity_gain_inverse_ * (wheel_ref_rate_ + drift) + fuzzy_velocity + velocity_gain_inverse_ * velocity_feedback;
    // φ̇_i = −γ ξ_i (h_vᵀ e_v)_i = γ ξ_i (gᵀ e_v)_i.
    const Eigen::Vector2d velocity_drive = velocity_gain_.transpose() * e_v;
    for (int i = 0; i < 2; ++i) {
      const auto k = static_cast<std::size_t>(i);
      velocity_weights_[k] += step_ * (gamma_velocity_ * velocity_drive[i] * velocity_basis_[k] -
                                       leakage_ * velocity_weights_[k]);
    }
    velocity_integral_ += step_ * e_v;

    torque_rate_ = first_torque_ ? Eigen::Vector2d::Zero() : Eigen::Vector2d((torque - previous_torque_) / step_);
    previous_torque_ = torque;
    first_torque_ = false;
    const Eigen::Vector2d command = model_.motors ? model_.VoltageFor(torque, nu) : torque;
    out.command[0] = command[0];
    out.command[1] = command[1];

    const double v_d = model_.r * (wheel_ref[0] + wheel_ref[1]) / 2.0;
    const double omega_d = model_.r * (wheel_ref[0] - wheel_ref[1]) / (2.0 * model_.b);
    const int centre_p = position_fuzzy_.central_rule(), centre_v = velocity_fuzzy_.central_rule();
    Eigen::Index n = 0;
    for (double value : {e_p[0], e_p[1], in_band ? 1.0 : 0.0, wheel_ref[0], wheel_ref[1], wheel_speed[0], wheel_speed[1],
                         e_v[0], e_v[1], v_d, omega_d, fuzzy_position[0], fuzzy_position[1], fuzzy_velocity[0],
                         fuzzy_velocity[1], position_weights_[0].norm(), position_weights_[1].norm(),
                         velocity_weights_[0].norm(), velocity_weights_[1].norm(), position_weights_[0][centre_p],
                         position_weights_[1][centre_p], velocity_weights_[0][centre_v], velocity_weights_[1][centre_v],
                         torque_rate_[0], torque_rate_[1]})
      out.diagnostics[n++] = value;
    if (!true_disturbances_.empty()) {
      PlantDisturbance truth;
      for (const auto& d : true_disturbances_) d->AddTo(in.observation.t, truth);
      for (double value : {truth.slip[0], truth.slip[1], truth.slip[2], truth.torque[0], truth.torque[1]})
        out.diagnostics[n++] = value;
    }
  }

 private:
  void ReadTunables() override {
    lambda_1_ = params_.at("lambda_1").get<double>();
    lambda_2_ = params_.at("lambda_2").get<double>();
    velocity_lambda_1_ = params_.at("velocity_lambda_1").get<double>();
    velocity_lambda_2_ = params_.at("velocity_lambda_2").get<double>();
    gamma_position_ = params_.at("gamma_position").get<double>();
    gamma_velocity_ = params_.at("gamma_velocity").get<double>();
    leakage_ = params_.at("leakage").get<double>();
  }

  Eigen::Matrix2d PositionMatrix(double e1, double e2) const {  // h
    const double r = model_.r, b = model_.b;
    Eigen::Matrix2d h;
    h << (e2 / b - 1.0) * r / 2.0, -(e2 / b + 1.0) * r / 2.0, -e1 * r / (2.0 * b), e1 * r / (2.0 * b);
    return h;
  }

  FuzzyKind kind_;
  DiffDriveModel model_;  // nominal
  double period_ = 0.0, step_ = 1e-3;
  double lambda_1_ = 1, lambda_2_ = 0.1, band_ = 0.05;
  double velocity_lambda_1_ = 20, velocity_lambda_2_ = 50;
  double gamma_position_ = 1, gamma_velocity_ = 1, leakage_ = 0;
  double wheel_speed_limit_ = 30, rate_filter_time_constant_ = 0.02;
  bool forward_band_ = true;
  Eigen::Matrix2d wheel_matrix_;      // X (nominal)
  Eigen::Matrix2d velocity_gain_;     // g = X M̂⁻¹ B̄
  Eigen::Matrix2d velocity_gain_inverse_;
  Eigen::Vector2d inverse_inertia_;   // M̂⁻¹ diagonal
  double model_scale_ = 1.0;
  FuzzyRuleBase position_fuzzy_, velocity_fuzzy_;
  std::vector<std::unique_ptr<Disturbance>> true_disturbances_;  // diagnostics only
  Eigen::Vector2d previous_torque_ = Eigen::Vector2d::Zero(), torque_rate_ = Eigen::Vector2d::Zero();
  bool first_torque_ = true;

  // Memory restored by Reset.
  std::array<Eigen::VectorXd, 2> position_weights_, velocity_weights_;
  std::array<Eigen::VectorXd, 2> position_basis_, velocity_basis_;  // scratch
  Eigen::Vector2d position_integral_ = Eigen::Vector2d::Zero(), velocity_integral_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d previous_wheel_ref_ = Eigen::Vector2d::Zero(), wheel_ref_rate_ = Eigen::Vector2d::Zero();
  bool first_tick_ = true;
};

}  // namespace

namespace {

ControllerCatalog::Entry KindEntry(FuzzyKind kind) {
  std::string description =
      std::string(kind == FuzzyKind::kType1 ? "C7 type-1" : "C7 interval type-2") +
      " adaptive fuzzy two-loop controller (paper 004): position loop u = −h⁻¹Rᵀṗ_C + ξᵀφ − h⁻¹(Λ1 e + Λ2∫e) "
      "commanding wheel speeds, with the switch near the singular e_p1 = 0 (eq. 11), and a wheel-velocity loop "
      "of the same form commanding torques; adaptive laws φ̇ = −γ ξ hᵀ e. " +
      (kind == FuzzyKind::kType1
           ? std::string("Type-1 Gaussian sets; fuzzy-it2 is the same with an interval type-2 footprint.")
           : std::string("Gaussian sets with uncertain width, exact Karnik-Mendel type reduction; fuzzy-t1 is the "
                         "same rule base without the footprint.")) +
      " diffdrive with measured velocity; built for wheel slip and torque disturbances.";
  return {KindName(kind), std::move(description), FuzzySlipController::Schema(kind),
          [kind](const nlohmann::json& params, const ControllerContext& context) -> std::unique_ptr<Controller> {
            return std::make_unique<FuzzySlipController>(kind, params, context);
          },
          [kind](const nlohmann::json& params, const std::string& pointer, ValidationIssues& issues) {
            return FuzzySlipController::Resolve(kind, params, pointer, issues);
          },
          // its inner loop inverts the wheel dynamics and tracks the measured wheel speeds
          {.plants = {"diffdrive"}, .commands = {kWheelTorques, kMotorVoltages}, .measures = {kPoseSignal, kVelocitySignal}}};
}

}  // namespace

ControllerCatalog::Entry FuzzyT1Entry() { return KindEntry(FuzzyKind::kType1); }
ControllerCatalog::Entry FuzzyIt2Entry() { return KindEntry(FuzzyKind::kIntervalType2); }

}  // namespace wmrlab

#include "controllers/backstepping_observer_controller.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "controllers/assembly/simulation_builder.h"
#include "tests/controllers/closed_loop_run.h"
#include "tests/controllers/scenario_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::ChannelFigures;
using testing::DifferenceFigures;
using testing::Figures;
using testing::LoadPreset;
using testing::MakeController;
using testing::MakePlant;
using testing::RecordedRun;
using testing::RecordingSink;
using testing::RunScenario;

// ---------------------------------------------------------------------------------------------
// Section 1 of the derivation, alone: ν̇_d = α_d + G_d ν and V̇0 = −W0 − c_νᵀ(ν − ν_d), checked
// by finite differences along the error dynamics (E) at random states.

TEST(BacksteppingKinematics, DerivativesAlongTheErrorDynamicsMatchFiniteDifferences) {
  const BacksteppingKinematicGains gains{0.7, 1.3, 2.1};
  std::uint64_t state = 12345;
  auto uniform = [&state](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Vector3d e(uniform(-2, 2), uniform(-2, 2), uniform(-2.5, 2.5));
    ReferencePoint r;
    r.v = uniform(0, 1);
    r.omega = uniform(-1, 1);
    r.dv = uniform(-0.5, 0.5);
    r.domega = uniform(-0.5, 0.5);
    const Eigen::Vector2d nu(uniform(-1, 1), uniform(-1, 1));
    const BacksteppingKinematics k0 = EvaluateBacksteppingKinematics(e, r, gains);
    // One step of (E) and of the reference's speeds, central difference.
    auto at = [&](double h) {
      const Eigen::Vector3d rate(nu[1] * e.y() - nu[0] + r.v * std::cos(e.z()), -nu[1] * e.x() + r.v * std::sin(e.z()),
                                 r.omega - nu[1]);
      ReferencePoint moved = r;
      moved.v += h * r.dv;
      moved.omega += h * r.domega;
      return EvaluateBacksteppingKinematics(e + h * rate, moved, gains);
    };
    const double h = 1e-6;
    const BacksteppingKinematics ahead = at(h), behind = at(-h);
    const Eigen::Vector2d desired_rate = (ahead.desired - behind.desired) / (2 * h);
    EXPECT_NEAR((desired_rate - (k0.drift + k0.gain * nu)).norm(), 0.0, 1e-6 * (1 + desired_rate.norm()))
        << "trial " << trial;
    const double v0_rate = (ahead.v0 - behind.v0) / (2 * h);
    EXPECT_NEAR(v0_rate, -k0.w0 - k0.coupling.dot(nu - k0.desired), 1e-6 * (1 + std::fabs(v0_rate))) << "trial " << trial;
    EXPECT_GE(k0.w0, 0.0);
  }
}

// ---------------------------------------------------------------------------------------------
// A plant whose velocity sensors report NaN: the controller must never read them.

class PoisonedVelocityPlant final : public Plant {
 public:
  explicit PoisonedVelocityPlant(std::unique_ptr<Plant> inner) : inner_(std::move(inner)) {}
  std::string type() const override { return inner_->type(); }
  int state_size() const override { return inner_->state_size(); }
  int input_size() const override { return inner_->input_size(); }
  const std::vector<std::string>& state_names() const override { return inner_->state_names(); }
  const std::vector<std::string>& input_names() const override { return inner_->input_names(); }
  const nlohmann::json& parameters() const override { return inner_->parameters(); }
  Eigen::VectorXd InitialState() const override { return inner_->InitialState(); }
  void Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u, const PlantDisturbance& d,
                  Eigen::VectorXd& dx) const override {
    inner_->Derivative(t, x, u, d, dx);
  }
  void SaturateInput(Eigen::VectorXd& u) const override { inner_->SaturateInput(u); }
  void Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
               Observation& out) const override {
    inner_->Observe(t, x, noise, index, out);
    out.velocity = Eigen::VectorXd::Constant(2, std::numeric_limits<double>::quiet_NaN());
  }
  bool WithinBounds(const Eigen::VectorXd& x) const override { return inner_->WithinBounds(x); }
  PlantPorts ports() const override { return inner_->ports(); }

 private:
  std::unique_ptr<Plant> inner_;
};

// The catalog entry of `name` (the scenario parser already checked it exists).
template <typename Catalog>
const typename Catalog::Entry& EntryOf(const Catalog& registry, const std::string& name) {
  const auto* entry = registry.Find(name);
  if (!entry) throw std::runtime_error("no catalog entry " + name);
  return *entry;
}

RecordedRun RunWithPlant(const json& scenario_json, bool poison) {
  const Scenario scenario = ParseScenario(scenario_json);
  ValidationIssues issues;
  auto plant = EntryOf(Plants(), scenario.plant.type).make(scenario.plant.params);
  if (poison) plant = std::make_unique<PoisonedVelocityPlant>(std::move(plant));
  auto controller = EntryOf(Controllers(), scenario.controller.type)
                        .make(scenario.controller.params, ControllerContext{*plant, scenario.dt, scenario.seed});
  std::vector<std::unique_ptr<Disturbance>> disturbances;
  for (std::size_t i = 0; i < scenario.disturbances.size(); ++i)
    disturbances.push_back(EntryOf(Disturbances(), scenario.disturbances[i].type)
                               .make(scenario.disturbances[i].params, scenario.seed, static_cast<int>(i)));
  SensorNoise noise;
  noise.position_std = scenario.sensor_noise.position_std;
  noise.heading_std = scenario.sensor_noise.heading_std;
  noise.velocity_std = scenario.sensor_noise.velocity_std;
  noise.stream = NoiseStream(scenario.seed, kSensorNoiseStream);
  RunSettings config;
  config.duration = scenario.duration;
  config.dt = scenario.dt;
  config.seed = scenario.seed;
  config.record.rate = scenario.record.rate;
  Simulation simulation(std::move(plant), EntryOf(References(), scenario.reference.type).make(scenario.reference.params),
                        std::move(controller), std::move(disturbances), noise, config);
  RecordedRun run;
  RecordingSink sink(run);
  SampleSink* sinks[] = {&sink};
  simulation.Run(sinks);
  return run;
}

TEST(BacksteppingObserver, ReadsNoVelocityFromThePlant) {
  // The circle preset with its pose noise, on a plant that measures velocity (so a controller
  // could read it) and on the same plant with the velocity channels poisoned with NaN.
  json scenario = LoadPreset("output-feedback-circle");
  scenario["plant"]["params"]["measure_velocity"] = true;
  const RecordedRun honest = RunWithPlant(scenario, false);
  const RecordedRun poisoned = RunWithPlant(scenario, true);
  ASSERT_EQ(poisoned.outcome.status, RunStatus::kFinished) << poisoned.outcome.message;
  ASSERT_EQ(honest.rows.size(), poisoned.rows.size());
  // Bit-identical runs: nothing of the velocity observation reaches the command.
  for (std::size_t i = 0; i < honest.rows.size(); ++i) ASSERT_EQ(honest.rows[i], poisoned.rows[i]) << "sample " << i;
  // And it tracks: the preset's bounds (see below).
  EXPECT_LT(poisoned.MaxPositionError(20.0), 0.01);
  EXPECT_TRUE(std::isfinite(poisoned.Last("v_hat")));
}

// ---------------------------------------------------------------------------------------------
// Sections 2-4: the Lyapunov function along a simulated closed loop.

struct LyapunovTerms {
  double v = 0;        // V
  double parameter_part = 0;  // ½ ϑ̃ᵀ Γ⁻¹ ϑ̃
  double exact = 0;    // V̇ by (14')
  double bound = 0;    // (B)
  double min_eigenvalue = 0;  // of P
  double scale = 0;    // Σ|terms| of (14'), for the tolerance
};

class LyapunovCheck {
 public:
  LyapunovCheck(const json& scenario, double mu1, double mu2) : mu1_(mu1), mu2_(mu2) {
    const auto plant = MakePlant(scenario["plant"]);
    model_ = dynamic_cast<const DiffDrivePlant&>(*plant).model();
    controller_ = MakeController(scenario["controller"], *plant);
    const auto& c = dynamic_cast<const BacksteppingObserverController&>(*controller_);
    gamma_ = c.adaptation_gain();
    const json& p = controller_->parameters();
    gains_ = {p["k"].get<double>(), p["k1"].get<double>(), p["k2"].get<double>()};
    feedback_ = {p["gain_v"].get<double>(), p["gain_omega"].get<double>()};
    lp_ = p["position_gain"].get<double>();
    ltheta_ = p["heading_gain"].get<double>();
    lambda_v_ = p["velocity_gain"].get<double>();
    lambda_w_ = p["turn_rate_gain"].get<double>();
    ValidationIssues issues;
    const json reference = References().ResolveSpec(scenario["reference"], "/reference", issues);
    reference_ = EntryOf(References(), reference["type"].get<std::string>()).make(reference["params"]);
    const double scale = scenario["disturbances"][0]["params"]["scale"].get<double>();
    disturbance_scale_ = scale;
  }

  LyapunovTerms At(const RecordedRun& run, std::size_t i) const {
    auto value = [&](const char* name) { return run.Value(i, name); };
    const double t = value("t");
    const Eigen::Vector2d inertia = model_.Inertia();
    const double m1 = inertia[0], m2 = inertia[1], c = model_.m_c * model_.d;
    const Eigen::Matrix2d M = inertia.asDiagonal();
    const Eigen::Matrix2d B = model_.InputMatrix();
    // δ = B̄ τ_d, τ_d = s [sin(t/20), 2 sin(t/20)] (paper000-torque), and its rate.
    const Eigen::Vector2d tau_d = disturbance_scale_ * std::sin(t / 20) * Eigen::Vector2d(1, 2);
    const Eigen::Vector2d tau_d_rate = disturbance_scale_ * std::cos(t / 20) / 20 * Eigen::Vector2d(1, 2);
    const Eigen::Vector2d delta = B * tau_d, delta_rate = B * tau_d_rate;

    const Eigen::Vector2d nu(value("v"), value("omega")), nu_d(value("v_d"), value("omega_d"));
    const Eigen::Vector2d nu_hat(value("v_hat"), value("omega_hat"));
    const Eigen::Vector2d z = nu - nu_d, nu_tilde = nu - nu_hat;
    const double theta = value("theta");
    const Eigen::Vector2d h(std::cos(theta), std::sin(theta)), h_perp(-std::sin(theta), std::cos(theta));
    const Eigen::Vector2d p_tilde(value("x") - value("x_hat"), value("y") - value("y_hat"));
    const double xi1 = h.dot(p_tilde), xi2 = h_perp.dot(p_tilde);
    const double theta_tilde = WrapAngle(theta - value("theta_hat"));
    BacksteppingObserverController::Parameters estimate, truth;
    estimate << value("mass_hat"), value("inertia_hat"), value("coriolis_hat"), value("disturbance_force_hat"),
        value("disturbance_torque_hat");
    truth << m1, m2, c, delta[0], delta[1];
    const BacksteppingObserverController::Parameters error = truth - estimate;  // ϑ̃
    BacksteppingObserverController::Parameters truth_rate;
    truth_rate << 0, 0, 0, delta_rate[0], delta_rate[1];

    const ReferencePoint r = reference_->At(t);
    const BacksteppingKinematics kin =
        EvaluateBacksteppingKinematics(Eigen::Vector3d(value("x_e"), value("y_e"), value("theta_e")), r, gains_);
    const double v_t = nu_tilde[0], w_t = nu_tilde[1];

    LyapunovTerms out;
    out.parameter_part = 0.5 * error.dot(error.cwiseQuotient(gamma_));
    out.v = kin.v0 + 0.5 * z.dot(M * z) + 0.5 * error.dot(error.cwiseQuotient(gamma_)) + 0.5 * nu_tilde.dot(M * nu_tilde) +
            0.5 * m1 * lambda_v_ * p_tilde.squaredNorm() + 0.5 * m2 * lambda_w_ * theta_tilde * theta_tilde -
            mu1_ * m1 * v_t * xi1 - mu2_ * m2 * w_t * theta_tilde;

    // (14'), term by term.
    const Eigen::Vector2d phi = kin.drift + kin.gain * nu_hat;
    Eigen::Matrix<double, 2, 5> Y = Eigen::Matrix<double, 2, 5>::Zero();
    Y << phi[0], 0, -nu_hat[1] * nu_d[1], 1, 0, 0, phi[1], nu_hat[1] * nu_d[0], 0, 1;
    const Eigen::Vector2d force = B * Eigen::Vector2d(value("u0"), value("u1"));
    const Eigen::Vector2d q_hat(nu_hat[1] * nu_hat[1], -nu_hat[1] * nu_hat[0]);
    const Eigen::Vector2d predicted =
        (force + estimate[2] * q_hat - estimate.tail<2>()).cwiseQuotient(estimate.head<2>());
    Eigen::Matrix<double, 2, 5> Yo;
    Yo << predicted[0], 0, -nu_hat[1] * nu_hat[1], 1, 0, 0, predicted[1], nu_hat[1] * nu_hat[0], 0, 1;
    Eigen::Matrix2d Aq;
    Aq << 0, nu[1] + nu_hat[1], -nu_hat[1], -nu[0];
    const Eigen::Vector2d s(v_t - mu1_ * xi1, w_t - mu2_ * theta_tilde);
    const Eigen::Vector2d j_desired(-nu_d[1], nu_d[0]);
    Eigen::Matrix2d Bz = Eigen::Matrix2d(feedback_.asDiagonal()) - M * kin.gain;
    Bz.col(1) -= c * j_desired;
    const double terms[] = {
        -kin.w0,
        -z.dot(feedback_.cwiseProduct(z)),
        z.dot(Bz * nu_tilde),
        -nu_tilde.dot(Y * error),
        -s.dot(Yo * error),
        c * s.dot(Aq * nu_tilde),
        error.dot(truth_rate.cwiseQuotient(gamma_)),
        -m1 * lambda_v_ * (lp_ - mu1_) * xi1 * xi1,
        -m1 * lambda_v_ * lp_ * xi2 * xi2,
        -m2 * lambda_w_ * (ltheta_ - mu2_) * theta_tilde * theta_tilde,
        -mu1_ * m1 * v_t * v_t,
        -mu2_ * m2 * w_t * w_t,
        mu1_ * m1 * lp_ * v_t * xi1,
        mu2_ * m2 * ltheta_ * w_t * theta_tilde,
        -mu1_ * m1 * nu[1] * v_t * xi2,
    };
    for (double term : terms) {
      out.exact += term;
      out.scale += std::fabs(term);
    }

    // The same as −W0 − XᵀPX + bᵀX + β, X = (z, ṽ, ω̃, ξ1, ξ2, θ̃).
    using Matrix7 = Eigen::Matrix<double, 7, 7>;
    using Vector7 = Eigen::Matrix<double, 7, 1>;
    Vector7 x;
    x << z, v_t, w_t, xi1, xi2, theta_tilde;
    Eigen::Matrix<double, 2, 7> N = Eigen::Matrix<double, 2, 7>::Zero(), S = Eigen::Matrix<double, 2, 7>::Zero();
    N(0, 2) = 1;
    N(1, 3) = 1;
    S = N;
    S(0, 4) = -mu1_;
    S(1, 6) = -mu2_;
    Matrix7 R = Matrix7::Zero();  // quadratic part of V̇ = xᵀ R x
    R.block<2, 2>(0, 0) = -Eigen::Matrix2d(feedback_.asDiagonal());
    R.block<2, 2>(0, 2) = Bz;
    R += c * S.transpose() * Aq * N;
    R(4, 4) -= m1 * lambda_v_ * (lp_ - mu1_);
    R(5, 5) -= m1 * lambda_v_ * lp_;
    R(6, 6) -= m2 * lambda_w_ * (ltheta_ - mu2_);
    R(2, 2) -= mu1_ * m1;
    R(3, 3) -= mu2_ * m2;
    R(2, 4) += mu1_ * m1 * lp_;
    R(3, 6) += mu2_ * m2 * ltheta_;
    R(2, 5) -= mu1_ * m1 * nu[1];
    const Matrix7 P = -0.5 * (R + R.transpose());
    const Vector7 b = -(N.transpose() * (Y * error) + S.transpose() * (Yo * error));
    const double beta = error.dot(truth_rate.cwiseQuotient(gamma_));
    const double quadratic_form = -kin.w0 - x.dot(P * x) + b.dot(x) + beta;
    EXPECT_NEAR(quadratic_form, out.exact, 1e-9 * (1 + out.scale)) << "t = " << t;
    out.min_eigenvalue = Eigen::SelfAdjointEigenSolver<Matrix7>(P, Eigen::EigenvaluesOnly).eigenvalues()[0];
    if (out.min_eigenvalue > 0) out.bound = -kin.w0 - 0.5 * x.dot(P * x) + 0.5 * b.dot(P.ldlt().solve(b)) + beta;
    return out;
  }

 private:
  double mu1_, mu2_;
  DiffDriveModel model_;
  std::unique_ptr<Controller> controller_;
  std::unique_ptr<Reference> reference_;
  BacksteppingObserverController::Parameters gamma_;
  BacksteppingKinematicGains gains_;
  Eigen::Vector2d feedback_;
  double lp_ = 0, ltheta_ = 0, lambda_v_ = 0, lambda_w_ = 0, disturbance_scale_ = 1;
};

TEST(BacksteppingObserver, LyapunovDerivativeAlongTheClosedLoopObeysTheStatedBound) {
  // The circle preset without sensor noise (the derivation assumes the exact pose), the
  // controller and the plant at 0.1 ms so the continuous-time identities hold to ~1e-3,
  // recorded every 1 ms; V̇ by central differences of the recorded V.
  json scenario = LoadPreset("output-feedback-circle");
  scenario["sensor_noise"] = {{"position_std", 0}, {"heading_std", 0}, {"velocity_std", 0}};
  scenario["dt"] = 1e-4;
  scenario["duration"] = 30.0;
  scenario["record"]["rate"] = 1000.0;
  const RecordedRun run = RunScenario(scenario);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  // The analysis constants of W_o (not controller gains): μ1 = μ2 = 3.
  const LyapunovCheck check(scenario, 3.0, 3.0);
  std::vector<LyapunovTerms> terms(run.rows.size());
  for (std::size_t i = 0; i < run.rows.size(); ++i) terms[i] = check.At(run, i);
  const double spacing = run.Value(1, "t") - run.Value(0, "t");
  double worst_identity = 0, worst_margin = std::numeric_limits<double>::infinity(), first_positive = -1;
  double smallest_eigenvalue = std::numeric_limits<double>::infinity();
  int bound_checks = 0, projections = 0;
  for (std::size_t i = 1; i + 1 < run.rows.size(); ++i) {
    const double t = run.Value(i, "t");
    projections += run.Value(i, "projection_active") != 0 ? 1 : 0;
    const double fd = (terms[i + 1].v - terms[i - 1].v) / (2 * spacing);
    // (14') is V̇: the finite difference agrees within 0.1 % of the terms' size (measured: 2.4e-4,
    // the O(h) of the Euler-integrated observer at h = 0.1 ms; halving the c_ν term of the force
    // law, a mistake this test must catch, gives 8.8e-3).
    const double tolerance = 1e-3 * terms[i].scale + 1e-6;
    worst_identity = std::max(worst_identity, std::fabs(fd - terms[i].exact) / (terms[i].scale + 1e-6));
    ASSERT_NEAR(fd, terms[i].exact, tolerance) << "t = " << t;
    if (terms[i].min_eigenvalue > 0) {
      if (first_positive < 0) first_positive = t;
      // (B) bounds V̇ (with the same discretisation allowance).
      ASSERT_LE(fd, terms[i].bound + tolerance) << "t = " << t;
      worst_margin = std::min(worst_margin, terms[i].bound - fd);
      ++bound_checks;
    }
    if (t >= 2.0) smallest_eigenvalue = std::min(smallest_eigenvalue, terms[i].min_eigenvalue);
  }
  std::printf("Lyapunov check over %zu samples: |V'_fd - (14')| <= %.2e of the terms' size; P > 0 from t = %.3f s "
              "(min eigenvalue after 2 s %.3g); (B) checked at %d samples, smallest slack %.3g; V %.3g -> %.3g\n",
              run.rows.size(), worst_identity, first_positive, smallest_eigenvalue, bound_checks, worst_margin,
              terms.front().v, terms.back().v);
  EXPECT_EQ(projections, 0);  // (14') assumes the projection inactive
  EXPECT_GT(smallest_eigenvalue, 0.0);  // P ≻ 0 once the start transient is over
  EXPECT_GT(bound_checks, static_cast<int>(0.9 * static_cast<double>(run.rows.size())));
  // The tracking and observer part of V dies out; the parameter part need not (the circle does
  // not excite the estimates enough to identify m̄, Ī, m_c d, which end where the transient left them).
  const double start = terms.front().v - terms.front().parameter_part, end = terms.back().v - terms.back().parameter_part;
  std::printf("V without the parameter part: %.3g -> %.3g; parameter part %.3g -> %.3g\n", start, end,
              terms.front().parameter_part, terms.back().parameter_part);
  EXPECT_LT(end, 1e-3 * start);
}

// ---------------------------------------------------------------------------------------------
// Paper 000, Figs. 10-11: P2 (paper 000's platform) under τ_d = [sin(t/20), 2 sin(t/20)], pose
// measured with 1 mm / 1 mrad noise, mass, inertia and Coriolis estimates starting 30 % low.

struct OutputFeedbackResult {
  ChannelFigures position;
  double settled_max = 0;
  ChannelFigures velocity_error, turn_rate_error, estimate_right, estimate_left;
  double chattering = 0;
};

OutputFeedbackResult RunOutputFeedbackPreset(const std::string& name, double settle) {
  const json scenario = LoadPreset(name);
  EXPECT_EQ(scenario["controller"]["params"]["true_disturbance"], scenario["disturbances"][0]);
  const RecordedRun run = RunScenario(scenario);
  EXPECT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  OutputFeedbackResult r;
  const json& e = run.outcome.metrics["errors"]["position_error"];
  r.position = {e["rms"].get<double>(), e["e_max"].get<double>(), e["final"].get<double>()};
  r.settled_max = run.MaxPositionError(settle);
  r.velocity_error = DifferenceFigures(run, "v_hat", "v", settle);
  r.turn_rate_error = DifferenceFigures(run, "omega_hat", "omega", settle);
  r.estimate_right = DifferenceFigures(run, "tau_d_estimate_right", "tau_d_true_right", settle);
  r.estimate_left = DifferenceFigures(run, "tau_d_estimate_left", "tau_d_true_left", settle);
  const json& u = run.outcome.metrics["inputs"];
  r.chattering = u["u0"]["chattering_l2"].get<double>() + u["u1"]["chattering_l2"].get<double>();
  std::printf("%-26s position error RMS %.4f m, e_max %.3f m, final %.4f m, max after %.0f s %.4f m; L2(u) %.3f; "
              "observer error RMS v %.4f m/s, omega %.4f rad/s; tau_d estimate error RMS %.3f, %.3f N m; "
              "final estimates m %.2f I %.3f c %.2f\n",
              name.c_str(), r.position.rms, r.position.max, r.position.final, settle, r.settled_max, r.chattering,
              r.velocity_error.rms, r.turn_rate_error.rms, r.estimate_right.rms, r.estimate_left.rms, run.Last("mass_hat"),
              run.Last("inertia_hat"), run.Last("coriolis_hat"));
  return r;
}

TEST(BacksteppingObserver, TracksTheCircleUnderPaper000TorqueFromThePoseAlone) {
  const OutputFeedbackResult r = RunOutputFeedbackPreset("output-feedback-circle", 20.0);
  EXPECT_LT(r.position.rms, 0.06);  // the start is 0.42 m off the circle
  EXPECT_LT(r.position.final, 0.01);
  EXPECT_LT(r.settled_max, 0.01);
  EXPECT_LT(r.velocity_error.rms, 0.005);
  EXPECT_LT(r.turn_rate_error.rms, 0.005);
  EXPECT_LT(r.estimate_right.rms, 0.05);
  EXPECT_LT(r.estimate_left.rms, 0.05);
}

TEST(BacksteppingObserver, TracksTheRectangleUnderPaper000TorqueFromThePoseAlone) {
  // The rectangle's corners make ω_r jump between 0 and 1 rad/s (ω̇_r is an impulse the law
  // does not see): the position error, the observer error and the disturbance estimate are
  // knocked off at each corner (estimate error spikes of about 2 N·m, measured) and recover on
  // the straights; the inertia estimate creeps up at every corner (2.15 at the start, 5.86 at
  // the end against a true 3.07) because d̂ and Î share the corner transients.
  const OutputFeedbackResult r = RunOutputFeedbackPreset("output-feedback-rectangle", 20.0);
  EXPECT_LT(r.position.rms, 0.07);
  EXPECT_LT(r.position.final, 0.01);
  EXPECT_LT(r.settled_max, 0.06);
  EXPECT_LT(r.velocity_error.rms, 0.04);
  EXPECT_LT(r.turn_rate_error.rms, 0.15);
  EXPECT_LT(r.estimate_right.rms, 0.8);
  EXPECT_LT(r.estimate_left.rms, 0.8);
  // On the last straight (t >= 54 s) the estimate is back on the truth.
  const OutputFeedbackResult last = RunOutputFeedbackPreset("output-feedback-rectangle", 54.0);
  EXPECT_LT(last.estimate_right.max, 0.3);
  EXPECT_LT(last.estimate_left.max, 0.3);
  EXPECT_LT(last.settled_max, 0.02);
}

TEST(BacksteppingObserver, WithoutTheDisturbanceEstimateTheSameGainsLoseTheCircle) {
  // The paper adapts only mass and inertia; with K = diag(100, 10) the paper's τ_d (≈ 30 N on a
  // 30 kg robot) then drives the robot off the circle: this is why ϑ carries δ (our addition).
  json scenario = LoadPreset("output-feedback-circle");
  scenario["controller"]["params"]["adaptation_gain"] = {10.0, 1.0, 1.0, 0.0, 0.0};
  const RecordedRun run = RunScenario(scenario);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  const double rms = run.outcome.metrics["errors"]["position_error"]["rms"].get<double>();
  std::printf("circle without the disturbance estimate: position error RMS %.3f m, max after 20 s %.3f m\n", rms,
              run.MaxPositionError(20.0));
  EXPECT_GT(run.MaxPositionError(20.0), 0.5);
}

TEST(BacksteppingObserver, RefusesWhatItCannotDrive) {
  const json spec = {{"type", "backstepping-observer"}, {"params", json::object()}};
  EXPECT_EQ(testing::Refusal(spec, {{"type", "unicycle"}}),
            "/controller/type: must fit the scenario's plant (backstepping-observer drives plants diffdrive; the "
            "plant is \"unicycle\"), got \"backstepping-observer\"");
  EXPECT_EQ(testing::Refusal(spec, {{"type", "diffdrive"}, {"params", {{"motors", true}}}}),
            "/controller/type: must fit the scenario's plant (backstepping-observer commands wheel torques; the "
            "plant \"diffdrive\" takes motor voltages), got \"backstepping-observer\"");
  ValidationIssues issues;
  Controllers().ResolveSpec(
      {{"type", "backstepping-observer"},
       {"params", {{"k", 1.0}, {"estimate_bounds", {0.5, 2.0}}, {"initial_estimate_scale", {0.3, 1.0, 1.0}}}}},
      "/controller", issues);
  EXPECT_EQ(issues.Message(), "/controller/params/k: must be in [0.01, 0.99], got 1.0");
  issues = ValidationIssues();
  Controllers().ResolveSpec(
      {{"type", "backstepping-observer"}, {"params", {{"estimate_bounds", {0.5, 2.0}}, {"initial_estimate_scale", {0.3, 1.0, 1.0}}}}},
      "/controller", issues);
  EXPECT_EQ(issues.Message(), "/controller/params/initial_estimate_scale/0: must lie within estimate_bounds [0.5, 2.0], got 0.3");
}

}  // namespace
}  // namespace wmrlab

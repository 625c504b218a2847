#include "controllers/numerics/tube_mpc_problem.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace wmrlab {

namespace {

// S = sin(ωδ)/ω, C = (1 − cos ωδ)/ω and their ω-derivatives: the displacement of a unicycle
// driving one interval δ at unit speed and turn rate ω, in its starting frame.
struct ArcTerms {
  double s, c, ds, dc;
};

ArcTerms Arc(double omega, double delta) {
  const double phi = omega * delta;
  double sinc, cosc, dsinc, dcosc;  // functions of φ; S = δ sinc(φ), dS/dω = δ² sinc'(φ)
  if (std::fabs(phi) < 0.05) {
    // Taylor series: the closed forms below lose digits to cancellation as φ → 0; at
    // |φ| < 0.05 the first omitted term is below 1e-17 relative.
    const double p2 = phi * phi;
    sinc = 1.0 - p2 / 6.0 * (1.0 - p2 / 20.0 * (1.0 - p2 / 42.0 * (1.0 - p2 / 72.0)));
    cosc = phi / 2.0 * (1.0 - p2 / 12.0 * (1.0 - p2 / 30.0 * (1.0 - p2 / 56.0 * (1.0 - p2 / 90.0))));
    dsinc = phi * (-1.0 / 3.0 + p2 * (1.0 / 30.0 + p2 * (-1.0 / 840.0 + p2 / 45360.0)));
    dcosc = 0.5 + p2 * (-1.0 / 8.0 + p2 * (1.0 / 144.0 + p2 * (-1.0 / 5760.0 + p2 / 403200.0)));
  } else {
    const double sp = std::sin(phi), cp = std::cos(phi);
    sinc = sp / phi;
    cosc = (1.0 - cp) / phi;
    dsinc = (phi * cp - sp) / (phi * phi);
    dcosc = (phi * sp - (1.0 - cp)) / (phi * phi);
  }
  return {delta * sinc, delta * cosc, delta * delta * dsinc, delta * delta * dcosc};
}

// Rows of the input-tube and terminal-set faces: ±first ± second.
constexpr double kFaceSigns[4][2] = {{1, 1}, {1, -1}, {-1, 1}, {-1, -1}};

}  // namespace

Eigen::Vector3d ErrorTransition(const Eigen::Vector3d& e, const Eigen::Vector2d& u, const ReferenceMotion& reference,
                                double look_ahead, double delta, Eigen::Matrix3d* A, Eigen::Matrix<double, 3, 2>* B) {
  const double v = u.x(), omega = u.y();
  const ArcTerms robot = Arc(omega, delta);
  const ArcTerms arc_r = Arc(reference.omega, delta);
  const double ct = std::cos(e.z()), st = std::sin(e.z());
  // Reference displacement in its own frame: ∫R(ω_r t) dt [v_r, w_r] = [[S, −C], [C, S]] [v_r, w_r].
  const Eigen::Vector2d d_r(reference.v * arc_r.s - reference.lateral * arc_r.c,
                            reference.v * arc_r.c + reference.lateral * arc_r.s);
  // p = (e_xy + [d, 0]) + R(θ_e) d_r − d_robot, in the robot's frame at the interval start: the
  // axle's error; the point d ahead is [d, 0] behind it in every robot frame.
  const Eigen::Vector2d p(e.x() + look_ahead + ct * d_r.x() - st * d_r.y() - v * robot.s,
                          e.y() + st * d_r.x() + ct * d_r.y() - v * robot.c);
  const double phi = omega * delta;
  const double cf = std::cos(phi), sf = std::sin(phi);
  // e⁺_xy = R(φ)ᵀ p − [d, 0] with R(φ)ᵀ = [[c, s], [−s, c]].
  const Eigen::Vector3d next(cf * p.x() + sf * p.y() - look_ahead, -sf * p.x() + cf * p.y(),
                             e.z() + (reference.omega - omega) * delta);
  if (A) {
    // ∂p/∂θ_e = R'(θ_e) d_r with R' = [[−s, −c], [c, −s]].
    const Eigen::Vector2d dp_dtheta(-st * d_r.x() - ct * d_r.y(), ct * d_r.x() - st * d_r.y());
    *A << cf, sf, cf * dp_dtheta.x() + sf * dp_dtheta.y(),  //
        -sf, cf, -sf * dp_dtheta.x() + cf * dp_dtheta.y(),  //
        0, 0, 1;
  }
  if (B) {
    // ∂p/∂v = −[S, C]; ∂p/∂ω = −v [S', C']; d(R(φ)ᵀ)/dφ = [[−s, c], [−c, −s]], dφ/dω = δ.
    const Eigen::Vector2d dp_dv(-robot.s, -robot.c);
    const Eigen::Vector2d dp_domega(-v * robot.ds, -v * robot.dc);
    *B << cf * dp_dv.x() + sf * dp_dv.y(),
        delta * (-sf * p.x() + cf * p.y()) + cf * dp_domega.x() + sf * dp_domega.y(),  //
        -sf * dp_dv.x() + cf * dp_dv.y(),
        delta * (-cf * p.x() - sf * p.y()) - sf * dp_domega.x() + cf * dp_domega.y(),  //
        0, -delta;
  }
  return next;
}

Eigen::Vector3d UnicycleArcStep(const Eigen::Vector3d& pose, const Eigen::Vector2d& u, double delta) {
  const ArcTerms arc = Arc(u.y(), delta);
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const double forward = u.x() * arc.s, left = u.x() * arc.c;
  return {pose.x() + c * forward - s * left, pose.y() + s * forward + c * left, pose.z() + u.y() * delta};
}

TubeMpcProblem::TubeMpcProblem(const TubeMpcSettings& settings) : settings_(settings) {
  assert(settings.horizon >= 1 && settings.delta > 0);
  const int n_stages = settings_.horizon;
  variable_count_ = 2 * n_stages + (has_slack() ? 1 : 0);
  terminal_faces_ = settings_.terminal == TerminalConstraintMode::kNone ? 0
                    : settings_.k3_terminal > 0                      ? 2 * kTerminalConstraints
                                                                     : kTerminalConstraints;
  constraint_count_ = kStageConstraints * n_stages + terminal_faces_;
  const auto stages = static_cast<std::size_t>(n_stages);
  cached_z_.assign(static_cast<std::size_t>(variable_count_), 0.0);
  errors_.assign(stages + 1, Eigen::Vector3d::Zero());
  state_jacobians_.assign(stages, Eigen::Matrix3d::Zero());
  input_jacobians_.assign(stages, Eigen::Matrix<double, 3, 2>::Zero());
  terminal_sensitivities_.assign(stages, Eigen::Matrix<double, 3, 2>::Zero());
  state_sensitivity_.setZero(3, 2 * n_stages);
  next_sensitivity_.setZero(3, 2 * n_stages);
}

void TubeMpcProblem::UpdateSettings(const TubeMpcSettings& settings) {
  assert(settings.horizon == settings_.horizon && settings.terminal == settings_.terminal &&
         (settings.k3_terminal > 0) == (settings_.k3_terminal > 0));
  settings_ = settings;
  cache_valid_ = false;
}

void TubeMpcProblem::SetMeasuredError(const Eigen::Vector3d& e0, double v_r, double omega_r) {
  SetMeasuredError(e0, ReferenceMotion{v_r, 0.0, omega_r});
}

void TubeMpcProblem::SetMeasuredError(const Eigen::Vector3d& e0, const ReferenceMotion& reference) {
  e0_ = e0;
  reference_ = reference;
  cache_valid_ = false;
}

void TubeMpcProblem::Evaluate(const double* z, bool with_derivatives) {
  const int n = 2 * settings_.horizon;  // the slack does not enter the dynamics
  if (cache_valid_ && (cache_has_derivatives_ || !with_derivatives) &&
      std::equal(z, z + n, cached_z_.begin()))
    return;
  errors_[0] = e0_;
  for (int i = 0; i < settings_.horizon; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Eigen::Vector2d u(z[2 * i], z[2 * i + 1]);
    errors_[k + 1] = ErrorTransition(errors_[k], u, reference_, settings_.look_ahead, settings_.delta,
                                     with_derivatives ? &state_jacobians_[k] : nullptr,
                                     with_derivatives ? &input_jacobians_[k] : nullptr);
  }
  if (with_derivatives) {
    // ∂e_N/∂u_i = G_{i+1} B_i with G_N = I, G_i = G_{i+1} A_i.
    Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
    for (int i = settings_.horizon - 1; i >= 0; --i) {
      const auto k = static_cast<std::size_t>(i);
      terminal_sensitivities_[k] = G * input_jacobians_[k];
      G = G * state_jacobians_[k];
    }
  }
  std::copy(z, z + n, cached_z_.begin());
  cache_valid_ = true;
  cache_has_derivatives_ = with_derivatives;
}

void TubeMpcProblem::StageResiduals(const Eigen::Vector3d& e, double v, double omega, double* r,
                                    Eigen::Matrix<double, 5, 3>* Je, Eigen::Matrix<double, 5, 2>* Ju) const {
  const double sq_x = std::sqrt(settings_.q_x), sq_y = std::sqrt(settings_.q_y);
  const double sr_1 = std::sqrt(settings_.r_1), sr_2 = std::sqrt(settings_.r_2);
  const double ct = std::cos(e.z()), st = std::sin(e.z());
  const bool paper = settings_.cost_reading == TubeMpcCostReading::kPaperEq9;
  const double sq_theta = paper ? 0.0 : std::sqrt(settings_.q_heading);
  r[0] = sq_x * e.x();
  r[1] = sq_y * e.y();
  r[2] = sq_theta * e.z();
  // R(θ_e) [v_r, w_r]: the reference's velocity in the robot frame (w_r = 0: [v_r cos, v_r sin]).
  const double v_r = reference_.v, w_r = reference_.lateral;
  const double along = v_r * ct - w_r * st, across = v_r * st + w_r * ct;
  r[3] = sr_1 * (v - along);  // −(first component of u_e, eq. 8)
  r[4] = paper ? sr_2 * across : sr_2 * (omega - reference_.omega);
  if (Je) {
    Je->setZero();
    (*Je)(0, 0) = sq_x;
    (*Je)(1, 1) = sq_y;
    (*Je)(2, 2) = sq_theta;
    (*Je)(3, 2) = sr_1 * across;
    (*Je)(4, 2) = paper ? sr_2 * along : 0.0;
  }
  if (Ju) {
    Ju->setZero();
    (*Ju)(3, 0) = sr_1;
    (*Ju)(4, 1) = paper ? 0.0 : sr_2;
  }
}

void TubeMpcProblem::TerminalResiduals(const Eigen::Vector3d& e, double* r, Eigen::Matrix<double, 3, 3>* Je) const {
  const double half = std::sqrt(0.5), sw = std::sqrt(settings_.terminal_heading_weight);
  r[0] = half * e.x();
  r[1] = half * e.y();
  r[2] = sw * e.z();
  if (Je) *Je = Eigen::Vector3d(half, half, sw).asDiagonal();
}

double TubeMpcProblem::Objective(const double* z, double* gradient) {
  Evaluate(z, gradient != nullptr);
  const int N = settings_.horizon;
  const double delta = settings_.delta;
  double r[kStageResiduals];
  double cost = 0.0;
  for (int i = 0; i < N; ++i) {
    StageResiduals(errors_[static_cast<std::size_t>(i)], z[2 * i], z[2 * i + 1], r, nullptr, nullptr);
    for (double value : r) cost += delta * value * value;
  }
  double rN[kTerminalResiduals];
  Eigen::Matrix3d JeN;
  TerminalResiduals(errors_.back(), rN, gradient ? &JeN : nullptr);
  for (double value : rN) cost += value * value;
  if (has_slack()) cost += settings_.slack_weight * z[2 * N];
  if (!gradient) return cost;

  // Adjoint pass: λ_N = ∂Φ/∂e_N, λ_i = ∂L_i/∂e_i + A_iᵀ λ_{i+1}, ∂J/∂u_i = ∂L_i/∂u_i + B_iᵀ λ_{i+1}.
  Eigen::Vector3d lambda = 2.0 * JeN.transpose() * Eigen::Map<const Eigen::Vector3d>(rN);
  Eigen::Matrix<double, 5, 3> Je;
  Eigen::Matrix<double, 5, 2> Ju;
  for (int i = N - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    StageResiduals(errors_[k], z[2 * i], z[2 * i + 1], r, &Je, &Ju);
    const Eigen::Map<const Eigen::Matrix<double, 5, 1>> rv(r);
    const Eigen::Vector2d g = 2.0 * delta * Ju.transpose() * rv + input_jacobians_[k].transpose() * lambda;
    gradient[2 * i] = g.x();
    gradient[2 * i + 1] = g.y();
    lambda = 2.0 * delta * Je.transpose() * rv + state_jacobians_[k].transpose() * lambda;
  }
  if (has_slack()) gradient[2 * N] = settings_.slack_weight;
  return cost;
}

void TubeMpcProblem::Constraints(const double* z, double* values, double* jacobian) {
  const int N = settings_.horizon;
  const int n = variable_count_;
  const double a = settings_.a, b = settings_.b, lambda = settings_.lambda_tube;
  if (jacobian) std::fill(jacobian, jacobian + static_cast<std::ptrdiff_t>(constraint_count_) * n, 0.0);
  for (int i = 0; i < N; ++i) {
    for (int f = 0; f < kStageConstraints; ++f) {
      const int row = kStageConstraints * i + f;
      values[row] = kFaceSigns[f][0] * z[2 * i] / a + kFaceSigns[f][1] * z[2 * i + 1] / b - lambda;
      if (jacobian) {
        jacobian[row * n + 2 * i] = kFaceSigns[f][0] / a;
        jacobian[row * n + 2 * i + 1] = kFaceSigns[f][1] / b;
      }
    }
  }
  if (settings_.terminal == TerminalConstraintMode::kNone) return;
  Evaluate(z, jacobian != nullptr);
  const Eigen::Vector3d& eN = errors_.back();
  const double slack = has_slack() ? z[2 * N] : 0.0;
  const double bound = settings_.TerminalBound();
  for (int f = 0; f < terminal_faces_; ++f) {
    const int row = kStageConstraints * N + f;
    const Eigen::Vector3d face = TerminalFaceNormal(f);
    const double cx = face.x(), cy = face.y(), ct = face.z();
    values[row] = cx * eN.x() + cy * eN.y() + ct * eN.z() - bound - slack;
    if (!jacobian) continue;
    for (int i = 0; i < N; ++i) {
      const Eigen::Matrix<double, 3, 2>& T = terminal_sensitivities_[static_cast<std::size_t>(i)];
      jacobian[row * n + 2 * i] = cx * T(0, 0) + cy * T(1, 0) + ct * T(2, 0);
      jacobian[row * n + 2 * i + 1] = cx * T(0, 1) + cy * T(1, 1) + ct * T(2, 1);
    }
    if (has_slack()) jacobian[row * n + 2 * N] = -1.0;
  }
}

Eigen::Vector2d TubeMpcProblem::InputFaceNormal(int f) const {
  return {kFaceSigns[f][0] / settings_.a, kFaceSigns[f][1] / settings_.b};
}

Eigen::Vector3d TubeMpcProblem::TerminalFaceNormal(int f) const {
  // Faces 0-3: ±k1 x ± k2 y (+ k3 θ when there are 8); faces 4-7 the same with − k3 θ.
  const double ct = terminal_faces_ == kTerminalConstraints ? 0.0 : (f < 4 ? 1.0 : -1.0) * settings_.k3_terminal;
  return {kFaceSigns[f % 4][0] * settings_.k1, kFaceSigns[f % 4][1] * settings_.k2, ct};
}

void TubeMpcProblem::StageModels(const double* z, StageModel* stages, TerminalModel& terminal) {
  Evaluate(z, true);
  const double root_delta = std::sqrt(settings_.delta);
  for (int i = 0; i < settings_.horizon; ++i) {
    const auto k = static_cast<std::size_t>(i);
    StageModel& stage = stages[k];
    StageResiduals(errors_[k], z[2 * i], z[2 * i + 1], stage.r.data(), &stage.Je, &stage.Ju);
    stage.r *= root_delta;
    stage.Je *= root_delta;
    stage.Ju *= root_delta;
    stage.A = state_jacobians_[k];
    stage.B = input_jacobians_[k];
  }
  terminal.e = errors_.back();
  TerminalResiduals(terminal.e, terminal.r.data(), &terminal.Je);
}

void TubeMpcProblem::Bounds(double* lower, double* upper) const {
  const double v_max = settings_.a * settings_.lambda_tube, omega_max = settings_.b * settings_.lambda_tube;
  for (int i = 0; i < settings_.horizon; ++i) {
    lower[2 * i] = -v_max;
    upper[2 * i] = v_max;
    lower[2 * i + 1] = -omega_max;
    upper[2 * i + 1] = omega_max;
  }
  if (has_slack()) {
    lower[2 * settings_.horizon] = 0.0;
    upper[2 * settings_.horizon] = std::numeric_limits<double>::infinity();
  }
}

void TubeMpcProblem::Residuals(const double* z, double* residuals, double* jacobian) {
  Evaluate(z, jacobian != nullptr);
  const int N = settings_.horizon;
  const int n = variable_count_;
  const double root_delta = std::sqrt(settings_.delta);
  if (jacobian) {
    std::fill(jacobian, jacobian + static_cast<std::ptrdiff_t>(residual_count()) * n, 0.0);
    state_sensitivity_.setZero();  // ∂e_0/∂z = 0: the starting point is fixed
  }
  Eigen::Matrix<double, 5, 3> Je;
  Eigen::Matrix<double, 5, 2> Ju;
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    double* r = residuals + kStageResiduals * i;
    StageResiduals(errors_[k], z[2 * i], z[2 * i + 1], r, jacobian ? &Je : nullptr, jacobian ? &Ju : nullptr);
    for (int j = 0; j < kStageResiduals; ++j) r[j] *= root_delta;
    if (!jacobian) continue;
    for (int j = 0; j < kStageResiduals; ++j) {
      double* row = jacobian + static_cast<std::ptrdiff_t>(kStageResiduals * i + j) * n;
      // Only u_0..u_{i−1} move e_i; u_i enters directly.
      for (int col = 0; col < 2 * i; ++col)
        row[col] = root_delta * (Je(j, 0) * state_sensitivity_(0, col) + Je(j, 1) * state_sensitivity_(1, col) +
                                 Je(j, 2) * state_sensitivity_(2, col));
      row[2 * i] = root_delta * Ju(j, 0);
      row[2 * i + 1] = root_delta * Ju(j, 1);
    }
    // ∂e_{i+1}/∂z = A_i ∂e_i/∂z + B_i E_i.
    next_sensitivity_.leftCols(2 * i).noalias() = state_jacobians_[k] * state_sensitivity_.leftCols(2 * i);
    next_sensitivity_.middleCols(2 * i, 2) = input_jacobians_[k];
    state_sensitivity_.leftCols(2 * i + 2) = next_sensitivity_.leftCols(2 * i + 2);
  }
  double* rN = residuals + kStageResiduals * N;
  Eigen::Matrix3d JeN;
  TerminalResiduals(errors_.back(), rN, jacobian ? &JeN : nullptr);
  if (!jacobian) return;
  for (int j = 0; j < kTerminalResiduals; ++j) {
    double* row = jacobian + static_cast<std::ptrdiff_t>(kStageResiduals * N + j) * n;
    for (int col = 0; col < 2 * N; ++col)
      row[col] = JeN(j, 0) * state_sensitivity_(0, col) + JeN(j, 1) * state_sensitivity_(1, col) +
                 JeN(j, 2) * state_sensitivity_(2, col);
  }
}

void TubeMpcProblem::TerminalPosition(const double* z, Eigen::Vector2d& position, double* jacobian) {
  Evaluate(z, jacobian != nullptr);
  position = errors_.back().head<2>();
  if (!jacobian) return;
  const int n = variable_count_;
  std::fill(jacobian, jacobian + 2 * n, 0.0);
  for (int i = 0; i < settings_.horizon; ++i) {
    const Eigen::Matrix<double, 3, 2>& T = terminal_sensitivities_[static_cast<std::size_t>(i)];
    jacobian[2 * i] = T(0, 0);
    jacobian[2 * i + 1] = T(0, 1);
    jacobian[n + 2 * i] = T(1, 0);
    jacobian[n + 2 * i + 1] = T(1, 1);
  }
}

double TubeMpcProblem::InputTube(double v, double omega) const {
  return std::fabs(v) / settings_.a + std::fabs(omega) / settings_.b;
}

double TubeMpcProblem::InputViolation(const double* z) const {
  double worst = 0.0;
  for (int i = 0; i < settings_.horizon; ++i) {
    const double tube = InputTube(z[2 * i], z[2 * i + 1]);
    if (!std::isfinite(tube)) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, tube - settings_.lambda_tube);
  }
  return worst;
}

double TubeMpcProblem::TerminalMeasure(const double* z) {
  Evaluate(z, false);
  const Eigen::Vector3d& eN = errors_.back();
  return settings_.k1 * std::fabs(eN.x()) + settings_.k2 * std::fabs(eN.y()) +
         (terminal_faces_ > kTerminalConstraints ? settings_.k3_terminal * std::fabs(eN.z()) : 0.0);
}

double TubeMpcProblem::TerminalExcess(const double* z) {
  const double measure = TerminalMeasure(z);
  if (!std::isfinite(measure)) return std::numeric_limits<double>::infinity();
  return std::max(0.0, measure - settings_.TerminalBound());
}

Eigen::Vector2d TubeMpcProblem::ProjectToInputSet(const Eigen::Vector2d& u) const {
  if (!u.allFinite()) return Eigen::Vector2d::Zero();
  const double tube = InputTube(u.x(), u.y());
  // The slack of a few ulps keeps the projection idempotent: a scaled command may land an ulp
  // outside, and projecting it again must not move it.
  if (tube <= settings_.lambda_tube * (1.0 + 1e-12)) return u;
  return u * (settings_.lambda_tube / tube);
}

void TubeMpcProblem::SetSlackFromExcess(double* z) {
  if (has_slack()) z[2 * settings_.horizon] = TerminalExcess(z);
}

void TubeMpcProblem::TerminalControllerPlan(const KanayamaGains& gains, double* z) {
  Eigen::Vector3d e = e0_;
  for (int i = 0; i < settings_.horizon; ++i) {
    const Eigen::Vector2d u = ProjectToInputSet(KanayamaLaw(e, reference_.v, reference_.omega, gains));
    z[2 * i] = u.x();
    z[2 * i + 1] = u.y();
    e = ErrorTransition(e, u, reference_, settings_.look_ahead, settings_.delta);
  }
  SetSlackFromExcess(z);
}

void TubeMpcProblem::ShiftedPlan(const double* previous, const KanayamaGains& gains, double* z) {
  const int N = settings_.horizon;
  Eigen::Vector3d e = e0_;
  for (int i = 0; i + 1 < N; ++i) {
    const Eigen::Vector2d u = ProjectToInputSet(Eigen::Vector2d(previous[2 * i + 2], previous[2 * i + 3]));
    z[2 * i] = u.x();
    z[2 * i + 1] = u.y();
    e = ErrorTransition(e, u, reference_, settings_.look_ahead, settings_.delta);
  }
  const Eigen::Vector2d last = ProjectToInputSet(KanayamaLaw(e, reference_.v, reference_.omega, gains));
  z[2 * N - 2] = last.x();
  z[2 * N - 1] = last.y();
  SetSlackFromExcess(z);
}

}  // namespace wmrlab

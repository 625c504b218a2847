#pragma once
// The horizon problem of the robust tube MPC (paper 000, Algorithm 1, eqs. 5-10), independent of
// any solver: the discretised error model with its exact Jacobians, the cost with its exact
// gradient (adjoint pass), the constraints with their exact Jacobian, the Gauss-Newton residual
// form of the cost, and the terminal (Kanayama) controller rolled out as a plan.
//
// Error model (paper 000 eqs. 6-8), robot-frame error e = [x_e, y_e, θ_e], input u = [v, ω]:
//   ẋ_e = ω y_e − v + v_r cos θ_e,   ẏ_e = −ω x_e + v_r sin θ_e,   θ̇_e = ω_r − ω.
// Discretisation: EXACT for a zero-order hold. With u and (v_r, ω_r) held constant over one
// interval δ, robot and reference both move along circular arcs, so the error after δ is
//   d   = v   [S(ω),   C(ω)]     robot displacement in its own frame at the interval start
//   d_r = v_r [S(ω_r), C(ω_r)]   reference displacement in its own frame
//   e⁺_xy = R(ωδ)ᵀ (e_xy + R(θ_e) d_r − d),   θ⁺_e = θ_e + (ω_r − ω) δ
// with S(ω) = sin(ωδ)/ω, C(ω) = (1 − cos ωδ)/ω (series near ω = 0). This is the flow of the ODE
// above, not an approximation of it, so the prediction matches the `unicycle` plant to the
// plant integrator's accuracy; θ_e is not wrapped inside the horizon (keeps the map smooth).
// The reference's v_r, ω_r are held over the horizon at the values of the current
// ReferencePoint (the controller sees only that point), which is exact for paper 000's
// constant-speed circle.
//
// Generalisation for paper 001's formation followers (controllers/formation_dmpc_controller.h):
// the reference may also move sideways in its own frame (body velocity [v_r, w_r], a formation
// slot L at bearing ψ from a turning leader moves with w_r = L ω_i cos ψ), so d_r above becomes
// [[S(ω_r), −C(ω_r)], [C(ω_r), S(ω_r)]] [v_r, w_r]; the error may be that of a point d ahead of
// the axle (look_ahead: e_xy = R(θ)ᵀ[p_r − p] − [d, 0]), whose map is the axle's map applied to
// e_xy + [d, 0] and shifted back; and the terminal set may weigh the heading too,
// k1|x_e,N| + k2|y_e,N| + k3|θ_e,N| ≤ bound (8 faces), with its own bound (paper 001 eq. 8:
// a(1 − λ_r)). With w_r = 0, d = 0, k3 = 0 and bound a λ_tube everything is paper 000's problem.
// In the costs v_r cos θ_e becomes the x-part of R(θ_e)[v_r, w_r] (the speed that holds x_e
// still) and paper-eq9's v_r sin θ_e its y-part.
//
// Decision variables z = [v_0, ω_0, …, v_{N−1}, ω_{N−1}] (+ one slack s for a soft terminal set).
// Cost (left-point rule of eq. 9's integral), e_0 = the measured error:
//   J = Σ_{i<N} δ ‖r(e_i, u_i)‖² + ½ (x_e,N² + y_e,N²) + w_θN θ_e,N² (+ ρ s)
//   "paper-eq9": r = [√q1 x_e, √q2 y_e, √r1 (v − v_r cos θ_e), √r2 v_r sin θ_e] — Q on (x_e, y_e),
//                R on u_e of eq. 8, ω not penalised; w_θN (default 0.01) stops backwards driving.
//   "tracking":  r = [√q1 x_e, √q2 y_e, √q_θ θ_e, √r1 (v − v_r cos θ_e), √r2 (ω − ω_r)].
// Constraints c(z) ≤ 0:
//   input tube (eq. 9's U_tube), 4 per stage:  ±v_i/a ± ω_i/b − λ_tube ≤ 0
//   terminal set (eq. 10), hard: ±k1 x_e,N ± k2 y_e,N − a λ_tube ≤ 0 (the four faces of
//   k1|x| + k2|y| ≤ aλ, smooth in z); soft: the same minus s, s ≥ 0, ρ s added to the cost;
//   none: no terminal constraint.
// Bounds: |v| ≤ a λ_tube, |ω| ≤ b λ_tube (implied by the tube; given to solvers that use bounds).

#include <vector>

#include <Eigen/Core>

#include "controllers/models/kanayama_law.h"

namespace wmrlab {

enum class TubeMpcCostReading { kPaperEq9, kTracking };
enum class TerminalConstraintMode { kHard, kSoft, kNone };

struct TubeMpcSettings {
  int horizon = 10;       // N
  double delta = 0.1;     // δ [s]
  TubeMpcCostReading cost_reading = TubeMpcCostReading::kPaperEq9;
  double q_x = 0.4, q_y = 0.4;      // Q on x_e, y_e [1/(m²·s)]
  double r_1 = 0.2, r_2 = 0.2;      // R [s/m²]; tracking: r_2 on (ω − ω_r) [s/rad²]
  double q_heading = 0.4;           // tracking only: weight on θ_e² [1/(rad²·s)]
  double terminal_heading_weight = 0.01;  // w_θN on θ_e,N² [1/rad²]
  double a = 2.0;                   // speed scale of the input tube [m/s]
  double b = 2.0;                   // turn-rate scale of the input tube [rad/s]
  double lambda_tube = 0.6636;      // λ_tube
  double k1 = 1.2, k2 = 1.2;        // terminal-set gains [1/s]
  TerminalConstraintMode terminal = TerminalConstraintMode::kHard;
  double slack_weight = 1000.0;     // ρ [cost per m/s of terminal-set excess]
  double k3_terminal = 0.0;         // terminal-set weight on |θ_e,N| [m/(rad·s)]; 0: paper 000's 4-face set
  double terminal_bound = 0.0;      // right side of the terminal set [m/s]; <= 0: a λ_tube (paper 000)
  double look_ahead = 0.0;          // d: the error is of the point d ahead of the axle [m]

  double TerminalBound() const { return terminal_bound > 0 ? terminal_bound : a * lambda_tube; }
};

// How the reference moves over the horizon (held): forward speed v, sideways speed `lateral` in
// its own frame, turn rate ω.
struct ReferenceMotion {
  double v = 0.0;        // m/s
  double lateral = 0.0;  // m/s, to the reference's left
  double omega = 0.0;    // rad/s
};

// One interval of the exact error map. A = ∂e⁺/∂e, B = ∂e⁺/∂u (either may be null).
Eigen::Vector3d ErrorTransition(const Eigen::Vector3d& e, const Eigen::Vector2d& u, const ReferenceMotion& reference,
                                double look_ahead, double delta, Eigen::Matrix3d* A = nullptr,
                                Eigen::Matrix<double, 3, 2>* B = nullptr);
// Paper 000's case: no sideways reference motion, the axle's error.
inline Eigen::Vector3d ErrorTransition(const Eigen::Vector3d& e, const Eigen::Vector2d& u, double v_r, double omega_r,
                                       double delta, Eigen::Matrix3d* A = nullptr,
                                       Eigen::Matrix<double, 3, 2>* B = nullptr) {
  return ErrorTransition(e, u, ReferenceMotion{v_r, 0.0, omega_r}, 0.0, delta, A, B);
}

// The unicycle's exact zero-order-hold step in world coordinates (arc of radius v/ω).
Eigen::Vector3d UnicycleArcStep(const Eigen::Vector3d& pose, const Eigen::Vector2d& u, double delta);

class TubeMpcProblem {
 public:
  static constexpr int kStageConstraints = 4;
  static constexpr int kTerminalConstraints = 4;  // without a heading term (8 with k3_terminal > 0)
  static constexpr int kStageResiduals = 5;
  static constexpr int kTerminalResiduals = 3;

  explicit TubeMpcProblem(const TubeMpcSettings& settings);

  const TubeMpcSettings& settings() const { return settings_; }
  // Replaces weights, gains and tube sizes; the horizon and terminal mode (problem shape) must
  // stay as constructed.
  void UpdateSettings(const TubeMpcSettings& settings);

  // The measured error and the reference's (held) speeds for the next solves.
  void SetMeasuredError(const Eigen::Vector3d& e0, double v_r, double omega_r);
  void SetMeasuredError(const Eigen::Vector3d& e0, const ReferenceMotion& reference);
  const ReferenceMotion& reference_motion() const { return reference_; }
  const Eigen::Vector3d& measured_error() const { return e0_; }
  double v_r() const { return reference_.v; }
  double omega_r() const { return reference_.omega; }

  int horizon() const { return settings_.horizon; }
  int variable_count() const { return variable_count_; }
  int constraint_count() const { return constraint_count_; }
  bool has_slack() const { return settings_.terminal == TerminalConstraintMode::kSoft; }

  // Cost J(z); writes ∇J into gradient[0..n) when not null.
  double Objective(const double* z, double* gradient);
  // c(z) ≤ 0 into values[0..m); the Jacobian row-major m×n (∂c_i/∂z_j at [i*n + j]) when not null.
  void Constraints(const double* z, double* values, double* jacobian);
  void Bounds(double* lower, double* upper) const;

  // Gauss-Newton form: J(z) = ‖residuals‖² + ρ s, residuals stacked per stage then terminal
  // (residual_count() of them), Jacobian row-major residual_count()×n.
  int residual_count() const { return settings_.horizon * kStageResiduals + kTerminalResiduals; }
  void Residuals(const double* z, double* residuals, double* jacobian);
  // The same Gauss-Newton model stage by stage, for structure-exploiting solvers
  // (controllers/numerics/riccati_qp.h): at z, stage i's residuals r_i = √δ r(e_i, u_i) with their
  // derivatives in e_i and u_i and the transition's A_i, B_i; the terminal residuals with their
  // derivative in e_N. O(N), where Residuals' condensed Jacobian is O(N²).
  struct StageModel {
    Eigen::Matrix3d A;
    Eigen::Matrix<double, 3, 2> B;
    Eigen::Matrix<double, kStageResiduals, 1> r;
    Eigen::Matrix<double, kStageResiduals, 3> Je;
    Eigen::Matrix<double, kStageResiduals, 2> Ju;
  };
  struct TerminalModel {
    Eigen::Vector3d e;  // e_N
    Eigen::Vector3d r;
    Eigen::Matrix3d Je;
  };
  void StageModels(const double* z, StageModel* stages, TerminalModel& terminal);
  // The constraints' faces: input tube n_fᵀ u_i − λ_tube ≤ 0 (4 per stage), terminal set
  // C_fᵀ e_N − bound (− s) ≤ 0 (terminal_face_count() of them).
  Eigen::Vector2d InputFaceNormal(int f) const;
  int terminal_face_count() const { return terminal_faces_; }
  Eigen::Vector3d TerminalFaceNormal(int f) const;

  // x_N, y_N and their Jacobian (row-major 2×n), for linearising the terminal set.
  void TerminalPosition(const double* z, Eigen::Vector2d& position, double* jacobian);

  // Checks on a candidate, independent of what a solver claims.
  double InputTube(double v, double omega) const;  // |v|/a + |ω|/b
  double InputViolation(const double* z) const;    // max_i (|v_i|/a + |ω_i|/b − λ)⁺, inf if not finite
  double TerminalMeasure(const double* z);         // k1 |x_e,N| + k2 |y_e,N| (+ k3 |θ_e,N|)
  double TerminalExcess(const double* z);          // (terminal measure − bound)⁺, inf if not finite

  // The predicted errors e_0..e_N of the last evaluated z (after any call above taking z).
  const Eigen::Vector3d& PredictedError(int i) const { return errors_[static_cast<std::size_t>(i)]; }
  void Rollout(const double* z) { Evaluate(z, false); }

  // Scales u radially into the input tube (keeps the curvature v/ω of the command).
  Eigen::Vector2d ProjectToInputSet(const Eigen::Vector2d& u) const;
  // The terminal controller rolled out from e_0, each input projected: writes z (slack = the
  // plan's terminal excess for a soft terminal set).
  void TerminalControllerPlan(const KanayamaGains& gains, double* z);
  // The previous plan shifted by one stage, the terminal controller appended at its predicted
  // end state. `previous` and `z` may be the same array.
  void ShiftedPlan(const double* previous, const KanayamaGains& gains, double* z);

 private:
  void Evaluate(const double* z, bool with_derivatives);
  void StageResiduals(const Eigen::Vector3d& e, double v, double omega, double* r, Eigen::Matrix<double, 5, 3>* Je,
                      Eigen::Matrix<double, 5, 2>* Ju) const;
  void TerminalResiduals(const Eigen::Vector3d& e, double* r, Eigen::Matrix<double, 3, 3>* Je) const;
  void SetSlackFromExcess(double* z);

  TubeMpcSettings settings_;
  int variable_count_ = 0;
  int constraint_count_ = 0;
  int terminal_faces_ = 0;
  Eigen::Vector3d e0_ = Eigen::Vector3d::Zero();
  ReferenceMotion reference_;

  // Evaluation cache: the z last rolled out, and whether its derivatives are stored.
  std::vector<double> cached_z_;
  bool cache_valid_ = false;
  bool cache_has_derivatives_ = false;
  std::vector<Eigen::Vector3d> errors_;              // e_0..e_N
  std::vector<Eigen::Matrix3d> state_jacobians_;     // A_i
  std::vector<Eigen::Matrix<double, 3, 2>> input_jacobians_;  // B_i
  // Work for the terminal sensitivities, ∂e_N/∂u_i.
  std::vector<Eigen::Matrix<double, 3, 2>> terminal_sensitivities_;
  // Gauss-Newton work: ∂e_i/∂z, 3×(2N).
  Eigen::MatrixXd state_sensitivity_, next_sensitivity_;
};

}  // namespace wmrlab

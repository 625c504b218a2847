#pragma once
// A reusable extended Kalman filter (discrete time), the estimator of paper 003's inner loop
// (eq. 14) and of anything else that needs one.
//
//   predict:  x⁻ = f(x⁺, u)                    (the caller evaluates f; passes x⁻ and F = ∂f/∂x)
//             P⁻ = F P⁺ Fᵀ + Q
//   update:   ν = z − h(x⁻),  S = H P⁻ Hᵀ + R,  K = P⁻ Hᵀ S⁻¹       (H = ∂h/∂x at x⁻)
//             x⁺ = x⁻ + K ν,  P⁺ = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ  (Joseph form: stays symmetric
//             positive semi-definite under rounding)
// For a linear model (f = A x + B u, h = H x) this is the Kalman filter exactly; a test shows it.
// The caller owns the model, so the same class serves linear, nonlinear and partly linearised
// models. All workspaces are sized at construction: no allocation per step. An update whose S
// is not positive definite (a broken R or a diverged P) is refused and reported (false).

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace wmrlab {

class ExtendedKalmanFilter {
 public:
  ExtendedKalmanFilter() : ExtendedKalmanFilter(0, 0) {}
  ExtendedKalmanFilter(int state_size, int measurement_size);

  int state_size() const { return static_cast<int>(x_.size()); }
  int measurement_size() const { return static_cast<int>(innovation_.size()); }

  void Reset(const Eigen::VectorXd& state, const Eigen::MatrixXd& covariance);

  void Predict(const Eigen::VectorXd& predicted_state, const Eigen::MatrixXd& transition_jacobian,
               const Eigen::MatrixXd& process_noise);
  // Returns false (and leaves the estimate as predicted) when S is not positive definite.
  bool Update(const Eigen::VectorXd& measurement, const Eigen::VectorXd& predicted_measurement,
              const Eigen::MatrixXd& measurement_jacobian, const Eigen::MatrixXd& measurement_noise);

  const Eigen::VectorXd& state() const { return x_; }
  const Eigen::MatrixXd& covariance() const { return p_; }
  const Eigen::VectorXd& innovation() const { return innovation_; }
  const Eigen::MatrixXd& gain() const { return gain_; }

 private:
  Eigen::VectorXd x_;
  Eigen::MatrixXd p_;
  // Workspaces.
  Eigen::MatrixXd fp_, pht_, s_, gain_t_, gain_, ikh_, temp_, kr_;
  Eigen::VectorXd innovation_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

// ∂f/∂x by forward differences, column by column: f(x + h_j e_j) − f(x) over h_j, with
// h_j = step · max(1, |x_j|). `f(x, out)` writes f at x into out. `probe` and `value` are the
// caller's workspaces (sizes of x and of f), `fx` is f(x).
template <typename Function>
void ForwardDifferenceJacobian(Function&& f, const Eigen::VectorXd& x, const Eigen::VectorXd& fx, double step,
                               Eigen::VectorXd& probe, Eigen::VectorXd& value, Eigen::MatrixXd& jacobian) {
  probe = x;
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    const double h = step * std::max(1.0, std::abs(x[j]));
    probe[j] = x[j] + h;
    f(probe, value);
    jacobian.col(j) = (value - fx) / h;
    probe[j] = x[j];
  }
}

}  // namespace wmrlab

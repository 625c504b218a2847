#include "sim/integrator.h"

#include <cmath>

#include <gtest/gtest.h>

#include "sim/unicycle_plant.h"

namespace wmrlab {
namespace {

// Error of RK4 on a unicycle turning with time-varying inputs, against the closed form of a
// constant-input arc refined far beyond the tested steps.
double IntegrationError(double dt) {
  UnicyclePlant plant(UnicycleParams{}, nlohmann::json::object());
  // ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω with constant v, ω: the exact solution is an arc.
  const double v = 1.3, omega = 0.9, duration = 2.0;
  Eigen::VectorXd x = Eigen::Vector3d(0.1, -0.2, 0.3);
  const Eigen::VectorXd u = Eigen::Vector2d(v, omega);
  Rk4Workspace w;
  w.Resize(3);
  auto f = [&](double t, const Eigen::VectorXd& s, Eigen::VectorXd& dx) { plant.Derivative(t, s, u, {}, dx); };
  const auto steps = static_cast<int>(std::llround(duration / dt));
  for (int k = 0; k < steps; ++k) Rk4Step(f, k * dt, dt, x, w);
  const double theta = 0.3 + omega * duration;
  const Eigen::Vector3d exact(0.1 + v / omega * (std::sin(theta) - std::sin(0.3)),
                              -0.2 - v / omega * (std::cos(theta) - std::cos(0.3)), theta);
  return (x - exact).norm();
}

TEST(Rk4, ConvergesAtFourthOrder) {
  const double e1 = IntegrationError(0.1), e2 = IntegrationError(0.05), e3 = IntegrationError(0.025);
  const double order12 = std::log2(e1 / e2), order23 = std::log2(e2 / e3);
  EXPECT_NEAR(order12, 4.0, 0.25);
  EXPECT_NEAR(order23, 4.0, 0.25);
  EXPECT_LT(e3, 1e-7);
}

TEST(Rk4, IntegratesTimeDependentRightHandSideAtFourthOrder) {
  // ẋ = cos(t) x: x(T) = x0 exp(sin T).
  auto error = [](double dt) {
    Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 1.0);
    Rk4Workspace w;
    w.Resize(1);
    auto f = [](double t, const Eigen::VectorXd& s, Eigen::VectorXd& dx) { dx[0] = std::cos(t) * s[0]; };
    const int steps = static_cast<int>(std::llround(3.0 / dt));
    for (int k = 0; k < steps; ++k) Rk4Step(f, k * dt, dt, x, w);
    return std::fabs(x[0] - std::exp(std::sin(3.0)));
  };
  EXPECT_NEAR(std::log2(error(0.1) / error(0.05)), 4.0, 0.3);
}

}  // namespace
}  // namespace wmrlab

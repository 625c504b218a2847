#pragma once
// Classic fixed-step fourth-order Runge-Kutta. The derivative is any callable
// f(t, x, dx) writing ẋ into dx; the work vectors are supplied by the caller so a step never
// allocates (the loop calls this a million times per simulated 1000 s at dt = 1 ms).

#include <Eigen/Core>

namespace wmrlab {

struct Rk4Workspace {
  Eigen::VectorXd k1, k2, k3, k4, stage;
  void Resize(Eigen::Index n) {
    k1.resize(n);
    k2.resize(n);
    k3.resize(n);
    k4.resize(n);
    stage.resize(n);
  }
};

template <typename Derivative>
void Rk4Step(Derivative&& f, double t, double dt, Eigen::VectorXd& x, Rk4Workspace& w) {
  f(t, x, w.k1);
  w.stage = x + (0.5 * dt) * w.k1;
  f(t + 0.5 * dt, w.stage, w.k2);
  w.stage = x + (0.5 * dt) * w.k2;
  f(t + 0.5 * dt, w.stage, w.k3);
  w.stage = x + dt * w.k3;
  f(t + dt, w.stage, w.k4);
  x += (dt / 6.0) * (w.k1 + 2.0 * w.k2 + 2.0 * w.k3 + w.k4);
}

}  // namespace wmrlab

"""A small nonlinear MPC for the kinematic unicycle, as an external controller (numpy and
scipy from Debian: python3-numpy, python3-scipy).

Model (midpoint discretisation, step h):
    x⁺ = x + h v cos(θ + h ω / 2),  y⁺ = y + h v sin(θ + h ω / 2),  θ⁺ = θ + h ω
Reference over the horizon: the current reference point rolled forward with its own
unicycle model (v_r + v̇_r τ, ω_r + ω̇_r τ), exact for lines and circles.
At each tick, over U = [v_0, ω_0, ..., v_{N−1}, ω_{N−1}]:
    min  Σ_{k=1..N} w_k [q_pos ‖p_k − p_r,k‖² + 2 q_theta (1 − cos(θ_k − θ_r,k))]
         + Σ_{k=0..N−1} [r_v (v_k − v_r,k)² + r_omega (ω_k − ω_r,k)²]
    s.t. |v_k| ≤ v_max, |ω_k| ≤ omega_max
with w_k = 1 and w_N = q_terminal; solved by SLSQP with the exact gradient (an adjoint sweep),
warm-started from the previous solution shifted by one tick; u = [v_0, ω_0].

The control period should equal h (the scenario's controller.params.period, e.g. 0.1 s): the
warm start shifts by round(period / h) steps.

    wmrlab run kanayama-circle --set /controller='{"type":"external","params":{"period":0.1}}' \\
        --controller-cmd "/usr/bin/python3 -m wmrlab.serve_controller mpc_scipy:UnicycleMpc --path clients/python/examples/controllers"
"""

from __future__ import annotations

import math
from typing import List, Tuple

import numpy as np
from scipy.optimize import minimize

import wmrlab


class UnicycleMpc(wmrlab.Controller):
    name = "py-mpc-scipy"
    version = "1.0.0"
    parameters = [
        wmrlab.Parameter("horizon", 10, min=1, max=50, unit="steps", tunable=False, description="prediction steps N"),
        wmrlab.Parameter("step", 0.1, min=0.001, max=1, unit="s", tunable=False, description="prediction step h"),
        wmrlab.Parameter("q_pos", 10.0, min=0, max=1e4, unit="1/m²", description="weight on the position error"),
        wmrlab.Parameter("q_theta", 1.0, min=0, max=1e4, unit="1", description="weight on the heading error"),
        wmrlab.Parameter("q_terminal", 5.0, min=0, max=1e3, unit="1", description="multiplier of the last stage's state cost"),
        wmrlab.Parameter("r_v", 0.1, min=0, max=1e4, unit="s²/m²", description="weight on v − v_r"),
        wmrlab.Parameter("r_omega", 0.1, min=0, max=1e4, unit="s²", description="weight on ω − ω_r"),
        wmrlab.Parameter("v_max", 1.0, min=0, max=10, unit="m/s", description="input bound |v| ≤ v_max"),
        wmrlab.Parameter("omega_max", 2.0, min=0, max=20, unit="rad/s", description="input bound |ω| ≤ omega_max"),
        wmrlab.Parameter("max_iter", 50, min=1, max=500, unit="1", description="SLSQP iterations per tick"),
    ]
    diagnostics = [
        wmrlab.Diagnostic("cost", "1", "optimal cost of the tick's problem"),
        wmrlab.Diagnostic("iterations", "1", "SLSQP iterations used"),
        wmrlab.Diagnostic("solver_ok", "1", "1 when SLSQP reported success"),
    ]

    def reset(self, params, setup):
        self.period = setup.period if setup.period > 0 else setup.dt
        self.guess = None  # the previous solution, for the warm start

    def step(self, obs: wmrlab.Observation):
        p = obs.params
        n, h = int(p["horizon"]), p["step"]
        refs, u_ref = self._reference(obs, n, h)
        bounds = [(-p["v_max"], p["v_max"]), (-p["omega_max"], p["omega_max"])] * n
        if self.guess is None or self.guess.size != 2 * n:
            guess = np.array(u_ref, dtype=float).ravel()
        else:  # shift by the ticks that passed, repeat the last input
            shift = max(1, int(round(self.period / h)))
            guess = np.concatenate([self.guess[2 * shift:], np.tile(self.guess[-2:], min(shift, n))])[: 2 * n]
        lows, highs = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
        guess = np.clip(guess, lows, highs)
        state = (float(obs.pose[0]), float(obs.pose[1]), float(obs.pose[2]))
        result = minimize(self._cost_and_gradient, guess, args=(state, refs, u_ref, h, p), jac=True,
                          method="SLSQP", bounds=bounds, options={"maxiter": int(p["max_iter"]), "ftol": 1e-9})
        self.guess = np.clip(result.x, lows, highs)
        return self.guess[:2].copy(), {"cost": float(result.fun), "iterations": float(result.nit),
                                       "solver_ok": 1.0 if result.success else 0.0}

    @staticmethod
    def _reference(obs: wmrlab.Observation, n: int, h: float) -> Tuple[List[Tuple[float, float, float]], List[Tuple[float, float]]]:
        """The reference poses p_r,1..N and inputs u_r,0..N−1 over the horizon."""
        r = obs.reference
        x, y, theta = (float(v) for v in r.pose)
        poses, inputs = [], []
        for k in range(n):
            v, omega = r.v + r.dv * k * h, r.omega + r.domega * k * h
            inputs.append((v, omega))
            heading = theta + 0.5 * h * omega
            x, y, theta = x + h * v * math.cos(heading), y + h * v * math.sin(heading), theta + h * omega
            poses.append((x, y, theta))
        return poses, inputs

    @staticmethod
    def _cost_and_gradient(u: np.ndarray, state, refs, u_ref, h: float, p) -> Tuple[float, np.ndarray]:
        n = len(refs)
        q_pos, q_theta, q_terminal, r_v, r_omega = p["q_pos"], p["q_theta"], p["q_terminal"], p["r_v"], p["r_omega"]
        values = u.tolist()
        # Forward rollout, keeping what the adjoint sweep needs.
        states = [state]
        cost = 0.0
        for k in range(n):
            x, y, theta = states[-1]
            v, omega = values[2 * k], values[2 * k + 1]
            heading = theta + 0.5 * h * omega
            states.append((x + h * v * math.cos(heading), y + h * v * math.sin(heading), theta + h * omega))
            cost += r_v * (v - u_ref[k][0]) ** 2 + r_omega * (omega - u_ref[k][1]) ** 2
        stage_gradients = []
        for k in range(1, n + 1):
            weight = q_terminal if k == n else 1.0
            (x, y, theta), (xr, yr, thr) = states[k], refs[k - 1]
            cost += weight * (q_pos * ((x - xr) ** 2 + (y - yr) ** 2) + 2.0 * q_theta * (1.0 - math.cos(theta - thr)))
            stage_gradients.append((weight * 2.0 * q_pos * (x - xr), weight * 2.0 * q_pos * (y - yr),
                                    weight * 2.0 * q_theta * math.sin(theta - thr)))
        # Adjoint sweep: λ_N = ∇l_N, λ_k = ∇l_k + (∂f/∂s_k)ᵀ λ_{k+1}; ∇_{u_k} = ∇r_k + (∂f/∂u_k)ᵀ λ_{k+1}.
        gradient = np.empty(2 * n)
        lx, ly, lt = stage_gradients[n - 1]
        for k in range(n - 1, -1, -1):
            theta = states[k][2]
            v, omega = values[2 * k], values[2 * k + 1]
            heading = theta + 0.5 * h * omega
            c, s = math.cos(heading), math.sin(heading)
            gradient[2 * k] = 2.0 * r_v * (v - u_ref[k][0]) + h * c * lx + h * s * ly
            gradient[2 * k + 1] = (2.0 * r_omega * (omega - u_ref[k][1]) + 0.5 * h * h * v * (-s * lx + c * ly)
                                   + h * lt)
            if k > 0:
                gx, gy, gt = stage_gradients[k - 1]
                lx, ly, lt = gx + lx, gy + ly, gt + h * v * (-s * lx + c * ly) + lt
        return cost, gradient

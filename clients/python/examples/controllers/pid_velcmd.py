"""A PID tracking law for the velocity-commanded robot (plant `velcmd`, paper 002's P3), as an
external controller: an outer PID on a look-ahead point and an inner PI on the body velocities.

Outer loop (the look-ahead point p = [x + L cos θ, y + L sin θ] is fully actuated):
    e = p_r − p,   ė = ṗ_r − J(θ) [v, ω]ᵀ   (the measured velocities, no differentiation)
    w = ṗ_r + kp e + ki ∫e dt + kd ė
    [v_d, ω_d]ᵀ = J(θ)⁻¹ w,   J(θ) = [[cos θ, −L sin θ], [sin θ, L cos θ]]
Inner loop (the robot's servos follow [v_ref, ω_ref] with an unknown lag and static gain):
    u = v_d + kv (v_d − v_meas) + kvi ∫(v_d − v_meas) dt          (each of v and ω)
Both integrals are clamped to ±i_limit (anti-windup). Without measured velocities (sensors
that report only the pose) ė uses the reference alone and the inner loop is off.

    python3 -c 'import wmrlab, pid_velcmd; wmrlab.Client("http://127.0.0.1:8080").run_external(
        "arfl-circle", pid_velcmd.PidVelcmd())'
"""

from __future__ import annotations

import math

import numpy as np

import wmrlab


class PidVelcmd(wmrlab.Controller):
    name = "py-pid-velcmd"
    version = "1.0.0"
    parameters = [
        wmrlab.Parameter("look_ahead", 0.2, min=0.01, max=2, unit="m", tunable=False,
                         description="distance L of the tracked point ahead of the axle"),
        wmrlab.Parameter("kp", 1.0, min=0, max=50, unit="1/s", description="outer proportional gain"),
        wmrlab.Parameter("ki", 0.2, min=0, max=50, unit="1/s²", description="outer integral gain"),
        wmrlab.Parameter("kd", 0.2, min=0, max=10, unit="1", description="outer derivative gain (on ė)"),
        wmrlab.Parameter("kv", 1.0, min=0, max=50, unit="1", description="inner proportional gain on the velocity error"),
        wmrlab.Parameter("kvi", 2.0, min=0, max=100, unit="1/s", description="inner integral gain on the velocity error"),
        wmrlab.Parameter("i_limit", 1.0, min=0, max=100, unit="m·s or m",
                         description="anti-windup bound on each integral state"),
    ]
    diagnostics = [
        wmrlab.Diagnostic("error_x", "m", "look-ahead point error along world x"),
        wmrlab.Diagnostic("error_y", "m", "look-ahead point error along world y"),
        wmrlab.Diagnostic("v_d", "m/s", "desired forward speed from the outer loop"),
        wmrlab.Diagnostic("omega_d", "rad/s", "desired turn rate from the outer loop"),
    ]

    def reset(self, params, setup):
        self.period = setup.period if setup.period > 0 else setup.dt
        self.integral_e = np.zeros(2)  # ∫e dt, m·s
        self.integral_v = np.zeros(2)  # ∫(v_d − v) dt, m and rad

    def step(self, obs: wmrlab.Observation):
        p = obs.params
        L = p["look_ahead"]
        theta = float(obs.pose[2])
        c, s = math.cos(theta), math.sin(theta)
        point = np.array([obs.pose[0] + L * c, obs.pose[1] + L * s])
        jacobian = np.array([[c, -L * s], [s, L * c]])
        reference_rate = obs.reference.velocity
        measured = obs.velocity if obs.velocity.size >= 2 else None

        e = obs.reference.pose[:2] - point
        e_dot = reference_rate - (jacobian @ measured[:2] if measured is not None else 0.0)
        limit = p["i_limit"]
        self.integral_e = np.clip(self.integral_e + e * self.period, -limit, limit)
        w = reference_rate + p["kp"] * e + p["ki"] * self.integral_e + p["kd"] * e_dot
        desired = np.array([c * w[0] + s * w[1], (-s * w[0] + c * w[1]) / L])  # J⁻¹ w

        u = desired.copy()
        if measured is not None:
            velocity_error = desired - measured[:2]
            self.integral_v = np.clip(self.integral_v + velocity_error * self.period, -limit, limit)
            u += p["kv"] * velocity_error + p["kvi"] * self.integral_v
        return u, {"error_x": e[0], "error_y": e[1], "v_d": desired[0], "omega_d": desired[1]}

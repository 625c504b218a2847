"""Kanayama's kinematic tracking law (Kanayama et al., 1990) as an external controller: the
same arithmetic as the built-in `kanayama` (controllers/kanayama_controller.cc,
controllers/models/kanayama_law.h, TrackingError and WrapAngle in sim/types.h), operation for
operation, so that on preset kanayama-circle its metrics equal the built-in's bit for bit:

    [x_e, y_e]ᵀ = R(θ)ᵀ [x_r − x, y_r − y]ᵀ,  θ_e = wrap(θ_r − θ)        (paper 000 eq. 5)
    v = v_r cos θ_e + k1 x_e
    ω = ω_r + k2 v_r y_e + k3 sin θ_e

Python floats and the math module (the C library's cos, sin and remainder, as std:: uses):
numpy's own vectorised sin/cos may differ from libm in the last bit.

    wmrlab run presets/kanayama-circle.json --set /controller='{"type":"external","params":{"period":0.01}}' \\
        --controller-cmd "/usr/bin/python3 -m wmrlab.serve_controller kanayama:Kanayama --path clients/python/examples/controllers"
"""

from __future__ import annotations

import math

import wmrlab

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """To (−π, π], as sim/types.h WrapAngle: remainder() is exact."""
    wrapped = math.remainder(angle, TWO_PI)
    if wrapped <= -math.pi:
        wrapped += TWO_PI
    return wrapped


def clamp(value: float, low: float, high: float) -> float:
    """std::clamp's comparisons, in its order."""
    return low if value < low else high if high < value else value


class Kanayama(wmrlab.Controller):
    name = "py-kanayama"
    version = "1.0.0"
    parameters = [
        wmrlab.Parameter("k1", 1.0, min=0, max=100, unit="1/s", description="gain on the along-track error x_e"),
        wmrlab.Parameter("k2", 4.0, min=0, max=100, unit="1/m²",
                         description="gain on the cross-track error y_e (times v_r)"),
        wmrlab.Parameter("k3", 2.0, min=0, max=100, unit="1/s", description="gain on the heading error sin θ_e"),
        wmrlab.Parameter("max_speed", 0.0, min=0, max=100, unit="m/s", description="clip |v| to this; 0 = no limit"),
        wmrlab.Parameter("max_turn_rate", 0.0, min=0, max=100, unit="rad/s",
                         description="clip |ω| to this; 0 = no limit"),
    ]
    diagnostics = [
        wmrlab.Diagnostic("x_e", "m", "along-track error x_e in the robot frame"),
        wmrlab.Diagnostic("y_e", "m", "cross-track error y_e in the robot frame"),
        wmrlab.Diagnostic("theta_e", "rad", "heading error θ_e = wrap(θ_r − θ)"),
    ]

    def step(self, obs: wmrlab.Observation):
        p = obs.params  # read every tick: a slider or PATCH shows here at the next tick
        x, y, theta = (float(value) for value in obs.pose)
        x_r, y_r, theta_r = (float(value) for value in obs.reference.pose)
        c, s = math.cos(theta), math.sin(theta)
        dx, dy = x_r - x, y_r - y
        x_e, y_e, theta_e = c * dx + s * dy, -s * dx + c * dy, wrap_angle(theta_r - theta)
        v_r, omega_r = obs.reference.v, obs.reference.omega
        v = v_r * math.cos(theta_e) + p["k1"] * x_e
        omega = omega_r + p["k2"] * v_r * y_e + p["k3"] * math.sin(theta_e)
        if p["max_speed"] > 0:
            v = clamp(v, -p["max_speed"], p["max_speed"])
        if p["max_turn_rate"] > 0:
            omega = clamp(omega, -p["max_turn_rate"], p["max_turn_rate"])
        return [v, omega], {"x_e": x_e, "y_e": y_e, "theta_e": theta_e}

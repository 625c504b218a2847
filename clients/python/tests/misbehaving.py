"""Tiny wmrlab.Controllers that misbehave, for test_external.py: each fails in one way a real
law might (silence, a wrong answer, NaN, an exception, an exit mid-run)."""

from __future__ import annotations

import math
import os
import time

import wmrlab


class Silent(wmrlab.Controller):
    """Never answers its first step (a law stuck in a solver)."""

    name = "silent"

    def step(self, obs):
        time.sleep(3600)
        return [0.0, 0.0]


class WrongLength(wmrlab.Controller):
    """Answers three inputs to a two-input plant."""

    def step(self, obs):
        return [obs.reference.v, obs.reference.omega, 0.0]


class NotANumber(wmrlab.Controller):
    """Answers a string where a number belongs (u[1])."""

    def step(self, obs):
        return [obs.reference.v, "fast"]


class NaNCommand(wmrlab.Controller):
    """Answers NaN from t = 1 s (a division that went wrong)."""

    def step(self, obs):
        return [obs.reference.v, math.nan if obs.t >= 1.0 else obs.reference.omega]


class UndeclaredDiagnostic(wmrlab.Controller):
    """Reports a diagnostic it did not declare."""

    diagnostics = [wmrlab.Diagnostic("declared")]

    def step(self, obs):
        return [obs.reference.v, obs.reference.omega], {"declared": 1.0, "bogus": 2.0}


class Raises(wmrlab.Controller):
    """Raises ZeroDivisionError at t = 1 s."""

    def step(self, obs):
        if obs.t >= 1.0:
            return [1.0 / 0.0, 0.0]
        return [obs.reference.v, obs.reference.omega]


class ExitsAtOneSecond(wmrlab.Controller):
    """The process dies at t = 1 s without a word (a crash, a kill)."""

    def step(self, obs):
        if obs.t >= 1.0:
            os._exit(3)
        return [obs.reference.v, obs.reference.omega]

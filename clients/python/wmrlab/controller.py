"""A control law written in Python that runs in wmrlab's loop (docs/external-controllers.md).

    import wmrlab

    class MyLaw(wmrlab.Controller):
        name = "my-law"
        version = "1.0.0"
        parameters = [wmrlab.Parameter("k", 1.0, min=0, max=10, unit="1/s")]
        diagnostics = [wmrlab.Diagnostic("e", unit="m")]

        def reset(self, params, setup):
            self.k = params["k"]

        def step(self, obs):
            e = obs.reference.pose[0] - obs.pose[0]
            return [obs.params["k"] * e, 0.0], {"e": e}

The server sends one observation per control tick and waits for the command (lock-step), so
a run is deterministic whatever the law's wall time. The loop that speaks the protocol is
controller_protocol.py; the transports are controller_links.py.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

#: The protocol this module speaks (the WebSocket subprotocol too).
PROTOCOL = "wmrlab.controller.v1"

#: The server's limits on a hello (ext_protocol: at most 64 of each, names like identifiers).
MAX_PARAMETERS = 64
MAX_DIAGNOSTICS = 64
NAME_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")

Command = Union[Sequence[float], np.ndarray]
StepResult = Union[Command, Tuple[Command, Mapping[str, float]]]


def _check_name(kind: str, name: str) -> None:
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise ValueError(f"{kind} name {name!r} must match [A-Za-z_][A-Za-z0-9_]{{0,63}}")


@dataclass(frozen=True)
class Parameter:
    """A real-valued parameter the law declares: the same fields as a built-in controller's
    (sim/parameters.h). ``min``/``max``: None = unbounded; ``tunable``: the dashboard's
    sliders, PATCH /api/runs/{id}/params and tunings may change it while the run goes on."""

    name: str
    default: float
    min: Optional[float] = None
    max: Optional[float] = None
    unit: str = ""
    tunable: bool = True
    description: str = ""

    def __post_init__(self) -> None:
        _check_name("parameter", self.name)
        for label, value in (("default", self.default), ("min", self.min), ("max", self.max)):
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"parameter {self.name}: {label} must be a finite number, got {value!r}")
        if self.min is not None and self.default < self.min:
            raise ValueError(f"parameter {self.name}: default {self.default} is below min {self.min}")
        if self.max is not None and self.default > self.max:
            raise ValueError(f"parameter {self.name}: default {self.default} is above max {self.max}")

    def to_json(self) -> Dict[str, Any]:
        out: Dict[str, Any] = {"name": self.name, "default": float(self.default), "unit": self.unit,
                               "tunable": bool(self.tunable), "description": self.description}
        if self.min is not None:
            out["min"] = float(self.min)
        if self.max is not None:
            out["max"] = float(self.max)
        return out


@dataclass(frozen=True)
class Diagnostic:
    """A value the law reports each tick; recorded as channel ``external_<name>``."""

    name: str
    unit: str = "1"
    description: str = ""

    def __post_init__(self) -> None:
        _check_name("diagnostic", self.name)

    def to_json(self) -> Dict[str, Any]:
        return {"name": self.name, "unit": self.unit or "1", "description": self.description}


def _vector(values: Any) -> np.ndarray:
    return np.asarray(values if values is not None else [], dtype=np.float64)


@dataclass
class Reference:
    """What the reference trajectory asks for at this tick (sim/types.h ReferencePoint):
    ``pose`` [x_r, y_r (m), θ_r (rad)], ``v`` (m/s), ``omega`` (rad/s), ``dv`` (m/s²),
    ``domega`` (rad/s²), ``velocity`` [ẋ_r, ẏ_r] (m/s), ``acceleration`` (m/s²), ``extra``."""

    t: float = 0.0
    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))
    v: float = 0.0
    omega: float = 0.0
    dv: float = 0.0
    domega: float = 0.0
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(2))
    extra: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "Reference":
        return cls(t=float(data.get("t", 0.0)), pose=_vector(data.get("pose", [0.0, 0.0, 0.0])),
                   v=float(data.get("v", 0.0)), omega=float(data.get("omega", 0.0)),
                   dv=float(data.get("dv", 0.0)), domega=float(data.get("domega", 0.0)),
                   velocity=_vector(data.get("velocity", [0.0, 0.0])),
                   acceleration=_vector(data.get("acceleration", [0.0, 0.0])), extra=_vector(data.get("extra")))


@dataclass
class Observation:
    """One control tick: what the sensors report (sim/types.h Observation), the reference and
    every parameter in force. ``pose`` [x, y (m), θ (rad)] always; ``velocity`` and ``extra``
    only where the plant's sensors give them (empty arrays otherwise). ``params`` reflects a
    live change (slider, PATCH) from the first tick after it was applied."""

    seq: int
    t: float
    pose: np.ndarray
    velocity: np.ndarray
    extra: np.ndarray
    reference: Reference
    params: Dict[str, float]

    @classmethod
    def from_step(cls, step: Mapping[str, Any]) -> "Observation":
        measurement = step.get("measurement") or {}
        return cls(seq=int(step["seq"]), t=float(step["t"]), pose=_vector(measurement.get("pose", [0.0, 0.0, 0.0])),
                   velocity=_vector(measurement.get("velocity")), extra=_vector(measurement.get("extra")),
                   reference=Reference.from_json(step.get("reference") or {}),
                   params={str(k): float(v) for k, v in (step.get("params") or {}).items()})


@dataclass(frozen=True)
class Setup:
    """The server's answer to the hello: the run it serves. ``plant_inputs`` lists the
    command's entries [{name, unit}] (``u`` must have that many); ``scenario`` is the run's
    canonical scenario JSON."""

    run_id: Optional[int]
    seed: int
    period: float
    dt: float
    duration: float
    plant: str
    plant_inputs: List[Dict[str, str]]
    params: Dict[str, float]
    scenario: Dict[str, Any]

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "Setup":
        plant = data.get("plant") or {}
        return cls(run_id=data.get("run_id"), seed=int(data.get("seed", 0)), period=float(data.get("period", 0.0)),
                   dt=float(data.get("dt", 0.0)), duration=float(data.get("duration", 0.0)),
                   plant=str(plant.get("type", "")), plant_inputs=list(plant.get("inputs") or []),
                   params={str(k): float(v) for k, v in (data.get("params") or {}).items()},
                   scenario=dict(data.get("scenario") or {}))

    @property
    def input_size(self) -> int:
        return len(self.plant_inputs)


class Controller:
    """Subclass this: declare ``name``, ``version``, ``parameters``, ``diagnostics``; write
    ``reset(params, setup)`` and ``step(observation)``.

    ``step`` returns the command ``u`` (a sequence or numpy array with the plant's input count
    of finite numbers, in the plant's units: [v (m/s), ω (rad/s)] for the unicycle), or
    ``(u, diagnostics)`` with diagnostics a dict {declared name: value}. Raising an exception
    ends the run ``controller_failed`` with its message. Print freely: with the stdio
    transport, stdout is redirected to stderr, which the server keeps as the controller's log.
    """

    name: str = "python-controller"
    version: str = "0.0.0"
    parameters: Sequence[Parameter] = ()
    diagnostics: Sequence[Diagnostic] = ()

    def reset(self, params: Dict[str, float], setup: Setup) -> None:
        """Called once per run, before the first step, with every parameter in force."""

    def step(self, observation: Observation) -> StepResult:
        raise NotImplementedError(f"{type(self).__name__}.step(observation) must return the command u")

    def end(self, status: str, message: str) -> None:
        """Called when the server ends the run (status e.g. "finished", "stopped")."""

    # --- used by the protocol loop ---------------------------------------------------------
    def hello(self) -> Dict[str, Any]:
        """The first message: name, version and the declared schema (checked here first, so a
        bad declaration fails in the researcher's terminal rather than as a run status)."""
        parameters = list(self.parameters)
        diagnostics = list(self.diagnostics)
        if len(parameters) > MAX_PARAMETERS:
            raise ValueError(f"{type(self).__name__} declares {len(parameters)} parameters; at most {MAX_PARAMETERS}")
        if len(diagnostics) > MAX_DIAGNOSTICS:
            raise ValueError(f"{type(self).__name__} declares {len(diagnostics)} diagnostics; at most {MAX_DIAGNOSTICS}")
        for kind, names in (("parameter", [p.name for p in parameters]), ("diagnostic", [d.name for d in diagnostics])):
            doubled = sorted({n for n in names if names.count(n) > 1})
            if doubled:
                raise ValueError(f"{type(self).__name__} declares the {kind} {doubled[0]!r} twice")
        return {"type": "hello", "protocol": PROTOCOL, "name": str(self.name), "version": str(self.version),
                "parameters": [p.to_json() for p in parameters], "diagnostics": [d.to_json() for d in diagnostics]}

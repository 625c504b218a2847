"""The protocol loop: hello → setup → (step → command)* → end, over any link of
controller_links.py (docs/external-controllers.md describes every message).

The loop does no arithmetic on the numbers it carries: floats go through json (shortest
round-trip repr both ways), so a law doing the same arithmetic as a built-in controller gives
bit-identical commands. It does not judge the command either: the server checks ``u`` (its
length, finiteness, type) and ends the run ``controller_failed`` naming the entry at fault, so
every language's controller is judged by one rule.
"""

from __future__ import annotations

import json
import math
import sys
import traceback
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Protocol

import numpy as np

from .controller import PROTOCOL, Controller, Observation, Setup
from .errors import WmrlabError


class Link(Protocol):
    def send(self, text: str) -> None: ...

    def receive(self) -> Optional[str]: ...

    def close(self) -> None: ...


class ProtocolError(WmrlabError):
    """The server sent something this client does not understand (or nothing at all)."""


@dataclass(frozen=True)
class Ending:
    """How the served run ended, as the server's ``end`` message said (``status`` is a run
    status: finished, stopped, controller_failed, controller_timeout, ...; "disconnected" when
    the server closed the link without an end message)."""

    status: str
    message: str
    steps: int


def serve(controller: Controller, link: Link, log=None) -> Ending:
    """Serves one run: sends the hello, answers every step, returns at the server's end.

    An exception raised by the law is sent as an ``error`` message (the run ends
    ``controller_failed`` with its text) and then raised again here.
    """
    log = log or sys.stderr
    link.send(_encode(controller.hello()))
    steps = 0
    setup: Optional[Setup] = None
    while True:
        text = link.receive()
        if text is None:
            return Ending("disconnected", "the server closed the connection without an end message", steps)
        message = _decode(text)
        kind = message.get("type")
        if kind == "step":
            if setup is None:
                raise ProtocolError("the server sent a step before the setup")
            observation = Observation.from_step(message)
            try:
                result = controller.step(observation)
                reply = command_message(observation.seq, result)
            except Exception as error:  # the law's failure is the run's status, with its message
                _report(link, controller, error, f"at t = {observation.t:g} s", log)
                raise
            link.send(_encode(reply))
            steps += 1
        elif kind == "setup":
            if message.get("protocol", PROTOCOL) != PROTOCOL:
                raise ProtocolError(f"the server speaks {message.get('protocol')!r}, this client {PROTOCOL!r}")
            setup = Setup.from_json(message)
            try:
                controller.reset(dict(setup.params), setup)
            except Exception as error:
                _report(link, controller, error, "in reset()", log)
                raise
        elif kind == "end":
            ending = Ending(str(message.get("status", "")), str(message.get("message", "")), steps)
            controller.end(ending.status, ending.message)
            return ending
        elif kind == "error":
            raise ProtocolError(f"the server refused the controller: {message.get('message', text.strip())}")
        else:
            raise ProtocolError(f"unknown message type {kind!r} from the server: {text[:200]!r}")


def command_message(seq: int, result: Any) -> Dict[str, Any]:
    """The ``command`` for a step's result: ``u`` or ``(u, diagnostics)``."""
    diagnostics: Mapping[str, Any] = {}
    if isinstance(result, tuple):
        if len(result) != 2:
            raise TypeError(f"step() returned a tuple of {len(result)}: return u or (u, diagnostics)")
        result, diagnostics = result
        if diagnostics is None:
            diagnostics = {}
        if not isinstance(diagnostics, Mapping):
            raise TypeError(f"step()'s diagnostics must be a dict {{name: value}}, got {type(diagnostics).__name__}")
    if isinstance(result, np.ndarray):
        u = result.astype(np.float64).ravel().tolist()
    elif isinstance(result, (list, tuple)):
        u = [_number(x) for x in result]
    else:
        raise TypeError(f"step() must return the command u as a list or numpy array, got {type(result).__name__}")
    return {"type": "command", "seq": seq, "u": u, "diagnostics": {str(k): _number(v) for k, v in diagnostics.items()}}


def _number(value: Any) -> Any:
    # numpy scalars become floats; anything else is left for the server to refuse by name.
    if isinstance(value, (bool, np.bool_)):
        return value
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    return value


def _encode(message: Mapping[str, Any]) -> str:
    # allow_nan: a NaN the law computed goes out as the token NaN, which the server refuses
    # naming the field (ext_protocol.md), rather than as an exception in the client.
    return json.dumps(message, separators=(",", ":"), allow_nan=True, default=str)


def _decode(text: str) -> Dict[str, Any]:
    try:
        message = json.loads(text, parse_constant=_non_finite)
    except ValueError as error:
        raise ProtocolError(f"the server sent a line that is not JSON ({error}): {text[:200]!r}") from None
    if not isinstance(message, dict):
        raise ProtocolError(f"the server sent a JSON {type(message).__name__}, not an object: {text[:200]!r}")
    return message


def _non_finite(name: str) -> float:
    return {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}[name]


def _report(link: Link, controller: Controller, error: BaseException, where: str, log) -> None:
    text = f"{type(controller).__name__} raised {type(error).__name__} {where}: {error}"
    try:
        error.wmrlab_reported = True  # type: ignore[attr-defined]  # serve_controller: logged already
    except AttributeError:
        pass
    traceback.print_exception(type(error), error, error.__traceback__, file=log)
    try:
        link.send(_encode({"type": "error", "message": text[:2000]}))
    except Exception:  # the link may be gone already; the law's exception is the news
        pass

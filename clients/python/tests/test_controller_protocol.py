"""wmrlab.Controller and the protocol loop without a server: the hello a law declares, every
message of a run played by a scripted link (setup, steps, live parameter changes, end, the
server's error, EOF), the law's exception reported as an `error` message, and
`python3 -m wmrlab.serve_controller` over real pipes (stdout carries only the protocol, a
print() in the law lands on stderr). The same against the real server: test_external.py.
Run with /usr/bin/python3; CTest registers it as python_controller_protocol."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
import unittest
from pathlib import Path
from typing import List, Optional

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the package, without pip

import wmrlab  # noqa: E402
from wmrlab.controller_protocol import command_message, serve  # noqa: E402

EXAMPLES = HERE.parent / "examples" / "controllers"
sys.path.insert(0, str(EXAMPLES))


class ScriptedLink:
    """Plays the server: answers each message the law sends from a list of replies."""

    def __init__(self, incoming: List[Optional[str]]) -> None:
        self.incoming = list(incoming)
        self.sent: List[dict] = []
        self.closed = False

    def send(self, text: str) -> None:
        self.sent.append(json.loads(text, parse_constant=lambda name: float(name.lower().replace("infinity", "inf"))))

    def receive(self) -> Optional[str]:
        return self.incoming.pop(0) if self.incoming else None

    def close(self) -> None:
        self.closed = True


def setup_message(params, period=0.01, inputs=2) -> str:
    return json.dumps({"type": "setup", "protocol": "wmrlab.controller.v1", "run_id": 7, "seed": 1, "period": period,
                       "dt": 0.001, "duration": 1.0,
                       "plant": {"type": "unicycle", "inputs": [{"name": f"u{i}", "unit": "1"} for i in range(inputs)]},
                       "params": params, "scenario": {"name": "scripted"}})


def step_message(seq, t, pose, params, ref_pose=(1.0, 0.0, 0.0), v=0.5, omega=0.5, velocity=()) -> str:
    return json.dumps({"type": "step", "seq": seq, "t": t,
                       "measurement": {"pose": list(pose), "velocity": list(velocity), "extra": []},
                       "reference": {"t": t, "pose": list(ref_pose), "v": v, "omega": omega, "dv": 0, "domega": 0,
                                     "velocity": [0.0, 0.5], "acceleration": [0, 0], "extra": []},
                       "params": params})


class Echo(wmrlab.Controller):
    name = "echo"
    version = "2.1.0"
    parameters = [wmrlab.Parameter("gain", 2.0, min=0, max=10, unit="1/s", description="a gain")]
    diagnostics = [wmrlab.Diagnostic("seen_t", "s")]

    def reset(self, params, setup):
        self.resets = getattr(self, "resets", 0) + 1
        self.setup = setup

    def step(self, obs):
        return np.array([obs.params["gain"] * obs.pose[0], obs.reference.v]), {"seen_t": obs.t}


class Hello(unittest.TestCase):
    def test_hello_declares_name_version_parameters_and_diagnostics(self) -> None:
        hello = Echo().hello()
        self.assertEqual(hello["type"], "hello")
        self.assertEqual(hello["protocol"], "wmrlab.controller.v1")
        self.assertEqual((hello["name"], hello["version"]), ("echo", "2.1.0"))
        self.assertEqual(hello["parameters"], [{"name": "gain", "default": 2.0, "min": 0.0, "max": 10.0, "unit": "1/s",
                                                "tunable": True, "description": "a gain"}])
        self.assertEqual(hello["diagnostics"], [{"name": "seen_t", "unit": "s", "description": ""}])

    def test_unbounded_parameter_omits_min_and_max(self) -> None:
        self.assertEqual(set(wmrlab.Parameter("k", 1.0).to_json()), {"name", "default", "unit", "tunable", "description"})

    def test_bad_declarations_fail_with_the_name(self) -> None:
        with self.assertRaisesRegex(ValueError, "1k"):
            wmrlab.Parameter("1k", 1.0)
        with self.assertRaisesRegex(ValueError, "below min"):
            wmrlab.Parameter("k", -1.0, min=0)
        with self.assertRaisesRegex(ValueError, "finite"):
            wmrlab.Parameter("k", math.nan)
        with self.assertRaisesRegex(ValueError, "x-e"):
            wmrlab.Diagnostic("x-e")

        class Doubled(wmrlab.Controller):
            parameters = [wmrlab.Parameter("k", 1.0), wmrlab.Parameter("k", 2.0)]

        with self.assertRaisesRegex(ValueError, "'k' twice"):
            Doubled().hello()

        class TooMany(wmrlab.Controller):
            diagnostics = [wmrlab.Diagnostic(f"d{i}") for i in range(65)]

        with self.assertRaisesRegex(ValueError, "65 diagnostics"):
            TooMany().hello()


class Loop(unittest.TestCase):
    def test_a_run_hello_setup_steps_live_change_end(self) -> None:
        law = Echo()
        link = ScriptedLink([setup_message({"gain": 3.0}),
                             step_message(0, 0.0, (1.0, 2.0, 0.0), {"gain": 3.0}),
                             step_message(1, 0.01, (0.1, 2.0, 0.0), {"gain": 5.0}),  # a live change
                             json.dumps({"type": "end", "status": "finished", "message": "done"})])
        ending = serve(law, link)
        self.assertEqual((ending.status, ending.message, ending.steps), ("finished", "done", 2))
        self.assertEqual(link.sent[0]["type"], "hello")
        self.assertEqual(link.sent[1], {"type": "command", "seq": 0, "u": [3.0, 0.5], "diagnostics": {"seen_t": 0.0}})
        self.assertEqual(link.sent[2]["u"][0], 5.0 * 0.1)
        self.assertEqual(link.sent[2]["seq"], 1)
        self.assertEqual(law.resets, 1)
        self.assertEqual(law.setup.run_id, 7)
        self.assertEqual(law.setup.input_size, 2)
        self.assertEqual(law.setup.params, {"gain": 3.0})

    def test_observation_arrays(self) -> None:
        obs = wmrlab.Observation.from_step(json.loads(step_message(3, 0.5, (1, 2, 3), {"a": 1}, velocity=(0.1, 0.2))))
        self.assertEqual(obs.seq, 3)
        np.testing.assert_array_equal(obs.pose, [1.0, 2.0, 3.0])
        np.testing.assert_array_equal(obs.velocity, [0.1, 0.2])
        self.assertEqual(obs.extra.shape, (0,))
        self.assertEqual(obs.pose.dtype, np.float64)
        np.testing.assert_array_equal(obs.reference.velocity, [0.0, 0.5])
        self.assertEqual(obs.reference.omega, 0.5)

    def test_floats_round_trip_exactly(self) -> None:
        value = 0.1 + 0.2  # 0.30000000000000004: repr must carry every bit
        message = command_message(0, [value, math.pi / 3])
        text = json.dumps(message)
        self.assertEqual(json.loads(text)["u"], [value, math.pi / 3])

    def test_nan_goes_out_for_the_server_to_refuse(self) -> None:
        class Nan(wmrlab.Controller):
            def step(self, obs):
                return [math.nan, 0.0]

        link = ScriptedLink([setup_message({}), step_message(0, 0.0, (0, 0, 0), {})])
        serve(Nan(), link)
        self.assertTrue(math.isnan(link.sent[1]["u"][0]))

    def test_the_laws_exception_is_sent_as_an_error_and_raised(self) -> None:
        class Broken(wmrlab.Controller):
            def step(self, obs):
                return [1.0 / 0.0, 0.0]

        link = ScriptedLink([setup_message({}), step_message(0, 0.25, (0, 0, 0), {})])
        with open(os.devnull, "w") as quiet, self.assertRaises(ZeroDivisionError):
            serve(Broken(), link, log=quiet)
        self.assertEqual(link.sent[-1]["type"], "error")
        self.assertIn("ZeroDivisionError at t = 0.25 s", link.sent[-1]["message"])

    def test_wrong_return_shapes_are_named(self) -> None:
        with self.assertRaisesRegex(TypeError, "list or numpy array"):
            command_message(0, 1.0)
        with self.assertRaisesRegex(TypeError, "tuple of 3"):
            command_message(0, ([1.0], {}, 2))
        with self.assertRaisesRegex(TypeError, "dict"):
            command_message(0, ([1.0], [2.0]))

    def test_eof_without_end_and_server_error(self) -> None:
        ending = serve(Echo(), ScriptedLink([setup_message({"gain": 1.0})]))
        self.assertEqual(ending.status, "disconnected")
        with self.assertRaisesRegex(wmrlab.ProtocolError, "no such parameter"):
            serve(Echo(), ScriptedLink([json.dumps({"type": "error", "message": "no such parameter"})]))
        with self.assertRaisesRegex(wmrlab.ProtocolError, "not JSON"):
            serve(Echo(), ScriptedLink(["{oops"]))
        with self.assertRaisesRegex(wmrlab.ProtocolError, "before the setup"):
            serve(Echo(), ScriptedLink([step_message(0, 0.0, (0, 0, 0), {})]))


class Examples(unittest.TestCase):
    """The examples' arithmetic where it can be checked without the server."""

    def test_kanayama_wrap_is_sim_types_wrap(self) -> None:
        import kanayama

        self.assertEqual(kanayama.wrap_angle(math.pi), math.pi)
        self.assertEqual(kanayama.wrap_angle(-math.pi), math.pi)  # (−π, π]
        self.assertEqual(kanayama.wrap_angle(3 * math.pi / 2), -math.pi / 2)
        self.assertEqual(kanayama.clamp(5.0, -1.0, 1.0), 1.0)

    def test_mpc_gradient_is_exact(self) -> None:
        from scipy.optimize import check_grad
        import mpc_scipy

        law = mpc_scipy.UnicycleMpc()
        params = {p.name: float(p.default) for p in law.parameters}
        rng = np.random.default_rng(1)
        refs = [tuple(rng.normal(size=3)) for _ in range(10)]
        inputs = [tuple(rng.normal(size=2)) for _ in range(10)]
        cost = lambda u: law._cost_and_gradient(u, (0.1, 0.2, 0.3), refs, inputs, 0.1, params)[0]  # noqa: E731
        grad = lambda u: law._cost_and_gradient(u, (0.1, 0.2, 0.3), refs, inputs, 0.1, params)[1]  # noqa: E731
        u = rng.normal(size=20)
        self.assertLess(check_grad(cost, grad, u), 1e-5 * np.linalg.norm(grad(u)))


class StdioModule(unittest.TestCase):
    def test_serve_controller_over_pipes_keeps_prints_off_the_protocol(self) -> None:
        module = Path(os.environ.get("TMPDIR", "/tmp")) / f"chatty_law_{os.getpid()}.py"
        module.write_text(textwrap.dedent("""
            import os
            import wmrlab
            print("imported")  # must not reach the protocol
            class Chatty(wmrlab.Controller):
                name = "chatty"
                parameters = [wmrlab.Parameter("k", 1.0)]
                def step(self, obs):
                    print("step", obs.seq)
                    os.write(1, b"raw fd 1 write\\n")
                    return [obs.params["k"], 0.0]
            """))
        try:
            env = dict(os.environ, PYTHONPATH=str(HERE.parent), PYTHONDONTWRITEBYTECODE="1")
            lines = [setup_message({"k": 4.0}), step_message(0, 0.0, (0, 0, 0), {"k": 4.0}),
                     step_message(1, 0.01, (0, 0, 0), {"k": 4.5}),
                     json.dumps({"type": "end", "status": "finished", "message": ""})]
            out = subprocess.run([sys.executable, "-m", "wmrlab.serve_controller", f"{module}:Chatty", "--set", "k=4"],
                                 input="\n".join(lines) + "\n", capture_output=True, text=True, env=env, timeout=60)
            self.assertEqual(out.returncode, 0, out.stderr)
            sent = [json.loads(line) for line in out.stdout.splitlines()]
            self.assertEqual([m["type"] for m in sent], ["hello", "command", "command"])
            self.assertEqual(sent[0]["parameters"][0]["default"], 4.0)
            self.assertEqual([m["u"][0] for m in sent[1:]], [4.0, 4.5])
            self.assertIn("imported", out.stderr)
            self.assertIn("step 1", out.stderr)
            self.assertIn("raw fd 1 write", out.stderr)
        finally:
            module.unlink()

    def test_bad_arguments_exit_2_with_a_reason(self) -> None:
        env = dict(os.environ, PYTHONPATH=str(HERE.parent), PYTHONDONTWRITEBYTECODE="1")
        for spec, reason in (("nocolon", "MODULE:CLASS"), ("json:JSONDecoder", "not a wmrlab.Controller"),
                             ("no_such_module_xyz:Law", "No module named")):
            out = subprocess.run([sys.executable, "-m", "wmrlab.serve_controller", spec], input="", capture_output=True,
                                 text=True, env=env, timeout=60)
            self.assertEqual(out.returncode, 2, out.stderr)
            self.assertIn(reason, out.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)

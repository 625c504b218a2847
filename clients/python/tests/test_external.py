"""External controllers written in Python against the real wmrlab (issue 15): the Kanayama
example equals the built-in `kanayama` on kanayama-circle to 1e-12 relative over both
transports (stdio: `wmrlab run --controller-cmd` and a server-started allowlisted command;
WebSocket: Client.run_external); the PID example on the velocity-commanded robot and the scipy
MPC track; live tuning reaches the law; a law that stops answering, answers garbage or NaN,
raises, or disconnects ends its run with the right status and message, and the server goes on
serving. Run with /usr/bin/python3 (numpy, scipy, python3-websocket); CTest: python_external."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
import unittest
from pathlib import Path
from typing import Any, Dict, Iterator, Tuple

HERE = Path(__file__).resolve().parent
PACKAGE = HERE.parent
EXAMPLES = PACKAGE / "examples" / "controllers"
sys.path.insert(0, str(PACKAGE))
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(EXAMPLES))

import wmrlab  # noqa: E402
from server import Server, binary  # noqa: E402

import kanayama  # noqa: E402
import pid_velcmd  # noqa: E402

PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
#: How the server and the CLI start the Python law (stdio transport).
KANAYAMA_CMD = f"{PYTHON} -m wmrlab.serve_controller kanayama:Kanayama --path {shlex.quote(str(EXAMPLES))}"
MISBEHAVING_CMD = f"{PYTHON} -m wmrlab.serve_controller misbehaving:{{}} --path {shlex.quote(str(HERE))}"
EXTERNAL = {"type": "external", "params": {"period": 0.01}}
ENV = {"PYTHONPATH": str(PACKAGE), "PYTHONDONTWRITEBYTECODE": "1"}

SERVER: Server
CLIENT: wmrlab.Client


def setUpModule() -> None:
    global SERVER, CLIENT
    os.environ.update(ENV)  # inherited by the server, hence by the commands it starts
    SERVER = Server(["--workers", "2", "--allow-controller-command", f"kanayama_py={KANAYAMA_CMD}",
                     "--allow-controller-command", "silent_py=" + MISBEHAVING_CMD.format("Silent")]).start()
    CLIENT = wmrlab.Client(SERVER.url, timeout=60)


def tearDownModule() -> None:
    assert SERVER.stop() == 0, "".join(SERVER.output)


def leaves(value: Any, pointer: str = "") -> Iterator[Tuple[str, Any]]:
    if isinstance(value, dict):
        for key, item in value.items():
            yield from leaves(item, f"{pointer}/{key}")
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from leaves(item, f"{pointer}/{index}")
    else:
        yield pointer, value


def relative_differences(a: Dict[str, Any], b: Dict[str, Any]) -> Dict[str, float]:
    """Every numeric leaf of two metric documents: |a − b| / max(|a|, |b|) (0 when both are 0).
    The external law's diagnostics are channels external_<name>, the built-in's kanayama_<name>:
    their metrics (/outputs/...) are paired by that name."""
    left = {k.replace("/external_", "/kanayama_"): v for k, v in leaves(a)}
    right = dict(leaves(b))
    assert set(left) == set(right), sorted(set(left) ^ set(right))
    out = {}
    for pointer, x in left.items():
        y = right[pointer]
        if isinstance(x, (int, float)) and isinstance(y, (int, float)) and not isinstance(x, bool):
            scale = max(abs(x), abs(y))
            out[pointer] = 0.0 if scale == 0 else abs(x - y) / scale
        else:
            assert x == y, (pointer, x, y)
    return out


def cli_run(*args: str) -> Tuple[int, Dict[str, Any], str]:
    out = subprocess.run([binary(), "run", *args], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, **ENV), cwd=str(HERE.parents[2]))
    document = json.loads(out.stdout) if out.stdout.strip() else {}
    return out.returncode, document, out.stderr


def assert_server_still_serves(case: unittest.TestCase) -> None:
    run = CLIENT.run("kanayama-circle", {"/duration": 0.5})
    case.assertEqual(run.status, "finished", run.message)


class KanayamaEqualsBuiltIn(unittest.TestCase):
    """The issue's first done-when point."""

    @classmethod
    def setUpClass(cls) -> None:
        cls.builtin = CLIENT.run("kanayama-circle", name="built-in kanayama")
        code, document, err = cli_run("kanayama-circle")
        assert code == 0, err
        cls.builtin_cli = document

    def assert_equal_metrics(self, metrics: Dict[str, Any], reference: Dict[str, Any]) -> None:
        differences = relative_differences(metrics, reference)
        self.assertGreater(len(differences), 5)
        worst = max(differences.items(), key=lambda item: item[1])
        self.assertLessEqual(worst[1], 1e-12, f"worst metric {worst[0]}: relative difference {worst[1]:.3g}")

    def test_websocket_run_external(self) -> None:
        run = CLIENT.run_external("kanayama-circle", kanayama.Kanayama(), name="py kanayama (ws)")
        self.assertEqual(run.status, "finished", run.message)
        self.assertEqual(run.preset, "kanayama-circle")
        self.assertEqual(run.ending.status, "finished")
        self.assertEqual(run.ending.steps, 2001)  # t = 0, 0.01, ..., 20 s: lock-step, one command per tick
        self.assert_equal_metrics(run.metrics, self.builtin.metrics)
        # The declared diagnostics are recorded channels, and equal the built-in's bit for bit.
        ours = run.series(["t", "x", "y", "external_y_e"])
        theirs = self.builtin.series(["t", "x", "y", "kanayama_y_e"])
        self.assertEqual(ours["x"].tobytes(), theirs["x"].tobytes())
        self.assertEqual(ours["external_y_e"].tobytes(), theirs["kanayama_y_e"].tobytes())
        self.assertEqual(run.channel_units.get("external_y_e"), "m")

    def test_stdio_cli_controller_cmd(self) -> None:
        code, document, err = cli_run("kanayama-circle", "--set", "/controller=" + json.dumps(EXTERNAL),
                                      "--controller-cmd", KANAYAMA_CMD)
        self.assertEqual(code, 0, err)
        self.assertEqual(document["status"], "finished")
        self.assert_equal_metrics(document["metrics"], self.builtin_cli["metrics"])

    def test_stdio_server_started_allowlisted_command(self) -> None:
        run = CLIENT.run("kanayama-circle", {"/controller": dict(EXTERNAL, params={"period": 0.01, "command": "kanayama_py"})},
                         name="py kanayama (server stdio)")
        self.assertEqual(run.status, "finished", run.message)
        self.assert_equal_metrics(run.metrics, self.builtin.metrics)
        text = json.dumps(run.data)
        self.assertIn("py-kanayama", text)  # the declared name is stored with the run
        self.assertIn("kanayama_py", text)  # and the allowlisted command that started it

    def test_a_command_not_allowlisted_is_refused_naming_the_field(self) -> None:
        with self.assertRaises(wmrlab.BadRequest) as caught:
            CLIENT.run("kanayama-circle", {"/controller": {"type": "external",
                                                           "params": {"period": 0.01, "command": "rm_rf"}}})
        self.assertIn("/controller/params/command", str(caught.exception) + json.dumps(
            [issue.pointer for issue in caught.exception.issues]))

    def test_parameter_override_and_bound(self) -> None:
        run = CLIENT.run_external("kanayama-circle", kanayama.Kanayama,
                                  {"/duration": 1.0, "/controller/params/parameters/k2": 8.0})
        self.assertEqual(run.status, "finished", run.message)
        self.assertEqual(run.scenario["controller"]["params"]["parameters"]["k2"], 8.0)
        run = CLIENT.run_external("kanayama-circle", kanayama.Kanayama,
                                  {"/duration": 1.0, "/controller/params/parameters": {"k2": 1000.0}})
        self.assertEqual(run.status, "controller_failed")
        self.assertIn("/controller/params/parameters/k2", run.message)


class Misbehaving(unittest.TestCase):
    """The issue's third done-when point, from Python: each ends its run with the right status
    and a message naming what went wrong; the server keeps serving."""

    def last_run(self) -> wmrlab.Run:
        return CLIENT.runs(limit=1)[0].refresh()

    def test_silent_ends_controller_timeout(self) -> None:
        import misbehaving

        started = time.monotonic()
        run = CLIENT.run_external("kanayama-circle", misbehaving.Silent(), {"/duration": 3.0,
                                                                            "/controller/params/timeout_s": 0.5})
        self.assertLess(time.monotonic() - started, 30)
        self.assertEqual(run.status, "controller_timeout", run.message)
        self.assertIn("0.5", run.message)
        assert_server_still_serves(self)

    def test_silent_server_started_command_times_out(self) -> None:
        run = CLIENT.run("kanayama-circle", {"/duration": 3.0, "/controller": {
            "type": "external", "params": {"period": 0.01, "timeout_s": 0.5, "command": "silent_py"}}})
        self.assertEqual(run.status, "controller_timeout", run.message)
        assert_server_still_serves(self)

    def test_garbage_answers_end_controller_failed_naming_the_field(self) -> None:
        import misbehaving

        for law, field in ((misbehaving.WrongLength(), "u"), (misbehaving.NotANumber(), "u[1]"),
                           (misbehaving.NaNCommand(), "u"), (misbehaving.UndeclaredDiagnostic(), "bogus")):
            with self.subTest(law=type(law).__name__):
                run = CLIENT.run_external("kanayama-circle", law, {"/duration": 3.0})
                self.assertEqual(run.status, "controller_failed", run.message)
                self.assertIn(field, run.message)
        assert_server_still_serves(self)

    def test_the_laws_exception_ends_controller_failed_with_its_text(self) -> None:
        import misbehaving

        with self.assertRaises(ZeroDivisionError):
            CLIENT.run_external("kanayama-circle", misbehaving.Raises(), {"/duration": 3.0})
        run = self.last_run().wait(30)
        self.assertEqual(run.status, "controller_failed", run.message)
        self.assertIn("ZeroDivisionError", run.message)
        assert_server_still_serves(self)

    def test_disconnect_mid_run_over_websocket_and_stdio(self) -> None:
        run = CLIENT.run("kanayama-circle", {"/duration": 3.0, "/controller": EXTERNAL}, wait=False)
        url = f"ws://127.0.0.1:{SERVER.port}/ws/runs/{run.id}/control"
        out = subprocess.run([PYTHON, "-m", "wmrlab.serve_controller", "misbehaving:ExitsAtOneSecond", "--path",
                              str(HERE), "--url", url], capture_output=True, text=True, timeout=120,
                             env=dict(os.environ, **ENV))
        self.assertNotEqual(out.returncode, 0)
        run.wait(60)
        self.assertEqual(run.status, "controller_failed", run.message)
        self.assertIn("disconnected", run.message)
        code, document, err = cli_run("kanayama-circle", "--set", "/duration=3", "--set",
                                      "/controller=" + json.dumps(EXTERNAL), "--controller-cmd",
                                      MISBEHAVING_CMD.format("ExitsAtOneSecond"))
        self.assertEqual(code, 1, err)
        self.assertEqual(document["status"], "controller_failed")
        self.assertIn("disconnected", document["message"])
        assert_server_still_serves(self)

    def test_a_line_that_is_not_json_over_stdio(self) -> None:
        hello = json.dumps({"type": "hello", "protocol": "wmrlab.controller.v1", "name": "sh", "version": "1"})
        scripts = {"instead of the hello": "echo 'this is not json'\nsleep 5\n",
                   "instead of a command": f"echo '{hello}'\nread setup\nread step\necho 'garbage'\nsleep 5\n"}
        for where, text in scripts.items():
            with self.subTest(where=where), tempfile.NamedTemporaryFile("w", suffix=".sh") as script:
                script.write(text)
                script.flush()
                code, document, err = cli_run("kanayama-circle", "--set", "/duration=1", "--set",
                                              "/controller=" + json.dumps(EXTERNAL), "--controller-cmd",
                                              f"sh {script.name}")
                self.assertEqual(code, 1, err)
                self.assertEqual(document["status"], "controller_failed")
                self.assertIn("not JSON", document["message"])


class OtherExamples(unittest.TestCase):
    def test_pid_on_the_velocity_commanded_robot(self) -> None:
        run = CLIENT.run_external("arfl-circle", pid_velcmd.PidVelcmd(), {"/duration": 40.0}, name="py pid velcmd")
        self.assertEqual(run.status, "finished", run.message)
        series = run.series(["t", "external_error_x", "external_error_y"])
        late = series["t"] >= 20.0
        error = (series["external_error_x"][late] ** 2 + series["external_error_y"][late] ** 2) ** 0.5
        self.assertLess(float(error.max()), 0.02)  # look-ahead point within 2 cm after the transient

    def test_scipy_mpc_on_kanayama_circle(self) -> None:
        try:
            import mpc_scipy
        except ImportError as missing:
            self.skipTest(f"{missing}: scripts/setup --browser installs python3-scipy")
        run = CLIENT.run_external("kanayama-circle", mpc_scipy.UnicycleMpc(),
                                  {"/duration": 10.0, "/controller/params/period": 0.1}, name="py mpc")
        self.assertEqual(run.status, "finished", run.message)
        series = run.series(["t", "x", "y", "external_solver_ok"])
        radius = (series["x"] ** 2 + series["y"] ** 2) ** 0.5
        self.assertLess(abs(float(radius[-1]) - 1.0), 0.02)  # on the 1 m circle at the end
        self.assertGreater(float(series["external_solver_ok"].mean()), 0.9)


class Campaigns(unittest.TestCase):
    """A sweep and a tuning of the external law's k2 through the server (one law process per
    member, started by the server under its allowlisted name), in compare with a built-in run.
    The 50-member, 20-trial version is examples/controllers/sweep_and_tune.py."""

    def test_sweep_and_tuning_of_k2_in_compare(self) -> None:
        k2 = "/controller/params/parameters/k2"
        external = {"type": "external", "params": {"period": 0.01, "command": "kanayama_py", "parameters": {"k2": 4.0}}}
        base = {"preset": "kanayama-circle", "overrides": {"/duration": 2.0, "/controller": external}}
        sweep = CLIENT.batch({"base": base, "mode": "grid", "parameters": [{"pointer": k2, "values": [1, 4, 8]}]},
                             progress=False)
        self.assertEqual(sweep.statuses, {"finished": 3})
        tuning = CLIENT.tune({"base": base, "gains": [{"pointer": k2, "min": 1, "max": 8}],
                              "objective": {"terms": [{"metric": "/errors/position_error/itae", "weight": 1}]},
                              "algorithm": "bobyqa", "budget": {"trials": 3}}, progress=False)
        self.assertEqual(tuning.status, "finished", tuning.message)
        self.assertEqual(len(tuning.trials), 3)
        builtin = CLIENT.run("kanayama-circle", {"/duration": 2.0})
        ids = [builtin.id] + [run.id for run in sweep.runs()] + [tuning.best["run_ids"][0]]
        answer = CLIENT._transport.json("GET", "/api/compare", {"ids": ids})
        self.assertEqual([run["controller"] for run in answer["runs"]], ["kanayama"] + ["external"] * (len(ids) - 1))
        itae = next(m for m in answer["metrics"] if m["pointer"] == "/errors/position_error/itae")["values"]
        self.assertEqual(itae[0], itae[2])  # the built-in and the external law at k2 = 4: the same
        self.assertGreater(itae[1], itae[3])  # k2 = 1 tracks worse than k2 = 8


class Token(unittest.TestCase):
    def test_run_external_on_a_server_with_a_token(self) -> None:
        server = Server(["--workers", "1"], token="s3cret-token").start()
        try:
            with self.assertRaises(wmrlab.ApiError):
                wmrlab.Client(server.url).run_external("kanayama-circle", kanayama.Kanayama, {"/duration": 0.5})
            run = wmrlab.Client(server.url, token="s3cret-token").run_external("kanayama-circle", kanayama.Kanayama,
                                                                               {"/duration": 0.5})
            self.assertEqual(run.status, "finished", run.message)
        finally:
            server.stop()


class OneControllerPerRun(unittest.TestCase):
    def test_a_second_controller_is_refused_and_the_first_serves_on(self) -> None:
        from wmrlab.controller_links import WebSocketLink
        from wmrlab.controller_protocol import serve

        run = CLIENT.run("kanayama-circle", {"/duration": 1.0, "/controller": EXTERNAL}, wait=False)
        url = f"ws://127.0.0.1:{SERVER.port}/ws/runs/{run.id}/control"
        first = WebSocketLink(url)
        with self.assertRaisesRegex(wmrlab.ConnectionFailed, "409: this run takes no controller"):
            WebSocketLink(url)
        with self.assertRaisesRegex(wmrlab.ConnectionFailed, "404: no such run"):
            WebSocketLink(f"ws://127.0.0.1:{SERVER.port}/ws/runs/999999/control")
        try:
            ending = serve(kanayama.Kanayama(), first)
        finally:
            first.close()
        self.assertEqual(ending.status, "finished")
        self.assertEqual(run.wait(60).status, "finished", run.message)


class LiveTuning(unittest.TestCase):
    def test_patch_reaches_the_law_at_the_next_tick(self) -> None:
        class Recording(kanayama.Kanayama):
            seen = []

            def step(self, obs):
                self.seen.append(obs.params["k2"])
                return super().step(obs)

        law = Recording()
        run = CLIENT.run_external("kanayama-circle", law, {"/duration": 3.0, "/realtime_factor": 1.0}, wait=False)
        deadline = time.monotonic() + 30
        while not law.seen and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)
        run.set_params({"parameters": {"k2": 6.5}})
        run.wait(60)
        self.assertEqual(run.status, "finished", run.message)
        self.assertEqual(law.seen[0], 4.0)
        self.assertEqual(law.seen[-1], 6.5)
        changed = law.seen.index(6.5)
        self.assertTrue(all(value == 6.5 for value in law.seen[changed:]))


if __name__ == "__main__":
    unittest.main(verbosity=2)

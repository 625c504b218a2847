"""The wmrlab Python client against a real `wmrlab serve` (tests/server.py starts it):
every public method, errors with their fields, series equal to the JSON series bit for bit,
live frames, waits, batches with compare, tunings, the example script. Run with
/usr/bin/python3 (numpy, python3-websocket); CTest registers it as python_client."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest
import urllib.request
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the package, without pip
sys.path.insert(0, str(HERE))

import wmrlab  # noqa: E402
from server import Server  # noqa: E402

SERVER: Server
CLIENT: wmrlab.Client
SHORT = {"/duration": 1.0}


def setUpModule() -> None:
    global SERVER, CLIENT
    SERVER = Server(["--workers", "2"]).start()
    CLIENT = wmrlab.Client(SERVER.url, timeout=30)


def tearDownModule() -> None:
    assert SERVER.stop() == 0, "".join(SERVER.output)


def raw_json(path: str):
    with urllib.request.urlopen(SERVER.url + path, timeout=30) as response:
        return json.loads(response.read())


def bits(values) -> np.ndarray:
    return np.asarray(values, dtype="<f8").view("<u8")


class ServerAndPresets(unittest.TestCase):
    def test_health_presets_preset_and_catalog(self) -> None:
        self.assertEqual(CLIENT.health()["status"], "ok")
        names = [p["name"] for p in CLIENT.presets()]
        self.assertIn("rmpc-kinematic", names)
        self.assertIn("kanayama-circle", names)
        scenario = CLIENT.preset("kanayama-circle")
        self.assertEqual(scenario["controller"]["type"], "kanayama")
        catalog = CLIENT.catalog()
        self.assertIn("controllers", catalog)
        self.assertIn("Client", repr(CLIENT))

    def test_module_help(self) -> None:
        env = dict(os.environ, PYTHONPATH=str(HERE.parent))
        out = subprocess.run([sys.executable, "-m", "wmrlab", "--url", SERVER.url, "presets"], env=env,
                             capture_output=True, text=True, timeout=60)
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("rmpc-kinematic", out.stdout)
        self.assertEqual(subprocess.run([sys.executable, "-m", "wmrlab", "--help"], env=env, capture_output=True,
                                        timeout=60).returncode, 0)


class Runs(unittest.TestCase):
    @classmethod
    def setUpClass(cls) -> None:
        cls.run_ = CLIENT.run("kanayama-circle", {"/duration": 2.0}, name="python client run")

    def test_run_waits_until_ended_with_metrics_and_scenario(self) -> None:
        run = self.run_
        self.assertEqual(run.status, "finished")
        self.assertTrue(run.ended)
        self.assertEqual(run.name, "python client run")
        self.assertEqual(run.preset, "kanayama-circle")
        self.assertEqual(run.controller, "kanayama")
        self.assertEqual(run.scenario["duration"], 2.0)
        self.assertIn("errors", run.metrics)
        self.assertIn("t", run.channels)
        self.assertEqual(run.channel_units.get("t"), "s")
        self.assertGreater(run.sample_count, 100)
        self.assertIn(str(run.id), repr(run))

    def test_series_equals_the_json_series_bit_for_bit(self) -> None:
        columns = self.run_.series()
        self.assertEqual(list(columns), self.run_.channels)
        stored = raw_json(f"/api/runs/{self.run_.id}/series")
        self.assertEqual(list(columns), stored["channels"])
        for name, values in stored["values"].items():
            array = columns[name]
            self.assertEqual(array.dtype, np.float64)
            self.assertEqual(len(array), self.run_.sample_count)
            finite = [v for v in values if not isinstance(v, str)]
            if len(finite) == len(values):
                np.testing.assert_array_equal(bits(values), array.view("<u8"), err_msg=name)
            else:  # "NaN" / "Infinity" in JSON: the same cells are non-finite here
                self.assertEqual([isinstance(v, str) for v in values], list(~np.isfinite(array)), name)

    def test_series_subset_window_downsampling_and_frame(self) -> None:
        columns = self.run_.series(["t", "x"], t_from=0.5, t_to=1.0)
        self.assertEqual(list(columns), ["t", "x"])
        self.assertGreaterEqual(columns["t"].min(), 0.5)
        self.assertLessEqual(columns["t"].max(), 1.0)
        self.assertEqual(len(self.run_.series(["x"], max_points=20)["x"]), 20)
        if wmrlab.series.have_pandas():
            self.assertEqual(list(self.run_.frame(["t", "x"]).columns), ["t", "x"])
        else:
            with self.assertRaisesRegex(ImportError, "pandas"):
                self.run_.frame()

    def test_listing_and_get_run(self) -> None:
        listed = CLIENT.runs(preset="kanayama-circle", status=["finished"], limit=500)
        self.assertIn(self.run_.id, [r.id for r in listed])
        self.assertIn(self.run_.id, [r.id for r in CLIENT.runs(name="python client")])
        again = CLIENT.get_run(self.run_.id)
        self.assertEqual(again.metrics, self.run_.metrics)

    def test_a_scenario_dict_with_overrides_and_tags(self) -> None:
        scenario = CLIENT.preset("kanayama-circle")
        run = CLIENT.run(scenario, {"/duration": 0.5, "/controller/params/k1": 2.0}, name="dict run", tags=["a", "b"],
                         note="from a dict")
        self.assertEqual(run.tags, ["a", "b"])  # stored by the server (issue 12)
        self.assertEqual((run.name, run.note), ("dict run", "from a dict"))
        found = CLIENT.runs(filter='tag = a and name = "dict run"', metrics=["/errors/position_error/rms"])
        self.assertEqual([r.id for r in found], [run.id])
        self.assertIn("/errors/position_error/rms", found[0].metric_values)
        run.label(name="renamed", tags=["c"])
        self.assertEqual((CLIENT.get_run(run.id).name, CLIENT.get_run(run.id).tags), ("renamed", ["c"]))
        self.assertEqual(run.scenario["controller"]["params"]["k1"], 2.0)
        self.assertEqual(scenario["duration"], CLIENT.preset("kanayama-circle")["duration"])  # not mutated

    def test_check_against_a_baseline(self) -> None:
        same = CLIENT.run("kanayama-circle", {"/duration": 2.0})
        verdict = same.check(golden=self.run_)
        self.assertTrue(verdict["pass"], verdict)
        changed = CLIENT.run("kanayama-circle", {"/duration": 2.0, "/controller/params/k1": 3.0})
        verdict = changed.check(self.run_.id, {"abs": 1e-6, "rel": 0, "time": 0})
        self.assertFalse(verdict["pass"])
        self.assertTrue(verdict["failed_channels"])
        with self.assertRaises(wmrlab.NotFound) as caught:
            changed.check()  # no golden run set for the preset
        self.assertEqual(caught.exception.code, "golden_not_found")


class LiveRuns(unittest.TestCase):
    def test_stream_yields_hello_samples_and_the_final_status(self) -> None:
        run = CLIENT.run("kanayama-circle", {"/duration": 2.0, "/realtime_factor": 2.0}, wait=False)
        self.assertIn(run.status, ("queued", "running"))
        frames = list(run.stream(rate=30))
        kinds = [f["type"] for f in frames]
        self.assertEqual(kinds[0], "hello")
        self.assertEqual(kinds[-1], "status")
        self.assertEqual(frames[-1]["status"], "finished")
        samples = [f for f in frames if f["type"] == "sample"]
        self.assertGreaterEqual(len(samples), 5)
        times = [f["t"] for f in samples]
        self.assertEqual(times, sorted(times))
        self.assertEqual(samples[0]["sample"]["t"], samples[0]["t"])
        self.assertEqual(set(samples[0]["sample"]), set(frames[0]["channels"]))
        self.assertEqual(run.status, "finished")
        ended = [f["type"] for f in run.stream()]  # an ended run: hello and status at once
        self.assertEqual((ended[0], ended[-1]), ("hello", "status"))

    def test_wait_timeout_live_params_events_and_stop(self) -> None:
        run = CLIENT.run("kanayama-circle", {"/duration": 120.0, "/realtime_factor": 1.0}, wait=False)
        with self.assertRaises(wmrlab.WaitTimeout):
            run.wait(0.3)
        self.assertIn(run.status, ("queued", "running"))
        # One stream throughout: a second connection opened after the change could miss its
        # event frame (it happened before the connection) and wait for the run's 120 s end.
        frames = run.stream()
        for frame in frames:  # until it has started (its first sample frame)
            if frame["type"] == "sample":
                break
        self.assertTrue(run.set_params({"k1": 2.5})["accepted"])
        for frame in frames:  # applied at the next control tick, then told as an event
            if frame["type"] == "event" and frame["kind"] == "params_changed":
                break
        frames.close()
        run.stop()
        self.assertEqual(run.wait(30).status, "stopped")
        events = run.events()
        self.assertEqual([e["kind"] for e in events if e["kind"] == "params_changed"], ["params_changed"])
        self.assertEqual(run.events(kind="params_changed")[0]["data"]["params"]["k1"], 2.5)
        with self.assertRaises(wmrlab.Conflict) as caught:
            run.stop()
        self.assertEqual((caught.exception.status, caught.exception.code), (409, "run_not_active"))


class Errors(unittest.TestCase):
    def test_unknown_preset(self) -> None:
        with self.assertRaises(wmrlab.NotFound) as caught:
            CLIENT.run("no-such-preset")
        error = caught.exception
        self.assertEqual((error.status, error.code, error.field), (404, "preset_not_found", "/preset"))
        self.assertIn("GET /api/presets", error.hint)
        self.assertIsInstance(error, wmrlab.ApiError)

    def test_invalid_scenario_lists_every_issue(self) -> None:
        with self.assertRaises(wmrlab.BadRequest) as caught:
            CLIENT.run("kanayama-circle", {"/duration": -1, "/dt": 0})
        error = caught.exception
        self.assertEqual(error.status, 400)
        pointers = {issue.pointer for issue in error.issues}
        self.assertTrue({"/duration", "/dt"} <= pointers, error.issues)
        self.assertTrue(all(issue.rule and issue.message for issue in error.issues))
        self.assertIn(error.field, pointers)

    def test_bad_parameters_and_unknown_ids(self) -> None:
        with self.assertRaises(wmrlab.NotFound) as caught:
            CLIENT.get_run(999999)
        self.assertEqual((caught.exception.code, caught.exception.field), ("run_not_found", "id"))
        with self.assertRaises(wmrlab.BadRequest) as caught:
            CLIENT.runs(limit=0)
        self.assertEqual((caught.exception.code, caught.exception.field), ("invalid_parameter", "limit"))
        with self.assertRaises(wmrlab.BadRequest) as caught:
            CLIENT.runs(status="nope")
        self.assertEqual(caught.exception.field, "status")
        with self.assertRaises(wmrlab.NotFound):
            CLIENT.get_batch(999999)
        with self.assertRaises(wmrlab.NotFound):
            CLIENT.get_tuning(999999)
        with self.assertRaises(ValueError):
            wmrlab.Client("127.0.0.1:8080")

    def test_unreachable_server(self) -> None:
        with self.assertRaises(wmrlab.ConnectionFailed):
            wmrlab.Client("http://127.0.0.1:9", timeout=5).health()

    def test_token(self) -> None:
        server = Server(token="s3cret").start()
        try:
            with self.assertRaises(wmrlab.Unauthorized) as caught:
                wmrlab.Client(server.url).presets()
            self.assertEqual((caught.exception.code, caught.exception.field), ("unauthorized", "Authorization"))
            client = wmrlab.Client(server.url, token="s3cret")
            run = client.run("kanayama-circle", SHORT)
            self.assertEqual(run.status, "finished")
            self.assertEqual([f["type"] for f in run.stream()][-1], "status")  # ?token= on the WebSocket
        finally:
            server.stop()


class Campaigns(unittest.TestCase):
    def test_batch_with_progress_runs_and_compare(self) -> None:
        batch = CLIENT.batch({"name": "python seeds",
                              "base": {"preset": "kanayama-circle",
                                       "overrides": {"/duration": 1.0, "/sensor_noise/position_std": 0.01}},
                              "seeds": [1, 2, 3]})
        self.assertEqual(batch.status, "finished")
        self.assertEqual(batch.progress["done"], 3)
        self.assertEqual(batch.statuses, {"finished": 3})
        runs = batch.runs()
        self.assertEqual(len(runs), 3)
        self.assertTrue(all(r.status == "finished" for r in runs))
        table = batch.compare(as_frame=False)
        self.assertEqual(sorted(table["id"]), sorted(r.id for r in runs))
        self.assertIn("/seed", table)
        self.assertIn("/errors/position_error/itae", table)
        self.assertTrue(all(math.isfinite(v) for v in table["/errors/position_error/itae"]))
        side_by_side = CLIENT.compare(runs[:2], metrics=["/errors/position_error/itae"], as_frame=False)
        self.assertEqual(list(side_by_side)[-1], "/errors/position_error/itae")
        with self.assertRaises(wmrlab.Conflict):
            batch.cancel()
        self.assertEqual(CLIENT.get_batch(batch.id).status, "finished")

    def test_cancel_a_running_batch(self) -> None:
        batch = CLIENT.batch({"base": {"preset": "kanayama-circle", "overrides": {"/realtime_factor": 1.0}},
                              "seeds": {"first": 1, "count": 6}}, wait=False)
        self.assertEqual(batch.status, "running")
        batch.cancel()
        self.assertEqual(batch.wait(60, progress=False).status, "cancelled")

    def test_tune_then_apply_the_best_gains(self) -> None:
        tuning = CLIENT.tune({"name": "python tuning",
                              "base": {"preset": "kanayama-circle", "overrides": {"/duration": 2, "/record/rate": 10}},
                              "gains": [{"pointer": "/controller/params/k1", "min": 0.2, "max": 6.0}],
                              "objective": {"terms": [{"metric": "/errors/position_error/itae"}]},
                              "algorithm": "bobyqa", "budget": {"trials": 5}})
        self.assertEqual(tuning.status, "finished", tuning.message)
        self.assertGreaterEqual(len(tuning.trials), 2)
        best = tuning.best
        self.assertIn("/controller/params/k1", best["gains"])
        self.assertLessEqual(best["objective"], tuning.initial["objective"])
        self.assertEqual(len(tuning.runs()), len(tuning.trials))
        self.assertEqual(len(tuning.compare(as_frame=False)["id"]), len(tuning.trials))
        applied = tuning.apply()
        self.assertEqual(applied.status, "finished")
        self.assertEqual(applied.scenario["controller"]["params"]["k1"], best["gains"]["/controller/params/k1"])


class Example(unittest.TestCase):
    def test_the_paper_figure_example_runs_without_matplotlib(self) -> None:
        script = HERE.parent / "examples" / "paper000_fig2_tube_entry.py"
        env = dict(os.environ, PYTHONPATH=str(HERE.parent), WMRLAB_URL=SERVER.url, WMRLAB_NO_PLOT="1")
        out = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=240)
        self.assertEqual(out.returncode, 0, out.stdout + out.stderr)
        self.assertIn("enters the tube", out.stdout)
        # docs/papers.md: the preset's real-time iteration enters at t = 2.1 s and stays (SLSQP: 2.0 s)
        self.assertIn("at t = 2.1 s and stays", out.stdout)

    @unittest.skipUnless(importlib.util.find_spec("matplotlib"), "matplotlib is not installed")
    def test_the_paper_figure_example_saves_its_figure_with_matplotlib(self) -> None:
        script = HERE.parent / "examples" / "paper000_fig2_tube_entry.py"
        env = dict(os.environ, PYTHONPATH=str(HERE.parent), WMRLAB_URL=SERVER.url)
        env.pop("WMRLAB_NO_PLOT", None)
        with tempfile.TemporaryDirectory() as where:
            out = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=240,
                                 cwd=where)
            self.assertEqual(out.returncode, 0, out.stdout + out.stderr)
            self.assertIn("saved tube_entry.png", out.stdout)
            with open(os.path.join(where, "tube_entry.png"), "rb") as figure:
                self.assertEqual(figure.read(8), b"\x89PNG\r\n\x1a\n")


if __name__ == "__main__":
    unittest.main(verbosity=2)

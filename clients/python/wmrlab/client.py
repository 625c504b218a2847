"""The entry point: a Client for one wmrlab server."""

from __future__ import annotations

import copy
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

from ._http import Transport
from .campaigns import Batch, Tuning
from .compare import comparison_table
from .controller import Controller
from .runs import Run

Scenario = Dict[str, Any]


class Client:
    """A wmrlab server's API.

    ``url``: where ``wmrlab serve`` listens; ``token``: its ``--token`` if it has one (sent as
    ``Authorization: Bearer``, and as ``?token=`` on the WebSocket only); ``timeout``: seconds
    for one request (waits add their own time to it).
    """

    def __init__(self, url: str = "http://127.0.0.1:8080", token: Optional[str] = None, timeout: float = 30.0) -> None:
        self._transport = Transport(url, token, timeout)
        self.url = self._transport.base
        self.timeout = timeout

    # --- the server and what it offers -----------------------------------------------------
    def health(self) -> Dict[str, Any]:
        """GET /api/health: status, version, store state and writer counters."""
        return self._transport.json("GET", "/api/health")

    def catalog(self) -> Dict[str, Any]:
        """Plants, references, disturbances and controllers with their parameter schemas."""
        return self._transport.json("GET", "/api/catalog")

    def presets(self) -> List[Dict[str, Any]]:
        """The presets: [{name, title, description, plant, controller}]."""
        return list(self._transport.json("GET", "/api/presets")["presets"])

    def preset(self, name: str) -> Scenario:
        """One preset's full scenario JSON (a dict to edit and pass to run())."""
        return self._transport.json("GET", f"/api/presets/{name}")

    # --- runs ----------------------------------------------------------------------------
    def run(self, preset_or_scenario: Union[str, Scenario], overrides: Optional[Mapping[str, Any]] = None,
            name: Optional[str] = None, tags: Optional[Sequence[str]] = None, wait: bool = True,
            timeout: Optional[float] = None, note: Optional[str] = None) -> Run:
        """Starts a run and (``wait``) waits until it has ended.

        ``preset_or_scenario``: a preset name or a whole scenario dict. ``overrides``:
        {JSON pointer: value}, e.g. {"/duration": 5, "/controller/params/k1": 2}. ``name``:
        the run's name (default: the scenario's), 1..200 characters; ``tags``: at most 32 of
        1..64 characters [A-Za-z0-9_.:-]; ``note``: at most 10,000 characters. The server
        stores all three (edit them later with Run.label()). Raises BadRequest with every
        ``issues`` entry for an invalid scenario, NotFound for an unknown preset,
        TooManyRequests when the queue is full.
        """
        pointers: Dict[str, Any] = dict(overrides or {})
        if isinstance(preset_or_scenario, str):
            body: Dict[str, Any] = {"preset": preset_or_scenario, "overrides": pointers}
        elif isinstance(preset_or_scenario, Mapping):
            body = {"scenario": dict(preset_or_scenario), "overrides": pointers}
        else:
            raise TypeError("run() takes a preset name or a scenario dict, got " + type(preset_or_scenario).__name__)
        if name is not None:
            body["name"] = name
        if tags:
            body["tags"] = list(tags)
        if note is not None:
            body["note"] = note
        created = self._transport.json("POST", "/api/runs", body=body)
        run = Run(self, created)
        return run.wait(timeout) if wait else run

    def run_external(self, preset_or_scenario: Union[str, Scenario], controller: Union[Controller, type],
                     overrides: Optional[Mapping[str, Any]] = None, name: Optional[str] = None,
                     wait: bool = True, timeout: Optional[float] = None) -> Run:
        """Runs a preset or scenario with a Python law (a wmrlab.Controller instance or class)
        in place of its controller, served from this process over the run's control
        WebSocket; returns the Run once it has ended (``wait``), else at once while a
        background thread serves it (``run.wait()`` then waits for both).

        The scenario's controller becomes ``{"type": "external", "params": {"period": <the
        replaced controller's period, else 0.01>, "parameters": {}}}``; ``overrides`` apply
        after that, so
        ``{"/controller/params/parameters/k2": 3}`` sets a declared parameter and
        ``/controller/params/timeout_s`` the per-tick deadline. A preset keeps its name on the
        run (compare finds its golden run). The law's own exception is raised here once the
        server has been told (the run ends controller_failed with its message).
        """
        from .controller_links import WebSocketLink

        law = controller() if isinstance(controller, type) else controller
        if not isinstance(law, Controller):
            raise TypeError("run_external() takes a wmrlab.Controller subclass or instance, got "
                            + type(law).__name__)
        law.hello()  # a bad declaration fails before anything is posted
        source = self.preset(preset_or_scenario) if isinstance(preset_or_scenario, str) else preset_or_scenario
        if not isinstance(source, Mapping):
            raise TypeError("run_external() takes a preset name or a scenario dict, got "
                            + type(preset_or_scenario).__name__)
        pointers: Dict[str, Any] = {"/controller": _external_controller(source.get("controller"))}
        pointers.update(overrides or {})
        if name is not None:
            pointers["/name"] = name
        if isinstance(preset_or_scenario, str):
            body: Dict[str, Any] = {"preset": preset_or_scenario, "overrides": pointers}
        else:
            body = _with_overrides(source, pointers)
        run = Run(self, self._transport.json("POST", "/api/runs", body=body))
        url = "ws" + self._transport.url(f"/ws/runs/{run.id}/control")[len("http"):]
        try:
            link = WebSocketLink(url, self._transport.token, connect_timeout=self.timeout)
        except Exception:
            try:  # nobody will serve it: end it now rather than after its connect_timeout_s
                run.stop()
            except Exception:
                pass
            raise

        # The law runs on its own thread while this one waits for the run's end on the server:
        # a law stuck in its step() (the run then ends controller_timeout) cannot hold the caller.
        run._serving = _ServingThread(law, link, run)
        run._serving.start()
        return run.wait(timeout) if wait else run

    def get_run(self, run_id: int) -> Run:
        """One stored or live run (GET /api/runs/{id})."""
        return Run(self, self._transport.json("GET", f"/api/runs/{int(run_id)}"))

    def runs(self, status: Union[None, str, Sequence[str]] = None, preset: Optional[str] = None,
             controller: Optional[str] = None, name: Optional[str] = None, limit: int = 50,
             offset: int = 0, filter: Optional[str] = None, metrics: Optional[Sequence[str]] = None,
             sort: Optional[str] = None, order: Optional[str] = None) -> List[Run]:
        """Stored runs, newest first (GET /api/runs). ``status``: one or several; ``name``: a
        substring; ``limit`` 1..500 a page. ``filter``: the run query (docs/research-api.md
        "Run query"), e.g. ``"controller = rmpc and metrics.errors.position_error.rms < 0.05 and
        tag = thesis"``; ``metrics``: metric pointers whose values each Run carries in
        ``metric_values``; ``sort``: a field, params.<path> or metrics.<path>; ``order``: "asc"
        or "desc". The Runs hold the summary; detail loads on use. A bad filter raises
        BadRequest (code ``invalid_query``, the position in its message)."""
        statuses = [status] if isinstance(status, str) else status
        answer = self._transport.json("GET", "/api/runs", {"status": list(statuses) if statuses else None,
                                                           "preset": preset, "controller": controller, "name": name,
                                                           "limit": limit, "offset": offset, "filter": filter,
                                                           "metrics": list(metrics) if metrics else None,
                                                           "sort": sort, "order": order})
        return [Run(self, record) for record in answer["runs"]]

    def compare(self, runs: Sequence[Union[int, Run]], metrics: Optional[Sequence[str]] = None,
                as_frame: Optional[bool] = None):
        """Runs side by side (GET /api/compare?ids=...), as Batch.compare() shows them."""
        ids = [r.id if isinstance(r, Run) else int(r) for r in runs]
        answer = self._transport.json("GET", "/api/compare", {"ids": ids, "metrics": list(metrics) if metrics else None})
        return comparison_table(answer["runs"], answer.get("parameters", []), answer.get("metrics", []), as_frame)

    # --- campaigns -----------------------------------------------------------------------
    def batch(self, spec: Mapping[str, Any], wait: bool = True, progress: bool = True,
              timeout: Optional[float] = None) -> Batch:
        """Starts a batch (POST /api/batches; the spec is docs/research-api.md's) and (``wait``)
        waits for it with a progress display."""
        created = self._transport.json("POST", "/api/batches", body=dict(spec))
        batch = Batch(self, created)
        return batch.wait(timeout, progress) if wait else batch

    def get_batch(self, batch_id: int) -> Batch:
        return Batch(self, self._transport.json("GET", f"/api/batches/{int(batch_id)}"))

    def tune(self, spec: Mapping[str, Any], wait: bool = True, progress: bool = True,
             timeout: Optional[float] = None) -> Tuning:
        """Starts an automatic tuning (POST /api/tunings) and (``wait``) waits for it."""
        created = self._transport.json("POST", "/api/tunings", body=dict(spec))
        tuning = Tuning(self, dict(created, spec=dict(spec)))
        return tuning.wait(timeout, progress) if wait else tuning

    def get_tuning(self, tuning_id: int) -> Tuning:
        return Tuning(self, self._transport.json("GET", f"/api/tunings/{int(tuning_id)}"))

    def __repr__(self) -> str:
        return f"<wmrlab.Client {self.url}>"


class _ServingThread:
    """Serves one run's law on a daemon thread; keeps what the law raised for Run.wait()."""

    def __init__(self, law: Controller, link: Any, run: Run) -> None:
        import threading

        self._law, self._link, self._run = law, link, run
        self.error: Optional[BaseException] = None
        self._thread = threading.Thread(target=self._serve, name=f"wmrlab-controller-{run.id}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _serve(self) -> None:
        from .controller_protocol import serve

        try:
            self._run.ending = serve(self._law, self._link)
        except BaseException as error:  # raised again by Run.wait() in the caller's thread
            self.error = error
        finally:
            self._link.close()

    def finish(self, grace: float) -> None:
        """After the run's end: lets the law read the end message (``grace`` seconds), then
        closes the link (a law stuck in step() stays behind, on its daemon thread)."""
        self._thread.join(grace)
        if self._thread.is_alive():
            self._link.close()
        if self.error is not None:
            error, self.error = self.error, None
            raise error


def _external_controller(replaced: Any) -> Dict[str, Any]:
    """The external controller that takes the place of a scenario's controller: an external
    one keeps its params (but not a server-side ``command``), another keeps only its period."""
    params: Dict[str, Any] = dict(replaced.get("params") or {}) if isinstance(replaced, Mapping) else {}
    if isinstance(replaced, Mapping) and replaced.get("type") == "external":
        params.pop("command", None)
    else:
        period = params.get("period")
        params = {"period": period if isinstance(period, (int, float)) and period > 0 else 0.01}
    # Present, so that an override /controller/params/parameters/<name> has its parent.
    params["parameters"] = dict(params.get("parameters") or {})
    return {"type": "external", "params": params}


def _with_overrides(scenario: Mapping[str, Any], pointers: Mapping[str, Any]) -> Scenario:
    """A copy of the scenario with each JSON pointer set (RFC 6901; the parent must exist)."""
    out = copy.deepcopy(dict(scenario))
    for pointer, value in pointers.items():
        if not pointer.startswith("/"):
            raise ValueError(f"override {pointer!r} is not a JSON pointer (it starts with '/')")
        tokens = [t.replace("~1", "/").replace("~0", "~") for t in pointer[1:].split("/")]
        target: Any = out
        for token in tokens[:-1]:
            target = target[int(token)] if isinstance(target, list) else target[token]
        last = tokens[-1]
        if isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value
    return out

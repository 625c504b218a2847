"""Batches and tunings: many stored runs driven by the server, waited for with progress."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence

from ._record import Record
from .compare import comparison_table
from .errors import WaitTimeout
from .progress import Progress
from .runs import MAX_WAIT_SECONDS, Run, _seconds

if TYPE_CHECKING:  # pragma: no cover
    from .client import Client

#: How often the progress display is refreshed while waiting (seconds): the wait ends at once
#: when the batch or tuning ends, whatever this is.
PROGRESS_PERIOD = 1.0


class _Campaign(Record):
    kind = ""  # "batches" or "tunings"
    label = ""  # "batch" or "tuning"
    query_key = ""  # the /api/compare selector

    @property
    def ended(self) -> bool:
        return self.status != "running"

    def _path(self) -> str:
        return f"/api/{self.kind}/{self.id}"

    def _read(self, wait: Optional[float] = None) -> None:
        query: Dict[str, Any] = dict(self._light_query())
        timeout = None
        if wait:
            query["wait"] = _seconds(wait)
            timeout = wait + self._client.timeout
        self._data = self._client._transport.json("GET", self._path(), query, timeout=timeout)

    def _light_query(self) -> Dict[str, Any]:
        return {}

    def refresh(self):
        self._read()
        return self

    def _progress_counts(self):
        raise NotImplementedError

    def wait(self, timeout: Optional[float] = None, progress: bool = True):
        """Blocks until it has ended (GET ?wait=); returns self.

        ``progress``: shows done/total (tqdm when installed, else a line on stderr) refreshed
        every PROGRESS_PERIOD s. ``timeout`` in seconds (None: as long as it takes); raises
        WaitTimeout when it runs out first.
        """
        deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
        done, total = self._progress_counts()
        bar = Progress(total, f"{self.label} {self.id}", progress)
        try:
            while not self.ended:
                remaining = MAX_WAIT_SECONDS if deadline is None else deadline - time.monotonic()
                if remaining <= 0:
                    raise WaitTimeout(f"{self.label} {self.id} is still {self.status} after {timeout} s")
                self._read(min(remaining, PROGRESS_PERIOD if progress else MAX_WAIT_SECONDS))
                done, total = self._progress_counts()
                bar.total = total
                bar.update(done)
        finally:
            bar.close(self.status)
        self._read()  # the whole record (members, trials) once it has ended
        return self

    def cancel(self):
        """Cancels it (its in-flight runs stop within a step); 409 Conflict when it has ended."""
        self._client._transport.json("POST", self._path() + "/cancel")
        return self

    def compare(self, metrics: Optional[Sequence[str]] = None, as_frame: Optional[bool] = None):
        """Its runs side by side (GET /api/compare?batch=|tuning=): one row per run with id,
        name, status, seed, the parameters that differ and every metric; a pandas DataFrame
        when pandas is installed (or ``as_frame=True``), else a dict of columns."""
        runs: List[Dict[str, Any]] = []
        parameters: List[Dict[str, Any]] = []
        metric_rows: List[Dict[str, Any]] = []
        offset = 0
        while True:
            page = self._client._transport.json("GET", "/api/compare",
                                                {self.query_key: self.id, "limit": 500, "offset": offset,
                                                 "metrics": list(metrics) if metrics else None})
            runs.extend(page["runs"])
            parameters = _extend_columns(parameters, page.get("parameters", []))
            metric_rows = _extend_columns(metric_rows, page.get("metrics", []))
            offset += len(page["runs"])
            if not page["runs"] or offset >= int(page.get("page", {}).get("total", offset)):
                break
        return comparison_table(runs, parameters, metric_rows, as_frame)

    def __repr__(self) -> str:
        return f"<wmrlab.{type(self).__name__} {self.id} {self.status} {self.name!r}>"


def _extend_columns(so_far: List[Dict[str, Any]], page: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """Joins the per-pointer value lists of compare pages (same pointers on every page when
    the selection is one batch or tuning; a pointer new on a later page is padded)."""
    if not so_far:
        return [dict(entry, values=list(entry.get("values", []))) for entry in page]
    length = len(so_far[0]["values"])
    index = {entry["pointer"]: entry for entry in so_far}
    page_length = len(page[0]["values"]) if page else 0
    for entry in page:
        if entry["pointer"] in index:
            index[entry["pointer"]]["values"].extend(entry["values"])
            index[entry["pointer"]]["differs"] = index[entry["pointer"]].get("differs") or entry.get("differs")
        else:
            padded = dict(entry, values=[None] * length + list(entry["values"]))
            so_far.append(padded)
            index[entry["pointer"]] = padded
    for entry in so_far:
        if len(entry["values"]) < length + page_length:
            entry["values"].extend([None] * (length + page_length - len(entry["values"])))
    return so_far


class Batch(_Campaign):
    """A batch (POST /api/batches): ``progress`` ({total, done, failed, running, queued,
    fraction, eta_seconds}), ``statuses``, ``runs()``, ``compare()``, ``cancel()``."""

    kind = "batches"
    label = "batch"
    query_key = "batch"

    def _light_query(self) -> Dict[str, Any]:
        return {"members": 0} if not self.ended else {}

    @property
    def progress(self) -> Dict[str, Any]:
        if "progress" not in self._data:
            self.refresh()
        return dict(self._data.get("progress", {}))

    @property
    def statuses(self) -> Dict[str, int]:
        return dict(self._data.get("statuses", {}))

    def _progress_counts(self):
        progress = self._data.get("progress") or {}
        done = int(progress.get("done", 0)) + int(progress.get("failed", 0))
        total = progress.get("total", self._data.get("total"))
        return done, None if total is None else int(total)

    def members(self) -> List[Dict[str, Any]]:
        """One entry per member: index, run_id (None until it started), status, values, seed."""
        return list(self._client._transport.json("GET", self._path(), {"members": 1}).get("members", []))

    def runs(self) -> List[Run]:
        """The member runs that started, in member order (records as GET /api/runs/{id})."""
        return [self._client.get_run(m["run_id"]) for m in self.members() if m.get("run_id") is not None]


class Tuning(_Campaign):
    """An automatic tuning (POST /api/tunings): ``trials``, ``best`` ({index, gains, objective,
    run_ids}), ``initial``, ``improvement``, ``apply()``, ``runs()``, ``compare()``, ``cancel()``."""

    kind = "tunings"
    label = "tuning"
    query_key = "tuning"

    @property
    def trials(self) -> List[Dict[str, Any]]:
        if "trials" not in self._data:
            self.refresh()
        return list(self._data.get("trials", []))

    @property
    def best(self) -> Optional[Dict[str, Any]]:
        if "best" not in self._data:
            self.refresh()
        return self._data.get("best")

    @property
    def initial(self) -> Optional[Dict[str, Any]]:
        return self._data.get("initial")

    @property
    def improvement(self) -> Optional[float]:
        return self._data.get("improvement")

    def _progress_counts(self):
        budget = (self._data.get("spec") or {}).get("budget") or {}
        total = budget.get("trials")
        return int(self._data.get("trial_count", len(self._data.get("trials", [])))), total

    def apply(self, wait: bool = True, timeout: Optional[float] = None) -> Run:
        """Starts a run with the best gains found (POST /api/tunings/{id}/apply)."""
        created = self._client._transport.json("POST", self._path() + "/apply")
        run = Run(self._client, created)
        return run.wait(timeout) if wait else run

    def runs(self) -> List[Run]:
        """Every trial's runs, trial after trial."""
        return [self._client.get_run(run_id) for trial in self.trials for run_id in trial.get("run_ids", [])]

"""One run on the server: its record, its samples, its live frames, stop, check."""

from __future__ import annotations

import json
import time
from typing import TYPE_CHECKING, Any, Dict, Iterator, List, Optional, Sequence, Union

import numpy as np

from ._record import Record
from .errors import ConnectionFailed, WaitTimeout
from .series import as_frame as _as_frame, decode_f64

if TYPE_CHECKING:  # pragma: no cover
    from .client import Client

#: The statuses of a run that has not ended; every other one (finished, stopped, diverged,
#: controller_failed, controller_timeout, interrupted, storage_full, timeout) is an end.
ACTIVE_RUN_STATUSES = ("queued", "running")

#: After the end of a run served by Client.run_external, how long the law's thread may take to
#: read the end message before its link is closed (seconds).
SERVING_GRACE_SECONDS = 5.0

#: The longest ?wait= the server takes (seconds); longer waits are several requests.
MAX_WAIT_SECONDS = 300.0


class Run(Record):
    """A run, as last read from the server (``refresh()`` reads it again).

    Attributes read from the record: ``id``, ``status``, ``name``, ``preset``, ``controller``,
    ``message``, ``sample_count``; the detail (``scenario``, ``metrics``, ``channels``,
    ``channel_units``) is fetched on first use when the record came from a listing.
    """

    def __init__(self, client: "Client", data: Dict[str, Any], tags: Optional[Sequence[str]] = None) -> None:
        super().__init__(client, data)
        if tags is not None and "tags" not in self._data:
            self._data["tags"] = list(tags)
        #: For a run served by Client.run_external: the server's end message to the law
        #: (controller_protocol.Ending), once the run has ended.
        self.ending = None
        self._serving = None  # run_external's thread serving the law (client._ServingThread)

    @property
    def tags(self) -> List[str]:
        """The run's tags as the server stores them (refresh() reads them again)."""
        return list(self._data.get("tags") or [])

    @property
    def note(self) -> str:
        return str(self._data.get("note") or "")

    @property
    def metric_values(self) -> Dict[str, Any]:
        """Client.runs(metrics=...): each metric asked for -> its value."""
        return dict(self._data.get("metric_values") or {})

    def label(self, name: Optional[str] = None, tags: Optional[Sequence[str]] = None,
              note: Optional[str] = None) -> "Run":
        """Renames the run, replaces its tags or its note (PATCH /api/runs/{id})."""
        body: Dict[str, Any] = {}
        if name is not None:
            body["name"] = name
        if tags is not None:
            body["tags"] = list(tags)
        if note is not None:
            body["note"] = note
        self._data.update(self._client._transport.json("PATCH", f"/api/runs/{self.id}", body=body))
        return self

    @property
    def ended(self) -> bool:
        return self.status not in ACTIVE_RUN_STATUSES

    @property
    def preset(self) -> Optional[str]:
        return self._data.get("preset")

    @property
    def controller(self) -> Optional[str]:
        return self._data.get("controller")

    @property
    def sample_count(self) -> int:
        return int(self._data.get("sample_count", 0))

    def _detail(self, key: str) -> Any:
        if key not in self._data:
            self.refresh()
        return self._data.get(key)

    @property
    def scenario(self) -> Dict[str, Any]:
        """The scenario the run ran, as stored (presets and overrides resolved)."""
        return self._detail("scenario")

    @property
    def metrics(self) -> Dict[str, Any]:
        """The run's metrics (nested dict; read again while the run has not ended)."""
        if not self.ended or "metrics" not in self._data:
            self.refresh()
        return self._data.get("metrics") or {}

    @property
    def channels(self) -> List[str]:
        return list(self._detail("channels") or [])

    @property
    def channel_units(self) -> Dict[str, str]:
        units = self._detail("channel_units")
        if isinstance(units, dict):
            return dict(units)
        return dict(zip(self.channels, units or []))

    def refresh(self) -> "Run":
        """Reads the record again; returns self."""
        self._data = self._client._transport.json("GET", f"/api/runs/{self.id}")
        return self

    # --- waiting --------------------------------------------------------------------------
    def wait(self, timeout: Optional[float] = None) -> "Run":
        """Blocks until the run has ended (GET ?wait=, no polling); returns self.

        ``timeout`` in seconds (None: as long as it takes). Raises WaitTimeout when it runs
        out first; the run goes on and ``status`` holds its state then.
        """
        deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
        while True:
            remaining = MAX_WAIT_SECONDS if deadline is None else deadline - time.monotonic()
            if self.ended and "metrics" in self._data:
                if self._serving is not None:  # run_external: the law's thread, and what it raised
                    serving, self._serving = self._serving, None
                    serving.finish(SERVING_GRACE_SECONDS)
                return self
            if remaining <= 0:
                self.refresh()
                if self.ended:
                    return self
                raise WaitTimeout(f"run {self.id} is still {self.status} after {timeout} s")
            seconds = min(remaining, MAX_WAIT_SECONDS)
            self._data = self._client._transport.json("GET", f"/api/runs/{self.id}", {"wait": _seconds(seconds)},
                                                      timeout=seconds + self._client.timeout)

    # --- samples --------------------------------------------------------------------------
    def series(self, channels: Optional[Sequence[str]] = None, *, as_frame: bool = False,
               t_from: Optional[float] = None, t_to: Optional[float] = None,
               max_points: Optional[int] = None) -> Union[Dict[str, np.ndarray], Any]:
        """The recorded samples as {channel: float64 numpy array} (``as_frame``: a DataFrame).

        Fetched as raw little-endian doubles (format=f64), so the values are the stored ones
        bit for bit. ``channels``: a subset (default every channel, ``t`` first); ``t_from`` /
        ``t_to``: a time window in seconds; ``max_points``: min/max-downsampled to that many rows.
        """
        query: Dict[str, Any] = {"format": "f64", "channels": list(channels) if channels else None,
                                 "from": t_from, "to": t_to, "max_points": max_points}
        _, headers, body = self._client._transport.request("GET", f"/api/runs/{self.id}/series", query)
        columns = decode_f64(headers, body)
        return _as_frame(columns) if as_frame else columns

    def frame(self, channels: Optional[Sequence[str]] = None, **window: Any):
        """series(..., as_frame=True): a pandas DataFrame (needs pandas)."""
        return self.series(channels, as_frame=True, **window)

    def events(self, kind: Optional[str] = None) -> List[Dict[str, Any]]:
        """Every event of the run ({id, t, kind, data}), oldest first; ``kind`` filters."""
        out: List[Dict[str, Any]] = []
        page = 1000
        while True:
            answer = self._client._transport.json("GET", f"/api/runs/{self.id}/events",
                                                  {"kind": kind, "limit": page, "offset": len(out)})
            out.extend(answer["events"])
            if len(answer["events"]) < page:
                return out

    # --- live -----------------------------------------------------------------------------
    def stream(self, rate: Optional[float] = None, timeout: Optional[float] = None) -> Iterator[Dict[str, Any]]:
        """Yields the live frames of /ws/runs/{id} as dicts, until the final status frame.

        Frame types: ``hello`` (the run, its channels, a downsampled history), ``sample``
        (``seq``, ``t``, ``values`` in channel order, plus ``sample``: {channel: value} added
        here, and ``dropped``: frames this viewer lost to a slow read), ``event`` and, last,
        ``status``. A run that has ended gives its hello and status at once. ``rate``: sample
        frames per second (the server's default is 30). Needs python3-websocket.
        """
        try:
            import websocket  # type: ignore  # Debian's python3-websocket (websocket-client)
        except ImportError as error:
            raise ImportError("stream() needs websocket-client (apt install python3-websocket)") from error
        url = self._client._transport.websocket_url(f"/ws/runs/{self.id}", {"rate": rate})
        try:
            connection = websocket.create_connection(url, timeout=timeout or self._client.timeout)
        except websocket.WebSocketBadStatusException as error:
            raise ConnectionFailed(f"/ws/runs/{self.id}: {error}") from None
        except OSError as error:
            raise ConnectionFailed(f"/ws/runs/{self.id}: {error}") from None
        channels: List[str] = []
        try:
            while True:
                try:
                    text = connection.recv()
                except websocket.WebSocketConnectionClosedException:
                    return
                if not text:
                    return
                frame = json.loads(text)
                kind = frame.get("type")
                if kind == "hello":
                    channels = list(frame.get("channels") or [])
                elif kind == "sample" and channels:
                    frame["sample"] = dict(zip(channels, frame.get("values", [])))
                elif kind == "status":
                    self._data["status"] = frame.get("status", self.status)
                yield frame
                if kind == "status":
                    return
        finally:
            connection.close()

    # --- acting ---------------------------------------------------------------------------
    def stop(self) -> "Run":
        """Stops a queued or running run (409 Conflict when it has ended); returns self."""
        self._client._transport.json("POST", f"/api/runs/{self.id}/stop")
        return self

    def set_params(self, params: Dict[str, Any]) -> Dict[str, Any]:
        """Live tuning: new gains, applied at the next control tick (PATCH /api/runs/{id}/params)."""
        return self._client._transport.json("PATCH", f"/api/runs/{self.id}/params", body={"params": params})

    def check(self, golden: Union[None, int, "Run"] = None,
              tolerances: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
        """Checks this run against a baseline (POST /api/runs/{id}/check); the verdict dict.

        ``golden``: the baseline run (a Run or an id; None: the golden run of the run's preset).
        ``tolerances``: the check body's ``default`` / ``channels`` / ``metrics`` /
        ``only_listed``, or just {"abs", "rel", "time"} for every channel and metric. The
        verdict has ``pass``, ``channels``, ``metrics``, ``failed_channels``, ``failed_metrics``.
        """
        body: Dict[str, Any] = {}
        if golden is not None:
            body["baseline"] = golden.id if isinstance(golden, Run) else int(golden)
        if tolerances:
            if set(tolerances) <= {"abs", "rel", "time"}:
                body["default"] = dict(tolerances)
            else:
                body.update(tolerances)
        return self._client._transport.json("POST", f"/api/runs/{self.id}/check", body=body)

    def __repr__(self) -> str:
        return f"<wmrlab.Run {self.id} {self.status} {self.name!r}>"


def _seconds(value: float) -> str:
    return f"{max(0.0, value):.3f}"

"""The one place that speaks HTTP: JSON in and out, the token, errors turned into ApiError."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.parse
import urllib.request
from typing import Any, Dict, Mapping, Optional, Tuple

from .errors import ApiError, ConnectionFailed


#: A GET answered 503 busy is sent again this many times, after the server's Retry-After
#: (at most MAX_RETRY_DELAY seconds each).
BUSY_RETRIES = 3
MAX_RETRY_DELAY = 5.0


class Transport:
    """HTTP to one wmrlab server (urllib from the standard library; one connection a request)."""

    def __init__(self, url: str, token: Optional[str], timeout: float) -> None:
        parsed = urllib.parse.urlsplit(url)
        if parsed.scheme not in ("http", "https") or not parsed.netloc:
            raise ValueError(f"url must be http://host:port, got {url!r}")
        self.base = f"{parsed.scheme}://{parsed.netloc}"
        self.token = token
        self.timeout = timeout

    def url(self, path: str, query: Optional[Mapping[str, Any]] = None) -> str:
        target = self.base + path
        if query:
            pairs = [(k, _query_value(v)) for k, v in query.items() if v is not None]
            if pairs:
                target += "?" + urllib.parse.urlencode(pairs)
        return target

    def websocket_url(self, path: str, query: Optional[Mapping[str, Any]] = None) -> str:
        """ws:// form of url(); the token goes as ?token= (the only place the server takes it so)."""
        merged = dict(query or {})
        if self.token:
            merged["token"] = self.token
        return "ws" + self.url(path, merged)[len("http"):]

    def request(self, method: str, path: str, query: Optional[Mapping[str, Any]] = None,
                body: Any = None, timeout: Optional[float] = None) -> Tuple[int, Dict[str, str], bytes]:
        """Sends one request; returns (status, headers, body) of a 2xx answer, raises ApiError else."""
        data = None
        headers = {"Accept": "application/json"}
        if body is not None:
            data = json.dumps(body, allow_nan=False).encode("utf-8")
            headers["Content-Type"] = "application/json"
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        for attempt in range(BUSY_RETRIES + 1):
            request = urllib.request.Request(self.url(path, query), data=data, method=method, headers=headers)
            try:
                with urllib.request.urlopen(request, timeout=timeout or self.timeout) as response:
                    return response.status, {k.lower(): v for k, v in response.headers.items()}, response.read()
            except urllib.error.HTTPError as error:
                payload = error.read() if error.fp else b""
                api_error = ApiError.from_response(error.code, payload, method, path, error.headers.get("Retry-After"))
                # 503 busy: the server's request pool is full for a moment; a GET is safe to repeat.
                if method == "GET" and api_error.code == "busy" and attempt < BUSY_RETRIES:
                    time.sleep(min(MAX_RETRY_DELAY, api_error.retry_after or 1.0))
                    continue
                raise api_error from None
            except (urllib.error.URLError, ConnectionError, TimeoutError, OSError) as error:
                reason = getattr(error, "reason", error)
                raise ConnectionFailed(f"{method} {self.base}{path}: {reason}") from None
        raise AssertionError("unreachable")

    def json(self, method: str, path: str, query: Optional[Mapping[str, Any]] = None, body: Any = None,
             timeout: Optional[float] = None) -> Any:
        _, _, payload = self.request(method, path, query, body, timeout)
        return json.loads(payload.decode("utf-8"), parse_constant=_non_finite)


def _query_value(value: Any) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, (list, tuple)):
        return ",".join(str(v) for v in value)
    return str(value)


def _non_finite(name: str) -> float:
    # The server writes non-finite numbers as the strings "NaN"/"Infinity"; bare constants are
    # not expected, but a lenient parse costs nothing.
    return float({"NaN": "nan", "Infinity": "inf", "-Infinity": "-inf"}[name])

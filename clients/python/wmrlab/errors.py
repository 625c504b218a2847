"""The exceptions the client raises.

Every refusal of the server is an :class:`ApiError` built from its error JSON
``{"error": {"code", "message", "field", "hint", "issues"?}}``; one subclass per HTTP family
so that ``except wmrlab.NotFound`` reads as what it means.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Optional


@dataclass(frozen=True)
class Issue:
    """One problem of an invalid scenario or spec (``error.issues[i]``)."""

    pointer: str  # JSON Pointer into the request body ("" for the whole body)
    rule: str
    got: Any
    message: str


class WmrlabError(Exception):
    """Base of everything this package raises on purpose."""


class ApiError(WmrlabError):
    """The server refused a request: its HTTP status and error fields.

    ``field`` names the query parameter, path parameter, header or JSON Pointer at fault
    (``None`` when the request is not at fault); ``issues`` lists every problem of an invalid
    scenario (code ``invalid_scenario``) or research spec, else it is empty.
    """

    def __init__(self, status: int, code: str, message: str, field: Optional[str] = None,
                 hint: Optional[str] = None, issues: Optional[List[Issue]] = None,
                 method: str = "", path: str = "", retry_after: Optional[float] = None) -> None:
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        self.hint = hint
        self.issues = list(issues or [])
        self.method = method
        self.path = path
        self.retry_after = retry_after
        text = f"{status} {code}: {message}"
        if field is not None:
            text += f" (field {field!r})"
        if hint:
            text += f"; {hint}"
        super().__init__(text)

    @classmethod
    def from_response(cls, status: int, body: bytes, method: str = "", path: str = "",
                      retry_after: Optional[str] = None) -> "ApiError":
        """The error for a non-2xx answer; a body that is not the error JSON still gives one."""
        import json

        error: Dict[str, Any] = {}
        try:
            parsed = json.loads(body.decode("utf-8", "replace"))
            if isinstance(parsed, dict) and isinstance(parsed.get("error"), dict):
                error = parsed["error"]
        except ValueError:
            pass
        code = str(error.get("code", "http_%d" % status))
        message = str(error.get("message", body[:200].decode("utf-8", "replace") or "HTTP %d" % status))
        issues = [Issue(str(i.get("pointer", "")), str(i.get("rule", "")), i.get("got"), str(i.get("message", "")))
                  for i in error.get("issues", []) if isinstance(i, dict)]
        retry = None
        if retry_after is not None:
            try:
                retry = float(retry_after)
            except ValueError:
                retry = None
        kind = _FAMILIES.get(status, ServerError if status >= 500 else ApiError)
        return kind(status, code, message, error.get("field"), error.get("hint"), issues, method, path, retry)


class BadRequest(ApiError):
    """400: a parameter or body the server will not take (see ``field``, ``issues``)."""


class Unauthorized(ApiError):
    """401: the server wants a token (``Client(token=...)``)."""


class Forbidden(ApiError):
    """403/421: a foreign Origin or Host."""


class NotFound(ApiError):
    """404: no such run, preset, batch or tuning."""


class Conflict(ApiError):
    """409: the object is in the wrong state (e.g. stopping a run that has ended)."""


class PayloadTooLarge(ApiError):
    """413."""


class TooManyRequests(ApiError):
    """429: the queue is full; ``retry_after`` says when to try again (seconds)."""


class ServerError(ApiError):
    """5xx: busy (503), storage full (507) or an internal error."""


_FAMILIES = {400: BadRequest, 401: Unauthorized, 403: Forbidden, 421: Forbidden, 404: NotFound,
             409: Conflict, 413: PayloadTooLarge, 429: TooManyRequests}


class ConnectionFailed(WmrlabError):
    """The server could not be reached (not running, wrong URL, connection cut)."""


class WaitTimeout(WmrlabError):
    """``wait(timeout)`` ran out before the object ended; the object is still usable."""

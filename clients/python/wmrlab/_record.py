"""What a run, a batch and a tuning share on the client: the record last read from the server."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict

if TYPE_CHECKING:  # pragma: no cover
    from .client import Client


class Record:
    def __init__(self, client: "Client", data: Dict[str, Any]) -> None:
        self._client = client
        self._data = dict(data)

    @property
    def id(self) -> int:
        return int(self._data["id"])

    @property
    def data(self) -> Dict[str, Any]:
        """The record as the server last sent it."""
        return self._data

    @property
    def status(self) -> str:
        return str(self._data.get("status", ""))

    @property
    def name(self) -> str:
        return str(self._data.get("name", ""))

    @property
    def message(self) -> str:
        return str(self._data.get("message", ""))

"""The two transports of the external-controller protocol: one JSON message per line on
stdin/stdout (a child process of `wmrlab run --controller-cmd` or of the server), or one per
text frame on the WebSocket /ws/runs/{id}/control. Both give controller_protocol.serve() the
same three calls: send(text), receive() -> text or None at the end, close()."""

from __future__ import annotations

import os
import sys
from typing import BinaryIO, Optional

from .controller import PROTOCOL
from .errors import ConnectionFailed


class StdioLink:
    """Lines on a pair of binary streams (default: the process's stdin and stdout).

    ``claim_stdout``: the protocol keeps a private copy of file descriptor 1 and points fd 1
    and sys.stdout at stderr, so that a print() in the law, or a C extension writing to fd 1,
    lands in the controller's log instead of corrupting the protocol.
    """

    def __init__(self, inp: Optional[BinaryIO] = None, out: Optional[BinaryIO] = None,
                 claim_stdout: bool = False) -> None:
        self._in = inp if inp is not None else sys.stdin.buffer
        if out is None and claim_stdout:
            sys.stdout.flush()
            out = os.fdopen(os.dup(1), "wb", buffering=0)
            os.dup2(2, 1)
            sys.stdout = sys.stderr
        self._out = out if out is not None else sys.stdout.buffer

    def send(self, text: str) -> None:
        try:
            self._out.write(text.encode("utf-8") + b"\n")
            self._out.flush()
        except BrokenPipeError:
            raise ConnectionFailed("the server closed the controller's stdout") from None

    def receive(self) -> Optional[str]:
        line = self._in.readline()
        if not line:
            return None  # EOF: the server has gone or ended the run
        return line.decode("utf-8")

    def close(self) -> None:
        try:
            self._out.flush()
        except (BrokenPipeError, ValueError):
            pass


class WebSocketLink:
    """Text frames on ws://HOST:PORT/ws/runs/{id}/control (python3-websocket).

    ``token``: the server's --token, sent as Authorization: Bearer. ``connect_timeout``:
    seconds for the TCP connection and the upgrade; then receive() blocks as long as the
    server takes (a queued run may wait for a free worker before its first step).
    """

    def __init__(self, url: str, token: Optional[str] = None, connect_timeout: float = 30.0) -> None:
        try:
            import websocket  # type: ignore  # Debian's python3-websocket (websocket-client)
        except ImportError as error:
            raise ImportError("the WebSocket transport needs websocket-client (apt install python3-websocket)") from error
        self._websocket = websocket
        headers = [f"Authorization: Bearer {token}"] if token else []
        try:
            self._connection = websocket.create_connection(url, timeout=connect_timeout, subprotocols=[PROTOCOL],
                                                           header=headers, enable_multithread=False)
        except websocket.WebSocketBadStatusException as error:
            raise ConnectionFailed(f"{url}: {_refusal(error)}") from None
        except (OSError, websocket.WebSocketException) as error:
            raise ConnectionFailed(f"{url}: {error}") from None
        self._connection.settimeout(None)
        # One small frame per tick each way: Nagle's delay would add up to 40 ms a tick.
        try:
            import socket
            self._connection.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except (OSError, AttributeError):
            pass

    def send(self, text: str) -> None:
        try:
            self._connection.send(text)
        except (OSError, self._websocket.WebSocketException) as error:
            raise ConnectionFailed(f"control WebSocket: {error}") from None

    def receive(self) -> Optional[str]:
        try:
            message = self._connection.recv()
        except self._websocket.WebSocketConnectionClosedException:
            return None
        except OSError as error:
            raise ConnectionFailed(f"control WebSocket: {error}") from None
        if isinstance(message, bytes):
            message = message.decode("utf-8")
        return message or None

    def close(self) -> None:
        try:
            self._connection.close()
        except (OSError, self._websocket.WebSocketException):
            pass


#: What a refused upgrade of /ws/runs/{id}/control means, for a websocket-client too old to
#: hand over the server's error JSON (Debian 12's 1.2.3 gives only the status line).
_REFUSALS = {
    400: "the upgrade was refused (it must offer the subprotocol " + PROTOCOL + ")",
    401: "the server wants its token (--token, or Client(token=...))",
    403: "a foreign Origin or Host",
    404: "no such run",
    409: "this run takes no controller over the WebSocket: it has ended, its controller is not external, "
         "the server starts its command itself, or a controller is (or was) connected already",
}


def _refusal(error: Exception) -> str:
    """The server's error JSON message from a refused upgrade, else what its status means."""
    import json

    status = getattr(error, "status_code", None)
    body = getattr(error, "resp_body", None)
    if body:
        try:
            detail = json.loads(body.decode("utf-8", "replace") if isinstance(body, bytes) else body)["error"]
            return f"{status or ''} {detail.get('code')}: {detail.get('message')}".strip()
        except (ValueError, KeyError, TypeError):
            pass
    if status in _REFUSALS:
        return f"{status}: {_REFUSALS[status]}"
    return str(error)

# Over 500 lines: the one shared harness of the reliability suite (server process, raw HTTP/WebSocket clients, store checks).
"""Shared code of the reliability suite (tests/reliability/*_test.py).

Each test file starts its own real `wmrlab serve --port 0` on 127.0.0.1 with a fresh data
directory, attacks it from the outside, prints its figures as `figure: ...` lines and ends with
the line 'N passed, N failed' (exit 1 when anything failed). Only loopback addresses are ever
contacted, and every loop here is bounded in count and in time.

Run one file by hand:  WMRLAB_BINARY=build/wmrlab /usr/bin/python3 tests/reliability/host_allowlist_test.py
"""

import http.client
import json
import os
import re
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LOOPBACK = "127.0.0.1"
LISTENING = re.compile(r"listening on http://(\S+?):(\d+)/")


def binary():
    path = os.environ.get("WMRLAB_BINARY") or os.path.join(REPO_ROOT, "build", "wmrlab")
    if not os.path.exists(path):
        print(f"harness: no wmrlab binary at {path} (set WMRLAB_BINARY)")
        sys.exit(2)
    return path


class Results:
    """Counts checks; prints each failure at once and the closing line at the end."""

    current = None  # the Results of this test file, for run() below

    def __init__(self, name):
        Results.current = self
        self.name = name
        self.passed = 0
        self.failed = 0
        self.started = time.monotonic()

    def check(self, label, condition, detail=""):
        if condition:
            self.passed += 1
            print(f"ok: {label}" + (f" ({detail})" if detail else ""), flush=True)
        else:
            self.failed += 1
            print(f"FAIL: {label}" + (f" ({detail})" if detail else ""), flush=True)
        return bool(condition)

    def figure(self, text):
        print(f"figure: {text}", flush=True)

    def finish(self):
        print(f"{self.name}: {time.monotonic() - self.started:.1f} s", flush=True)
        print(f"{self.passed} passed, {self.failed} failed", flush=True)
        sys.exit(1 if self.failed else 0)

    def skip(self, reason):
        print(f"skipped: {reason}", flush=True)
        print("0 passed, 0 failed, 1 skipped", flush=True)
        sys.exit(0)


class Server:
    """One `wmrlab serve` process on 127.0.0.1 with its own data directory."""

    def __init__(self, args=(), env=None, data_dir=None, nofile=None, keep_data=False, start_timeout=30):
        self.own_dir = data_dir is None
        self.data_dir = data_dir or tempfile.mkdtemp(prefix="wmrlab-reliability-")
        self.keep_data = keep_data
        self.args = list(args)
        self.env = dict(os.environ)
        for key in list(self.env):
            if key.startswith("WMRLAB_") and key != "WMRLAB_BINARY":
                del self.env[key]
        self.env.update(env or {})
        self.nofile = nofile
        self.lines = []
        self.lines_lock = threading.Lock()
        self.proc = None
        self.port = None
        self.start_timeout = start_timeout
        try:
            self.start()
        except RuntimeError:
            if self.own_dir:
                shutil.rmtree(self.data_dir, ignore_errors=True)
            raise

    def _preexec(self):
        os.setsid()
        if self.nofile:
            resource.setrlimit(resource.RLIMIT_NOFILE, (self.nofile, self.nofile))

    def start(self):
        command = [binary(), "serve", "--host", LOOPBACK, "--port", "0", "--data-dir", self.data_dir] + self.args
        self.lines = []
        self.proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=self.env,
                                     preexec_fn=self._preexec, text=True, errors="replace")
        found = threading.Event()

        def pump():
            for line in self.proc.stdout:
                with self.lines_lock:
                    if len(self.lines) < 100000:
                        self.lines.append(line.rstrip("\n"))
                match = LISTENING.search(line)
                if match and not found.is_set():
                    self.port = int(match.group(2))
                    found.set()
            found.set()

        threading.Thread(target=pump, daemon=True).start()
        found.wait(self.start_timeout)
        if self.port is None:
            self.proc.kill()
            self.proc.wait(10)
            raise RuntimeError("wmrlab serve did not start: " + " | ".join(self.output()[:3]))
        return self

    def output(self):
        with self.lines_lock:
            return list(self.lines)

    @property
    def pid(self):
        return self.proc.pid

    @property
    def host(self):
        return f"{LOOPBACK}:{self.port}"

    def alive(self):
        return self.proc.poll() is None

    def terminate(self, timeout=30):
        """SIGTERM and wait; returns the exit code (None when it had to be killed)."""
        if self.proc.poll() is not None:
            return self.proc.returncode
        self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)
            return None

    def kill9(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def close(self):
        if self.proc and self.proc.poll() is None:
            self.terminate(20)
        if self.own_dir and not self.keep_data:
            shutil.rmtree(self.data_dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def db_path(self):
        return os.path.join(self.data_dir, "wmrlab.db")

    # --- HTTP ------------------------------------------------------------------------------

    def request(self, method, path, body=None, headers=None, timeout=30, content_type="application/json"):
        return request(self.port, method, path, body, headers, timeout, content_type)

    def get(self, path, **kw):
        return self.request("GET", path, **kw)

    def post(self, path, body=None, **kw):
        return self.request("POST", path, body, **kw)

    def submit(self, body, **kw):
        """POST /api/runs; returns the Reply."""
        return self.post("/api/runs", body, **kw)

    def run(self, id_):
        reply = self.get(f"/api/runs/{id_}")
        return reply.json if reply.status == 200 else None

    def wait_run(self, id_, statuses=None, timeout=60, not_statuses=("queued", "running")):
        """Polls until the run's status is in `statuses` (default: any ended one)."""
        deadline = time.monotonic() + timeout
        run = None
        while time.monotonic() < deadline:
            run = self.run(id_)
            if run is not None:
                if statuses is not None and run["status"] in statuses:
                    return run
                if statuses is None and run["status"] not in not_statuses:
                    return run
            time.sleep(0.05)
        return run

    def health_latency(self, timeout=10):
        """Seconds one GET /api/health took (timeout + 1 when it failed)."""
        started = time.monotonic()
        try:
            reply = self.get("/api/health", timeout=timeout)
            if reply.status != 200:
                return timeout + 1
        except OSError:
            return timeout + 1
        return time.monotonic() - started

    # --- /proc ------------------------------------------------------------------------------

    def fd_count(self):
        return len(os.listdir(f"/proc/{self.pid}/fd"))

    def socket_count(self):
        """Descriptors of the server that are sockets (its listener and its connections): the
        store's read connections, a bounded pool that keeps up to four db + wal pairs open, are
        not counted."""
        count = 0
        for name in os.listdir(f"/proc/{self.pid}/fd"):
            try:
                count += os.readlink(f"/proc/{self.pid}/fd/{name}").startswith("socket:")
            except OSError:  # closed meanwhile
                pass
        return count

    def rss_kb(self):
        return proc_status_kb(self.pid, "VmRSS")

    def peak_rss_kb(self):
        return proc_status_kb(self.pid, "VmHWM")

    def thread_count(self):
        return len(os.listdir(f"/proc/{self.pid}/task"))


class Reply:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = headers  # dict, lower-case names
        self.body = body
        self._json = None
        self._parsed = False
        self.failure = None

    @property
    def json(self):
        if not self._parsed:
            self._parsed = True
            try:
                self._json = json.loads(self.body.decode("utf-8"))
            except (ValueError, UnicodeDecodeError):
                self._json = None
        return self._json

    @property
    def error(self):
        """The error object of an error body, or {}."""
        body = self.json
        if isinstance(body, dict) and isinstance(body.get("error"), dict):
            return body["error"]
        return {}

    @property
    def code(self):
        return self.error.get("code")

    def __repr__(self):
        return f"<{self.status} {self.failure or self.body[:200]!r}>"


def request(port, method, path, body=None, headers=None, timeout=30, content_type="application/json"):
    """One HTTP/1.1 request on its own connection. `headers` may set Host (then it is sent as
    given). A dict/list body is sent as JSON; bytes and str as they are. A request that gets
    no answer (reset, closed, timed out) returns a Reply with status None."""
    try:
        return _request(port, method, path, body, headers, timeout, content_type)
    except (OSError, http.client.HTTPException) as e:
        reply = Reply(None, {}, b"")
        reply.failure = f"{e.__class__.__name__}: {e}"
        return reply


def _request(port, method, path, body, headers, timeout, content_type):
    headers = dict(headers or {})
    conn = http.client.HTTPConnection(LOOPBACK, port, timeout=timeout)
    try:
        has_host = any(k.lower() == "host" for k in headers)
        conn.putrequest(method, path, skip_host=has_host, skip_accept_encoding=True)
        if isinstance(body, (dict, list)):
            payload = json.dumps(body).encode()
        elif isinstance(body, str):
            payload = body.encode()
        else:
            payload = body
        if payload is not None and content_type and not any(k.lower() == "content-type" for k in headers):
            headers["Content-Type"] = content_type
        for key, value in headers.items():
            conn.putheader(key, value)
        if payload is not None:
            conn.putheader("Content-Length", str(len(payload)))
        conn.endheaders(payload)
        response = conn.getresponse()
        data = response.read()
        return Reply(response.status, {k.lower(): v for k, v in response.getheaders()}, data)
    finally:
        conn.close()


def raw_exchange(port, data, timeout=10, max_bytes=1 << 20):
    """Sends raw bytes, returns whatever comes back until the peer closes or `timeout`."""
    with socket.create_connection((LOOPBACK, port), timeout=timeout) as sock:
        sock.sendall(data)
        chunks = []
        total = 0
        deadline = time.monotonic() + timeout
        while total < max_bytes and time.monotonic() < deadline:
            try:
                chunk = sock.recv(65536)
            except socket.timeout:
                break
            except ConnectionResetError:
                break
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if b"\r\n\r\n" in b"".join(chunks) and _complete(b"".join(chunks)):
                break
        return b"".join(chunks)


def _complete(data):
    head, _, rest = data.partition(b"\r\n\r\n")
    match = re.search(rb"content-length:\s*(\d+)", head, re.I)
    return match is not None and len(rest) >= int(match.group(1))


def parse_raw_response(data):
    """(status, headers dict, body bytes) of a raw HTTP/1.1 response with Content-Length."""
    head, _, rest = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    if not lines or not lines[0].startswith("HTTP/"):
        return None, {}, b""
    status = int(lines[0].split()[1])
    headers = {}
    for line in lines[1:]:
        key, _, value = line.partition(":")
        headers[key.strip().lower()] = value.strip()
    return status, headers, rest


def proc_status_kb(pid, key):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def percentile(values, fraction):
    if not values:
        return float("nan")
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, int(round(fraction * (len(ordered) - 1)))))
    return ordered[index]


def preset_body(name="kanayama-circle", **overrides):
    """{"preset": name, "overrides": {"/pointer": value}}; keyword names use __ for /."""
    return {"preset": name, "overrides": {"/" + key.replace("__", "/"): value for key, value in overrides.items()}}


def load_preset(name):
    with open(os.path.join(REPO_ROOT, "presets", name + ".json")) as f:
        return json.load(f)


def websocket_url(server, run_id, rate=None, token=None):
    query = []
    if rate is not None:
        query.append(f"rate={rate}")
    if token is not None:
        query.append(f"token={token}")
    return f"ws://{server.host}/ws/runs/{run_id}" + ("?" + "&".join(query) if query else "")


def open_viewer(server, run_id, rate=None, timeout=10, header=None, token=None):
    import websocket  # python3-websocket (Debian), installed by scripts/setup

    return websocket.create_connection(websocket_url(server, run_id, rate, token), timeout=timeout,
                                       header=header or [], origin=None, suppress_origin=True)


def read_frames(ws, seconds, max_frames=100000):
    """JSON frames received within `seconds` (or until the close), with their arrival times."""
    import websocket

    frames = []
    deadline = time.monotonic() + seconds
    while len(frames) < max_frames:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            break
        ws.settimeout(remaining)
        try:
            text = ws.recv()
        except websocket.WebSocketTimeoutException:
            break
        except (websocket.WebSocketConnectionClosedException, ConnectionError, OSError):
            break
        if not text:
            break
        try:
            frames.append((time.monotonic(), json.loads(text)))
        except ValueError:
            frames.append((time.monotonic(), {"type": "unparseable", "text": text[:200]}))
    return frames


def sqlite_query(db_path, sql):
    """Runs one statement with the sqlite3 command-line tool; returns its output lines."""
    result = subprocess.run(["sqlite3", "-readonly", db_path, sql], capture_output=True, text=True, timeout=60)
    return result.stdout.strip().splitlines()


def find_bare_null_numbers(value, path=""):
    """JSON Pointers of nulls inside arrays of numbers (where a number is promised)."""
    found = []
    if isinstance(value, list):
        has_number = any(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        for i, item in enumerate(value):
            if item is None and has_number:
                found.append(f"{path}/{i}")
            else:
                found.extend(find_bare_null_numbers(item, f"{path}/{i}"))
    elif isinstance(value, dict):
        for key, item in value.items():
            found.extend(find_bare_null_numbers(item, f"{path}/{key}"))
    return found


def start_server(results, args=(), new_options=(), server_class=None, **kw):
    """Starts a server with `args` + `new_options` (the trust options of issue 10). A binary
    that does not know them yet (today's code) fails that check, and the server is started
    without them so that the rest of the test still measures the defect itself."""
    server_class = server_class or Server
    new_options = list(new_options)
    try:
        server = server_class(list(args) + new_options, **kw)
        if new_options:
            results.check("serve accepts " + " ".join(new_options), True)
        return server
    except RuntimeError as e:
        if not new_options or "unknown option" not in str(e):
            raise
        results.check("serve accepts " + " ".join(new_options), False, str(e)[:160])
        return server_class(list(args), **kw)


def corrected_latencies(latencies, interval):
    """Latencies as probes sent every `interval` s would have seen them, whatever the stalls:
    one probe that took L stands for the probes due during it too, which would have waited
    L - k * interval (the correction for coordinated omission)."""
    corrected = []
    for latency in latencies:
        corrected.append(latency)
        missed = int(latency / interval)
        corrected.extend(latency - k * interval for k in range(1, min(missed, 100000) + 1))
    return corrected


def run(main):
    """Runs a test file's main(); an exception out of it is one more failure, and the closing
    line is printed all the same."""
    import traceback

    try:
        main()
    except SystemExit:
        raise
    except BaseException:  # noqa: BLE001 - reported, then the test fails
        traceback.print_exc()
        results = Results.current or Results("unknown")
        results.check("the test ran to its end without an exception", False)
        results.finish()

"""The live view's HTTP server (stdlib ``http.server``, one thread per request), on 127.0.0.1 by
default.

Routes:

- ``GET /``: the page; ``GET /static/NAME``: its scripts and style, served from this package
  (``gcs_tools/view/static``), so the page needs no network beyond this server;
- ``GET /api/meta``: the row fields, the systems shown, whether commands are on;
- ``GET /api/stream``: Server-Sent Events, one ``data:`` JSON per update (everything new since
  the previous one: rows, events, texts, and every vehicle's status), at most every
  :data:`PUSH_MIN_S`, at least every second;
- ``POST /api/command``: a button (:mod:`gcs_tools.view.actions`), only with the token printed at
  start in the ``X-View-Token`` header (403 without it or with another), a JSON body (400 when it
  is not JSON, names an unknown command or system, or a bad value; 413 over the size limit; 415
  for another content type: a cross-site form cannot send ``application/json`` without a CORS
  pre-flight, which this server never grants).

Every request whose ``Host`` is not this machine's loopback name (or the address it is bound to)
is refused with 403 (a page of another site reaching the server by DNS rebinding). Reading is
allowed without the token (telemetry only), commanding is not.
"""

from __future__ import annotations

import hmac
import json
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

from gcs_tools.view.actions import MAX_BODY_BYTES, BadRequest, parse_request
from gcs_tools.view.state import ROW_FIELDS, Cursor, ViewState

PUSH_MIN_S = 0.03  # between two pushes of one stream [s wall]: batches rows, bounds the page's work
KEEPALIVE_S = 1.0  # a push at least this often (status: link age, PAUSED)
TOKEN_HEADER = "X-View-Token"
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
CONTENT_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                 ".css": "text/css; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml"}  # fmt: skip


def static_files() -> dict[str, bytes]:
    """Every file of ``gcs_tools/view/static`` by name (the only files the server serves)."""
    root = resources.files("gcs_tools.view") / "static"
    return {p.name: p.read_bytes() for p in root.iterdir() if p.is_file() and not p.name.startswith(".")}


def _json(obj) -> bytes:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).encode()


class ViewServer(ThreadingHTTPServer):
    """The server (module docstring). ``workers``: {system id: LinkWorker}; ``token``: None turns
    the commands off."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, address, state: ViewState, workers: dict, token: str | None, title: str = "sitl-gcs view"):
        super().__init__(address, ViewHandler)
        self.state = state
        self.workers = workers
        self.token = token
        self.title = title
        self.files = static_files()
        self.closing = threading.Event()
        host = address[0]
        self.allowed_hosts = set(LOOPBACK_NAMES) | {host}

    @property
    def port(self) -> int:
        return self.server_address[1]

    def close(self) -> None:
        self.closing.set()
        self.shutdown()
        self.server_close()


class ViewHandler(BaseHTTPRequestHandler):
    server: ViewServer
    server_version = "sitl-gcs-view"
    sys_version = ""

    def log_message(self, format, *args) -> None:  # noqa: A002 - http.server's name
        pass  # the terminal shows the URL and the vehicles, not every request

    # ------------------------------------------------------------------ answers
    def _send(self, status: int, body: bytes, content_type: str = "application/json") -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy", "default-src 'self'; img-src 'self' data:")
        self.end_headers()
        self.wfile.write(body)

    def _error(self, status: int, why: str) -> None:
        self._send(status, _json({"ok": False, "error": why}))

    def _host_ok(self) -> bool:
        host = (self.headers.get("Host") or "").strip().lower()
        name = host.rsplit(":", 1)[0] if not host.endswith("]") else host
        if name in self.server.allowed_hosts:
            return True
        self._error(HTTPStatus.FORBIDDEN, f"Host {host!r} is not this machine's loopback name")
        return False

    # ------------------------------------------------------------------ GET
    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        if not self._host_ok():
            return
        path = self.path.split("?", 1)[0]
        files = self.server.files
        if path in ("/", "/index.html"):
            self._send(HTTPStatus.OK, files["index.html"], CONTENT_TYPES[".html"])
        elif path.startswith("/static/"):
            name = path[len("/static/") :]
            body = files.get(name)
            if body is None:
                self._error(HTTPStatus.NOT_FOUND, f"no such file {name!r}")
                return
            suffix = name[name.rfind(".") :] if "." in name else ""
            self._send(HTTPStatus.OK, body, CONTENT_TYPES.get(suffix, "application/octet-stream"))
        elif path == "/api/meta":
            meta = {"fields": ROW_FIELDS, "systems": sorted(self.server.workers),
                    "commands": self.server.token is not None, "title": self.server.title}  # fmt: skip
            self._send(HTTPStatus.OK, _json(meta))
        elif path == "/api/stream":
            self._stream()
        elif path == "/favicon.ico":
            self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
        else:
            self._error(HTTPStatus.NOT_FOUND, f"no such page {path!r}")

    def _stream(self) -> None:
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        state = self.server.state
        cursor = Cursor()
        version = -1
        try:
            while not self.server.closing.is_set():
                version = state.wait(version, KEEPALIVE_S)
                payload = state.update(cursor, time.time())
                self.wfile.write(b"data: " + _json(payload) + b"\n\n")
                self.wfile.flush()
                time.sleep(PUSH_MIN_S)
        except (BrokenPipeError, ConnectionResetError, OSError):
            return  # the page went away

    # ------------------------------------------------------------------ POST
    def do_POST(self) -> None:  # noqa: N802 - http.server's name
        if not self._host_ok():
            return
        if self.path.split("?", 1)[0] != "/api/command":
            self._error(HTTPStatus.NOT_FOUND, f"no such endpoint {self.path!r}")
            return
        token = self.server.token
        given = self.headers.get(TOKEN_HEADER, "")
        if token is None:
            self._error(HTTPStatus.FORBIDDEN, "commands are off (sitl-gcs view --read-only)")
            return
        if not given or not hmac.compare_digest(given.encode(), token.encode()):
            self._error(HTTPStatus.FORBIDDEN, "no valid token: open the URL sitl-gcs view printed (?token=...)")
            return
        ctype = (self.headers.get("Content-Type") or "").split(";", 1)[0].strip().lower()
        if ctype != "application/json":
            self._error(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, "Content-Type must be application/json")
            return
        try:
            length = int(self.headers.get("Content-Length", ""))
        except ValueError:
            self._error(HTTPStatus.LENGTH_REQUIRED, "Content-Length required")
            return
        if length < 0 or length > MAX_BODY_BYTES:
            self._error(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, f"body over {MAX_BODY_BYTES} bytes")
            return
        body = self.rfile.read(length)
        try:
            req = parse_request(body, self.server.workers)
        except BadRequest as exc:
            self._error(HTTPStatus.BAD_REQUEST, str(exc))
            return
        answer = self.server.workers[req.system].submit(req)
        self._send(HTTPStatus.OK, _json(answer))


__all__ = ["ViewServer", "TOKEN_HEADER", "static_files"]

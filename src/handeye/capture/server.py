"""The capture's local web server: one self-contained page (``page.html``, inline script and
style, no network beyond this server) and a small JSON API over a :class:`CaptureSession`.

Standard library only (:class:`http.server.ThreadingHTTPServer`). Bound to 127.0.0.1 by default;
every request must carry the session's random token (``?token=...`` or the header
``X-Handeye-Token``), or is refused with 403 before anything else is read. A thread polls the
sources continuously (the live frame, the robot's pose, automatic capture).

API (all answers JSON unless stated; errors ``{"error": "one line"}``):

* ``GET /`` the page (HTML); ``GET /api/state`` :meth:`CaptureSession.state`;
  ``GET /api/frame.png`` the latest image, at most :data:`PREVIEW_WIDTH` pixels wide (PNG);
* ``POST /api/capture`` (``{"force": false}``), ``POST /api/move`` (``{"index": 0}``),
  ``POST /api/calibrate``, ``POST /api/auto`` (``{"on": true}``): the session's actions;
  a refusal is 409 with its reason;
* ``GET /files/PATH`` a file of the data set folder (the calibration's report and results).
"""

from __future__ import annotations

import hmac
import json
import mimetypes
import secrets
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

import numpy as np

from handeye.capture.session import CaptureSession
from handeye.errors import HandEyeError

__all__ = ["PREVIEW_WIDTH", "CaptureServer", "page_html"]

#: Widest live image sent to the page, pixels (larger frames are subsampled by a whole factor).
PREVIEW_WIDTH = 800
#: Largest request body read, bytes.
MAX_BODY = 4096


def page_html() -> str:
    """The page's HTML (package data ``page.html``)."""
    return resources.files("handeye.capture").joinpath("page.html").read_text(encoding="utf-8")


def _preview(image: np.ndarray) -> tuple[bytes, int]:
    """The PNG of ``image`` subsampled to at most PREVIEW_WIDTH wide, and the factor."""
    from handeye.vision.imageio import encode_png

    step = max(1, -(-image.shape[1] // PREVIEW_WIDTH))
    return encode_png(np.ascontiguousarray(image[::step, ::step])), step


class CaptureServer:
    """The page and API of a session on ``host:port`` (module docstring).

    Parameters
    ----------
    session : CaptureSession
    host : str
        Address to bind (default 127.0.0.1: this computer only).
    port : int
        0: a free port.
    token : str, optional
        Default a random 128-bit URL-safe token.
    poll_period_s : float
        Pause between two polls of the sources, seconds.
    """

    def __init__(
        self,
        session: CaptureSession,
        host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
        poll_period_s: float = 0.1,
    ) -> None:
        self.session = session
        self.token = token or secrets.token_urlsafe(16)
        self.poll_period_s = poll_period_s
        self._stop = threading.Event()
        self._png: tuple[float, bytes, int] | None = None
        handler = type("Handler", (_Handler,), {"app": self})
        try:
            self.httpd = ThreadingHTTPServer((host, port), handler)
        except OSError as exc:
            raise HandEyeError(
                f"--port: cannot listen on {host}:{port} ({exc.strerror})"
            ) from None
        self.httpd.daemon_threads = True
        self.host, self.port = host, int(self.httpd.server_address[1])
        self._threads: list[threading.Thread] = []

    @property
    def url(self) -> str:
        """The page's address with the token."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/?token={self.token}"

    def start(self) -> CaptureServer:
        """Serve and poll in background threads; returns self."""
        for target in (self.httpd.serve_forever, self._poll_loop):
            t = threading.Thread(target=target, daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def stop(self) -> None:
        """Stop serving and polling."""
        self._stop.set()
        self.httpd.shutdown()
        self.httpd.server_close()
        for t in self._threads:
            t.join(timeout=10)

    def _poll_loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.session.poll()
            except HandEyeError as exc:
                self.session.message = str(exc)
            self._stop.wait(self.poll_period_s)

    def frame_png(self) -> tuple[bytes, int] | None:
        """The latest frame's preview PNG and its subsampling factor (None before a frame)."""
        live = self.session.latest()
        if live is None:
            return None
        if self._png is None or self._png[0] != live.frame.stamp:
            data, step = _preview(live.frame.image)
            self._png = (live.frame.stamp, data, step)
        return self._png[1], self._png[2]

    def authorised(self, query: dict[str, list[str]], header: str | None) -> bool:
        """Whether a request carries the token (constant-time comparison)."""
        given = header or (query.get("token") or [""])[0]
        return hmac.compare_digest(given.encode(), self.token.encode())

    def action(self, path: str, body: dict[str, Any]) -> dict[str, Any]:
        """Run a POST action; returns its JSON answer (HandEyeError propagates)."""
        s = self.session
        if path == "/api/capture":
            return {"name": s.capture(force=bool(body.get("force", False)))}
        if path == "/api/move":
            q = s.move_to_suggestion(int(body.get("index", 0)))
            return {"q_deg": np.degrees(q).round(3).tolist()}
        if path == "/api/calibrate":
            return {"calibration": s.calibrate()}
        if path == "/api/auto":
            s.auto_capture = bool(body.get("on", False))
            return {"auto_capture": s.auto_capture}
        raise KeyError(path)


class _Handler(BaseHTTPRequestHandler):
    """One request: the token first, then the route."""

    app: CaptureServer
    server_version = "handeye-capture"

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base's name
        return None

    def _send(self, code: int, body: bytes, kind: str) -> None:
        self.send_response(code)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, code: int, value: Any) -> None:
        from handeye.capture.state import plain

        self._send(code, json.dumps(plain(value)).encode(), "application/json")

    def _allowed(self) -> tuple[bool, str]:
        parts = urlsplit(self.path)
        ok = self.app.authorised(parse_qs(parts.query), self.headers.get("X-Handeye-Token"))
        if not ok:
            self._json(403, {"error": "forbidden: the token is missing or wrong"})
        return ok, parts.path

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        ok, path = self._allowed()
        if not ok:
            return
        if path in ("/", "/index.html"):
            self._send(200, page_html().encode(), "text/html; charset=utf-8")
        elif path == "/api/state":
            self._json(200, self.app.session.state())
        elif path == "/api/frame.png":
            png = self.app.frame_png()
            if png is None:
                self._json(404, {"error": "no frame yet"})
            else:
                self._send(200, png[0], "image/png")
        elif path.startswith("/files/"):
            self._file(unquote(path[len("/files/") :]))
        else:
            self._json(404, {"error": f"no such page: {path}"})

    def _file(self, rel: str) -> None:
        root = self.app.session.folder.resolve()
        p = (root / rel).resolve()
        if not p.is_relative_to(root) or not p.is_file():
            self._json(404, {"error": f"no such file in the capture: {rel}"})
            return
        kind = mimetypes.guess_type(p.name)[0] or "application/octet-stream"
        if kind.startswith("text/") or p.suffix in (".json", ".yaml", ".py", ".urdf"):
            kind = ("text/html" if p.suffix == ".html" else "text/plain") + "; charset=utf-8"
        self._send(200, Path(p).read_bytes(), kind)

    def do_POST(self) -> None:  # noqa: N802 - http.server's name
        ok, path = self._allowed()
        if not ok:
            return
        try:
            n = min(int(self.headers.get("Content-Length") or 0), MAX_BODY)
            body = json.loads(self.rfile.read(n) or b"{}") if n else {}
            if not isinstance(body, dict):
                raise ValueError("expected a JSON object")
        except ValueError as exc:
            self._json(400, {"error": f"bad request body: {exc}"})
            return
        t0 = time.monotonic()
        try:
            answer = self.app.action(path, body)
        except KeyError:
            self._json(404, {"error": f"no such action: {path}"})
        except HandEyeError as exc:
            self._json(409, {"error": " ".join(str(exc).split())})
        else:
            self._json(200, {**answer, "seconds": round(time.monotonic() - t0, 3)})

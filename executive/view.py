"""The web view of a run: the tree, the blackboard, the camera and the map, live or replayed.

One page (``executive/web/index.html``) for both: ``imagine fetch --view PORT`` serves it while
the mission runs, ``imagine replay RUN_DIR --port PORT`` from a finished run folder. Either way
the server reads the run folder's ``events.jsonl`` (flushed line by line as the run goes, so
the live view is the replay of what has happened so far), ``tree.json``, ``map.json`` and
``map_base.png``; the camera frames come from the recorder while live and from
``camera.gif`` afterwards. The page polls ``/api/state`` (JSON over HTTP, no protocol of our
own); ``/api/state?t=T`` folds the log up to simulated time T, which the replay's slider
sets. Served by werkzeug's threaded development server on 127.0.0.1 only.
"""

from __future__ import annotations

import io
import json
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Protocol

from PIL import Image
from werkzeug.serving import BaseWSGIServer, WSGIRequestHandler, make_server
from werkzeug.wrappers import Request, Response

STATUS_LETTERS = {"RUNNING": "R", "SUCCESS": "S", "FAILURE": "F", "INVALID": "I"}


class FrameSource(Protocol):
    """The run's kept camera frames, annotated (as in ``camera.gif``)."""

    def count(self) -> int:
        """How many frames there are now."""
        ...

    def png(self, index: int) -> bytes:
        """Frame ``index`` as PNG bytes (IndexError if there is none)."""
        ...


class GifFrames:
    """The frames of a finished run's ``camera.gif``."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._frames: list[bytes] | None = None

    def _load(self) -> list[bytes]:
        if self._frames is None:
            self._frames = []
            if self.path.exists():
                with Image.open(self.path) as gif:
                    for k in range(getattr(gif, "n_frames", 1)):
                        gif.seek(k)
                        self._frames.append(_png(gif.convert("RGB")))
        return self._frames

    def count(self) -> int:
        """How many frames the GIF holds."""
        return len(self._load())

    def png(self, index: int) -> bytes:
        """Frame ``index`` as PNG."""
        return self._load()[index]


class ImageListFrames:
    """Frames kept in memory by a running mission's recorder (a list that grows)."""

    def __init__(self, images: list[Image.Image]) -> None:
        self.images = images

    def count(self) -> int:
        """How many frames have been kept so far."""
        return len(self.images)

    def png(self, index: int) -> bytes:
        """Frame ``index`` as PNG."""
        return _png(self.images[index])


def _png(image: Image.Image) -> bytes:
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return buffer.getvalue()


@dataclass
class RunState:
    """What the run looked like at one moment, folded from the event log.

    Attributes:
        t_s: Simulated time of the last event folded in.
        tick: The tick.
        statuses: Per node name, [status letter, feedback message] as last seen.
        visited: Names of the nodes the last recorded tick visited (the path that ran).
        blackboard: Per watched key, its last value as logged.
        estimate: The localiser's pose estimate (x, y, yaw).
        truth: The true pose (ground truth, for the picture only).
        particles: A sample of the particles' (x, y).
        path: The planned path's points.
        frame: Index of the last camera frame kept, or None.
        outcome: The final outcome and reason, once the run ended.
    """

    t_s: float = 0.0
    tick: int = 0
    statuses: dict[str, list[str]] = field(default_factory=dict)
    visited: list[str] = field(default_factory=list)
    blackboard: dict[str, Any] = field(default_factory=dict)
    estimate: list[float] | None = None
    truth: list[float] | None = None
    trail: list[list[float]] = field(default_factory=list)
    particles: list[list[float]] = field(default_factory=list)
    path: list[list[float]] = field(default_factory=list)
    frame: int | None = None
    outcome: dict[str, str] | None = None

    def fold(self, event: dict[str, Any]) -> None:
        """Take one event of ``events.jsonl`` into the state."""
        kind = event.get("event")
        self.t_s = float(event.get("t", self.t_s))
        if kind == "status":
            self.statuses[str(event["behaviour"])] = [
                STATUS_LETTERS.get(str(event["status"]), "?"), str(event.get("message", ""))]
        elif kind == "tick":
            self.tick = int(event["tick"])
            self.visited = list(event.get("visited", []))
        elif kind == "blackboard":
            self.blackboard[str(event["key"])] = event.get("value")
        elif kind == "pose":
            self.estimate, self.truth = event.get("estimate"), event.get("truth")
            if self.estimate is not None:
                self.trail.append(self.estimate[:2])
            self.tick = int(event.get("tick", self.tick))
        elif kind == "particles":
            self.particles = event.get("xy", [])
        elif kind == "path":
            self.path = event.get("xy", [])
        elif kind == "frame":
            self.frame = int(event["index"])
        elif kind == "end":
            self.outcome = {"outcome": str(event.get("outcome")),
                            "reason": str(event.get("reason"))}

    def as_json(self) -> dict[str, Any]:
        """The state for the page."""
        return {"t": self.t_s, "tick": self.tick, "statuses": self.statuses,
                "visited": self.visited, "blackboard": self.blackboard,
                "estimate": self.estimate, "truth": self.truth, "trail": self.trail[-2000:],
                "particles": self.particles, "path": self.path, "frame": self.frame,
                "outcome": self.outcome}


def state_at(events: Iterable[dict[str, Any]], t_s: float | None = None) -> RunState:
    """The run's state after every event up to simulated time ``t_s`` (None: all)."""
    state = RunState()
    for event in events:
        if t_s is not None and float(event.get("t", 0.0)) > t_s:
            break
        state.fold(event)
    return state


class EventLog:
    """``events.jsonl``, read again from where it was left each time it is asked.

    A line the writer has not finished (no newline yet) is left for the next read.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.events: list[dict[str, Any]] = []
        self._offset = 0
        self._lock = threading.Lock()

    def read(self) -> list[dict[str, Any]]:
        """Every complete event so far."""
        with self._lock:
            if self.path.exists():
                with self.path.open("rb") as f:
                    f.seek(self._offset)
                    chunk = f.read()
                end = chunk.rfind(b"\n") + 1
                for line in chunk[:end].splitlines():
                    if line.strip():
                        self.events.append(json.loads(line))
                self._offset += end
            return list(self.events)


def _page() -> bytes:
    return resources.files("executive").joinpath("web/index.html").read_bytes()


class ViewApp:
    """The WSGI application: the page, the run's state and its pictures.

    Args:
        run_dir: The run folder (read as it is written, while live).
        frames: The camera frames.
        live: Whether the run is still going (the page follows the latest state).
    """

    def __init__(self, run_dir: Path, frames: FrameSource, live: bool) -> None:
        self.run_dir, self.frames, self.live = run_dir, frames, live
        self.log = EventLog(run_dir / "events.jsonl")

    def __call__(self, environ: dict[str, Any], start_response: Callable[..., Any]
                 ) -> Iterable[bytes]:
        """Serve one WSGI request."""
        request = Request(environ)
        return self.respond(request)(environ, start_response)

    def respond(self, request: Request) -> Response:
        """The response to one request."""
        path = request.path
        if path in ("/", "/index.html"):
            return Response(_page(), mimetype="text/html")
        if path == "/api/meta":
            return self._json(self._meta())
        if path == "/api/state":
            t = request.args.get("t", type=float)
            events = self.log.read()
            return self._json({"live": self.live, **state_at(events, t).as_json()})
        if path.startswith("/api/frame/"):
            try:
                return Response(self.frames.png(int(path.rsplit("/", 1)[1].split(".")[0])),
                                mimetype="image/png")
            except (IndexError, ValueError):
                return Response("no such frame", status=404)
        if path == "/api/map.png" and (self.run_dir / "map_base.png").exists():
            return Response((self.run_dir / "map_base.png").read_bytes(), mimetype="image/png")
        return Response("not found", status=404)

    def _meta(self) -> dict[str, Any]:
        def read(name: str) -> Any:
            p = self.run_dir / name
            return json.loads(p.read_text()) if p.exists() else None

        times = sorted({float(e.get("t", 0.0)) for e in self.log.read()})
        return {"live": self.live, "tree": read("tree.json"), "map": read("map.json"),
                "times": times, "frames": self.frames.count()}

    @staticmethod
    def _json(value: Any) -> Response:
        return Response(json.dumps(value), mimetype="application/json",
                        headers={"Cache-Control": "no-store"})


class _QuietHandler(WSGIRequestHandler):
    """Serves without logging each request (stderr is for errors)."""

    def log_request(self, code: int | str = "-", size: int | str = "-") -> None:
        """Log nothing."""


class ViewServer:
    """The view served on 127.0.0.1 from a background thread, until ``close``.

    Args:
        app: What to serve.
        port: The port (0: any free one; ``port`` says which).
    """

    def __init__(self, app: ViewApp, port: int) -> None:
        self.app = app
        self._server: BaseWSGIServer = make_server("127.0.0.1", port, app, threaded=True,
                                                       request_handler=_QuietHandler)
        self.port = int(self._server.server_port)
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True,
                                        name="view-server")
        self._thread.start()

    @property
    def url(self) -> str:
        """Where the page is."""
        return f"http://127.0.0.1:{self.port}/"

    def close(self) -> None:
        """Stop serving."""
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5.0)

    def __enter__(self) -> ViewServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def replay_server(run_dir: Path, port: int) -> ViewServer:
    """Serve a finished run folder.

    Raises:
        ValueError: If the folder holds no ``events.jsonl``.
    """
    if not (run_dir / "events.jsonl").is_file():
        raise ValueError(f"{run_dir}: no events.jsonl here; give the folder a fetch wrote "
                         "(its --out)")
    return ViewServer(ViewApp(run_dir, GifFrames(run_dir / "camera.gif"), live=False), port)

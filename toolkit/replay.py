"""3-D replay of run records in the browser (Meshcat through Pinocchio's MeshcatVisualizer).

The scene is built in-process: :class:`SceneRecorder` stands in for meshcat-python's ZMQ
window and keeps the scene tree as the Meshcat server would, so no server process is started
for an HTML export. :func:`replay_html` returns one self-contained HTML page (Meshcat's viewer
script inlined, the scene and its animation as embedded msgpack commands) that replays offline.
:func:`serve` serves such a page on 127.0.0.1 only (meshcat-python's own server would listen on
every interface).

Scene: one arm per run in its own colour, side by side along the joint axis (y) 0.35 m apart;
a translucent ghost arm on each following the desired trajectory q_d; each run's tip path as a
line. The animation is sampled at ``fps`` frames per second from the record (linear
interpolation) and lasts as long as the longest run; an incomplete run stops where its record
stops, and the page's legend says so.
"""

from __future__ import annotations

import base64
import html
import http.server
import json
import threading
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk
from pinocchio.visualize import MeshcatVisualizer

from .errors import InputError, ToolkitError
from .model import TIP_FRAME, RobotModel, bundled_urdf, load_model
from .record import RecordError, RunRecord

__all__ = ["SceneRecorder", "replay_html", "serve", "model_for_records", "RUN_COLOURS"]

RUN_COLOURS = {
    "smc": (0.12, 0.47, 0.71),
    "ftsmc": (0.17, 0.63, 0.17),
    "bsmc": (0.84, 0.15, 0.16),
    "bsmc_consistent": (0.58, 0.40, 0.74),
    "pd": (1.0, 0.5, 0.05),
}
_PALETTE = [(0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81)]
SPACING = 0.35  # m between arms along y (choice)


class SceneRecorder:
    """A meshcat window that records commands into a scene tree instead of sending them."""

    def __init__(self):
        self.tree = SceneTree()
        self.web_url = None

    def send(self, command):
        data = command.lower()
        packed = umsgpack.packb(data)
        path = [p for p in data.get("path", "").split("/") if p]
        kind = data["type"]
        if kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object, node.properties = packed, []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def commands(self) -> list[bytes]:
        """The scene as msgpack commands, in the order the Meshcat server replays them."""
        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def get_image(self):  # pragma: no cover - part of the window interface, unused offline
        raise ToolkitError("an offline scene has no image")


def model_for_records(records: dict[str, RunRecord]) -> RobotModel:
    """The model all records were run on (same URDF SHA-256), loaded with its geometry."""
    hashes = {name: rec.meta.get("plant", {}).get("urdf_sha256") for name, rec in records.items()}
    if len(set(hashes.values())) != 1 or None in hashes.values():
        raise RecordError(f"runs of different (or unknown) models cannot be replayed together: {hashes}")
    sha = next(iter(hashes.values()))
    candidates = [bundled_urdf()] + [Path(r.meta["plant"].get("urdf", "")) for r in records.values()]
    for path in candidates:
        if path.is_file():
            robot = load_model(path)
            if robot.urdf_sha256 == sha:
                return robot
    raise RecordError(f"the model of the runs (URDF sha256 {sha[:12]}...) was not found")


def _resample(t, x, times):
    return np.stack([np.interp(times, t, x[:, i]) for i in range(x.shape[1])], axis=1)


@dataclass(frozen=True)
class ReplayInfo:
    """duration [s]: of the animation; fps; runs: [{"name", "duration", "complete", "stop_reason",
    "colour"}]. The HTML size is reported by the caller (scorbot replay --json: size_bytes)."""

    duration: float
    fps: float
    runs: list


def _arm(vis, robot, node, colour):
    viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model, copy_models=True)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=node, visual_color=list(colour))
    return viz


def build_scene(records: dict[str, RunRecord], fps: float = 30.0, robot: RobotModel | None = None):
    """(SceneRecorder, ReplayInfo) for the runs. fps > 0 [1/s]."""
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"--fps must be positive, got {fps}")
    if not records:
        raise InputError("no run records to replay")
    robot = robot or model_for_records(records)
    rec0 = SceneRecorder()
    vis = meshcat.Visualizer(window=rec0)
    duration = max(float(r.t[-1] - r.t[0]) for r in records.values())
    n_frames = int(np.floor(duration * fps + 1e-9))
    frame_idx = np.arange(n_frames + 1, dtype=float)
    if frame_idx[-1] / fps < duration - 1e-12:
        frame_idx = np.append(frame_idx, duration * fps)  # last key exactly at the end of the longest run
    anim = Animation(default_framerate=fps)
    data = robot.model.createData()
    tip_id = robot.model.getFrameId(TIP_FRAME) if robot.model.existFrame(TIP_FRAME) else robot.model.nframes - 1
    runs = []
    for r, (name, rec) in enumerate(records.items()):
        colour = RUN_COLOURS.get(name, _PALETTE[r % len(_PALETTE)])
        node = f"runs/{name}"
        vis[node].set_transform(pin.SE3(np.eye(3), np.array([0.0, SPACING * r, 0.0])).homogeneous)
        arm = _arm(vis, robot, f"{node}/arm", (*colour, 1.0))
        ghost = _arm(vis, robot, f"{node}/ghost", (0.8, 0.8, 0.8, 0.3))
        t_end = float(rec.t[-1] - rec.t[0])
        times = np.minimum(frame_idx / fps, t_end)  # an incomplete run holds its last state
        q = _resample(rec.t - rec.t[0], rec.q, times)
        qd = _resample(rec.t - rec.t[0], rec.q_des, times)
        for f, (qf, qdf) in enumerate(zip(q, qd, strict=True)):
            with anim.at_frame(vis, frame_idx[f]) as frame:
                arm.viewer, ghost.viewer = frame, frame
                arm.display(qf)
                ghost.display(qdf)
        tips = []
        for qf in q[: np.searchsorted(times, t_end) + 1]:  # the run's own span (a stopped run holds)
            pin.framesForwardKinematics(robot.model, data, qf)
            tips.append(data.oMf[tip_id].translation.copy())
        arm.viewer, ghost.viewer = vis, vis
        arm.display(q[0])
        ghost.display(qd[0])
        vis[f"{node}/tip_path"].set_object(
            mg.Line(mg.PointsGeometry(np.array(tips).T), mg.LineBasicMaterial(color=_hex(colour), linewidth=2))
        )
        runs.append(
            {
                "name": name,
                "duration": t_end,
                "complete": rec.complete,
                "stop_reason": rec.meta.get("stop_reason"),
                "colour": _css(colour),
                "controller": rec.meta.get("controller", {}).get("name", name),
            }
        )
    vis.set_animation(anim, play=True, repetitions=1)
    vis["/Cameras/default"].set_transform(
        pin.SE3(np.eye(3), np.array([0.35, SPACING * (len(records) - 1) / 2, 0.45])).homogeneous
    )
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.9, 0.6, 1.5])  # world (0.9, -1.5, 0.6)
    return rec0, ReplayInfo(float(frame_idx[-1] / fps), float(fps), runs)


def _hex(c) -> int:
    return int(round(c[0] * 255)) << 16 | int(round(c[1] * 255)) << 8 | int(round(c[2] * 255))


def _css(c) -> str:
    return f"#{_hex(c):06x}"


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; font-family: sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#legend {{ position: absolute; left: 10px; top: 10px; background: rgba(255,255,255,0.85); padding: 8px 12px;
          border-radius: 6px; font-size: 13px; max-width: 40vw; }}
#legend .swatch {{ display: inline-block; width: 12px; height: 12px; margin-right: 6px; vertical-align: middle; }}
#legend .incomplete {{ color: #b00; font-weight: bold; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="legend"><b>{title}</b><br>{legend}<br>
<small>ghosts: desired trajectory q_d; lines: tip paths; Animations &gt; default in the controls:
play, pause, scrub the time. Duration {duration:.3f} s at {fps:g} frames/s.</small></div>
<script>{mainjs}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var REPLAY_COMMANDS = {commands};
for (const b64 of REPLAY_COMMANDS) {{
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  viewer.handle_command_bytearray(bytes);
}}
window.REPLAY_INFO = {info};
window.REPLAY_READY = true;
</script>
</body>
</html>
"""


def replay_html(
    records: dict[str, RunRecord], fps: float = 30.0, title: str = "Scorbot replay"
) -> tuple[str, ReplayInfo]:
    """A self-contained HTML page replaying the runs offline, and its :class:`ReplayInfo`."""
    scene, info = build_scene(records, fps)
    mainjs = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
    legend = "<br>".join(
        f'<span class="swatch" style="background:{r["colour"]}"></span>{html.escape(r["name"])} '
        f"({html.escape(r['controller'])}, {r['duration']:.3f} s)"
        + (
            ""
            if r["complete"]
            else f' <span class="incomplete">INCOMPLETE: {html.escape(str(r["stop_reason"]))}</span>'
        )
        for r in info.runs
    )
    commands = json.dumps([base64.b64encode(c).decode("ascii") for c in scene.commands()])
    info_json = json.dumps({"duration": info.duration, "fps": info.fps, "runs": info.runs})
    page = _PAGE.format(
        title=html.escape(title),
        legend=legend,
        mainjs=mainjs.replace("</script>", "<\\/script>"),
        commands=commands,
        info=info_json.replace("</", "<\\/"),
        duration=info.duration,
        fps=fps,
    )
    return page, info


def serve(page: str, port: int = 7000, tries: int = 20) -> http.server.ThreadingHTTPServer:
    """Serve ``page`` at http://127.0.0.1:<port>/ from a background thread; if the port is in use,
    the next ones (up to 65535) are tried, then any free port. ``port``: 1-65535, or 0 for any
    free port. Returns the running server (``.server_address``; stop it with ``.shutdown()``).

    Only requests whose Host header names this server by a loopback name and its port
    (``127.0.0.1:P``, ``localhost:P``, ``[::1]:P``) are answered; any other Host gets 421, no Host
    400 (a page on another site that rebinds its DNS name to 127.0.0.1 cannot read the replay).
    Only ``/`` (GET, HEAD) exists; other paths get 404.
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"--port must be an integer from 1 to 65535 (0: any free port), got {port!r}")
    body = page.encode("utf-8")

    class Handler(http.server.BaseHTTPRequestHandler):
        def _host_ok(self) -> int:
            host = self.headers.get_all("Host") or []
            if len(host) != 1:
                return 400
            actual = self.server.server_address[1]
            allowed = {f"{name}:{actual}" for name in ("127.0.0.1", "localhost", "[::1]")}
            if actual == 80:
                allowed |= {"127.0.0.1", "localhost", "[::1]"}
            return 200 if host[0].strip().lower() in allowed else 421

        def _answer(self, with_body: bool):
            status = self._host_ok()
            if status == 200 and self.path.split("?", 1)[0] not in ("/", "/index.html"):
                status = 404
            data = body if status == 200 else f"{status} {http.HTTPStatus(status).phrase}\n".encode()
            self.send_response(status)
            self.send_header("Content-Type", "text/html; charset=utf-8" if status == 200 else "text/plain")
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Cache-Control", "no-store")
            self.send_header("X-Content-Type-Options", "nosniff")
            self.send_header("Referrer-Policy", "no-referrer")
            self.end_headers()
            if with_body:
                self.wfile.write(data)

        def do_GET(self):  # noqa: N802 (http.server API)
            self._answer(True)

        def do_HEAD(self):  # noqa: N802 (http.server API)
            self._answer(False)

        def log_message(self, *args):
            pass

    candidates = [*range(port, min(port + tries, 65536)), 0] if port else [0]
    for p in candidates:
        try:
            server = http.server.ThreadingHTTPServer(("127.0.0.1", p), Handler)
            break
        except OSError:
            continue
    else:  # pragma: no cover
        raise ToolkitError("no free port on 127.0.0.1")
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server

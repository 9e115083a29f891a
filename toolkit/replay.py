"""3-D replay of run records in the browser (Meshcat through Pinocchio's MeshcatVisualizer).

The scene is built in-process: :class:`SceneRecorder` stands in for meshcat-python's ZMQ
window and keeps the scene tree as the Meshcat server would, so no server process is started
for an HTML export. :func:`replay_html` returns one self-contained HTML page (Meshcat's viewer
script inlined, the scene and its animation as embedded msgpack commands, no network access)
that replays offline. :func:`serve` serves such a page on 127.0.0.1 only (meshcat-python's own
server would listen on every interface).

Scene: one arm per run in its own colour, side by side along the joint axis (y) 0.35 m apart on
a floor plate with a 0.1 m grid; on each, a translucent ghost arm following the desired
trajectory q_d, a black segment from the tip to the desired tip (the tracking error, to scale),
and the run's tip path as a line. The camera looks at the arms from the front-left, above the
shoulders. The animation is sampled at ``fps`` frames per second from the record (linear
interpolation) and lasts as long as the longest run; an incomplete run stops where its record
stops, and the page's legend says so.

Page (see :mod:`toolkit._replay_page`): a play/pause button, a time slider and the speed under
the 3-D view; beside it, per joint, xi_i = e_i / rho_i of every run (or e_i [rad] with +-rho_i
when some run's funnel is unknown), with a cursor at the shown time and the values there.
"""

from __future__ import annotations

import base64
import html
import http.server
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

from ._replay_page import render_page
from .errors import InputError, ToolkitError
from .model import TIP_FRAME, RobotModel, bundled_urdf, load_model
from .plotting import colour_of
from .record import RecordError, RunRecord
from .summary import usable_rho

__all__ = ["SceneRecorder", "replay_html", "serve", "model_for_records", "run_colours"]

SPACING = 0.35  # m between arms along y (choice)
PLOT_BUCKETS = 500  # time buckets of the page's plot; each keeps the min and max of its samples
CAMERA_FOV = 40.0  # deg, vertical (Meshcat's default 75 makes the arms small)
XI_LIMIT = 2.0  # |xi| beyond this is drawn at the plot's edge (the barrier is at 1)
_FLOOR_COLOUR = 0xC8C2B4
_ERROR_COLOUR = 0x111111


def run_colours(names) -> dict:
    """{name: (r, g, b) in [0, 1]}: each run's colour from the plotting palette (:func:`colour_of`: in
    the order runs are first drawn in the process, so the same as the job's figures; no per-name cases)."""
    import matplotlib.colors as mcolors

    return {n: mcolors.to_rgb(colour_of(n)) for n in names}


class SceneRecorder:
    """A meshcat window that records commands into a scene tree instead of sending them.
    Animations are packed with single-precision floats (positions to ~0.1 µm; half the size)."""

    def __init__(self):
        self.tree = SceneTree()
        self.web_url = None

    def send(self, command):
        data = command.lower()
        kind = data["type"]
        packed = (
            umsgpack.packb(data, force_float_precision="single") if kind == "set_animation" else umsgpack.packb(data)
        )
        path = [p for p in data.get("path", "").split("/") if p]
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


def _locked(rec: RunRecord) -> dict:
    """The joints the record's scenario held fixed: {name: position [rad]} (``robot.lock``)."""
    lock = ((rec.meta.get("scenario") or {}).get("robot") or {}).get("lock") or {}
    try:
        return {str(k): float(v["value"]) for k, v in dict(lock).items()}
    except (TypeError, ValueError, KeyError) as exc:
        raise RecordError(f"the record's robot.lock is not {{joint: {{'value': position}}}}: {exc}") from None


def model_for_records(records: dict[str, RunRecord]) -> RobotModel:
    """The model all records were run on (same URDF SHA-256), loaded with its geometry."""
    hashes = {name: rec.meta.get("plant", {}).get("urdf_sha256") for name, rec in records.items()}
    if len(set(hashes.values())) != 1 or None in hashes.values():
        raise RecordError(f"runs of different (or unknown) models cannot be replayed together: {hashes}")
    sha = next(iter(hashes.values()))
    locks = {name: _locked(rec) for name, rec in records.items()}
    if len({tuple(sorted(v.items())) for v in locks.values()}) != 1:
        raise RecordError(f"runs with different locked joints cannot be replayed together: {locks}")
    lock = next(iter(locks.values()))
    candidates = [bundled_urdf()] + [Path(r.meta["plant"].get("urdf", "")) for r in records.values()]
    import hashlib

    for path in candidates:
        if path.is_file() and hashlib.sha256(path.read_bytes()).hexdigest() == sha:
            robot = load_model(path, lock=lock or None)
            if robot.urdf_sha256 == sha:
                return robot
    raise RecordError(f"the model of the runs (URDF sha256 {sha[:12]}...) was not found")


def _resample(t, x, times):
    return np.stack([np.interp(times, t, x[:, i]) for i in range(x.shape[1])], axis=1)


@dataclass(frozen=True)
class ReplayInfo:
    """duration [s]: of the animation; fps; runs: [{"name", "duration", "complete", "stop_reason",
    "colour", "controller", "variant" (its reading or form)}]; mode: "xi" (the plot shows e/rho) or
    "e" (e [rad], some run's funnel unknown); camera: {"position", "target"} [m] in the world frame
    and "fov" [deg] (vertical). The HTML size is reported by the caller (scorbot replay --json: size_bytes)."""

    duration: float
    fps: float
    runs: list
    mode: str = "xi"
    camera: dict | None = None


def _arm(vis, robot, node, colour):
    viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model, copy_models=True)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=node, visual_color=list(colour))
    return viz


def _segment(p, p_d):
    """(4x4 transform, x scale) that maps the unit box along x centred at 0 onto the segment p -> p_d [m]."""
    d = p_d - p
    length = float(np.linalg.norm(d))
    R = np.eye(3)
    if length > 1e-9:
        x = d / length
        axis = np.cross([1.0, 0.0, 0.0], x)
        s, c = np.linalg.norm(axis), x[0]
        if s > 1e-12:
            R = pin.AngleAxis(np.arctan2(s, c), axis / s).matrix()
        elif c < 0:
            R = np.diag([-1.0, -1.0, 1.0])
    return pin.SE3(R, (p + p_d) / 2).homogeneous, max(length, 1e-6)


def _drop_static_clips(anim: Animation) -> None:
    """Remove the clips whose every track holds one value (e.g. the base): their transform is set once."""
    for path in list(anim.clips):
        tracks = anim.clips[path].tracks.values()
        if all(np.ptp(np.asarray(tr.values, dtype=float), axis=0).max(initial=0.0) < 1e-12 for tr in tracks):
            del anim.clips[path]


def _floor(vis, n_runs: int, reach: float) -> None:
    """A floor plate under the arms with a 0.1 m grid, and Meshcat's own far grid and axes hidden."""
    x0, x1 = -0.3, reach + 0.25
    y0, y1 = -0.25, SPACING * (n_runs - 1) + 0.3
    vis["floor/plate"].set_object(mg.Box([x1 - x0, y1 - y0, 0.01]), mg.MeshLambertMaterial(color=_FLOOR_COLOUR))
    vis["floor/plate"].set_transform(pin.SE3(np.eye(3), np.array([(x0 + x1) / 2, (y0 + y1) / 2, -0.0051])).homogeneous)
    segs = []
    for x in np.arange(np.ceil(x0 * 10) / 10, x1 + 1e-9, 0.1):
        segs += [[x, y0, 0.0], [x, y1, 0.0]]
    for y in np.arange(np.ceil(y0 * 10) / 10, y1 + 1e-9, 0.1):
        segs += [[x0, y, 0.0], [x1, y, 0.0]]
    vis["floor/grid"].set_object(
        mg.LineSegments(mg.PointsGeometry(np.array(segs).T), mg.LineBasicMaterial(color=0x8F887A))
    )
    vis["/Grid"].set_property("visible", False)
    vis["/Background"].set_property("top_color", [0.97, 0.97, 0.98])
    vis["/Background"].set_property("bottom_color", [0.78, 0.80, 0.84])
    vis["/Axes"].set_property("visible", False)


def _plot_data(records: dict[str, RunRecord], duration: float, fps: float, colours: dict) -> dict:
    """What the page's plot draws: per run a min/max envelope over PLOT_BUCKETS time buckets of
    xi = e/rho (mode "xi", when every run's rho is known) or of e [rad] (mode "e"), the value at
    every animation frame (for the cursor), and in mode "e" the +-rho band of the runs that have one."""
    checked = {name: usable_rho(rec) for name, rec in records.items()}  # rho finite and > 0, or why not
    rhos = {name: rho for name, (rho, _) in checked.items()}
    unusable = {name: why for name, (_, why) in checked.items() if why is not None}
    mode = "xi" if all(r is not None for r in rhos.values()) else "e"
    edges = np.linspace(0.0, duration, PLOT_BUCKETS + 1)
    runs, peak = [], np.zeros(records[next(iter(records))].q.shape[1])
    for name, rec in records.items():
        t = rec.t - rec.t[0]
        e = rec.q - rec.q_des
        y = e / rhos[name] if mode == "xi" else e
        idx = np.searchsorted(t, edges[:-1])
        keep = np.unique(idx[idx < len(t)])
        lo = np.minimum.reduceat(y, keep, axis=0)
        hi = np.maximum.reduceat(y, keep, axis=0)
        tb = np.minimum(t[keep] + 0.5 * duration / PLOT_BUCKETS, t[-1])
        frames = _resample(t, y, np.arange(0.0, t[-1] + 0.5 / fps, 1.0 / fps)[: int(np.floor(t[-1] * fps + 1e-9)) + 1])
        peak = np.maximum(peak, np.abs(y).max(axis=0))
        run = {
            "name": name,
            "label": html.escape(name),
            "colour": _css(colours[name]),
            "duration": float(t[-1]),
            "band": {"t": _r(tb), "lo": _r(lo.T), "hi": _r(hi.T)},
            "frames": _r(frames),
        }
        if mode == "e" and rhos[name] is not None:
            run["rho_band"] = {"t": _r(t[keep]), "v": _r(rhos[name][keep].T)}
        runs.append(run)
    joints = [f"joint {i + 1}" for i in range(len(peak))]
    if mode == "xi":
        lim = [XI_LIMIT if p > 1.2 else 1.2 for p in peak]
        ylabel = [f"ξ{i + 1} = e{i + 1}/ρ{i + 1} [-] (dashed: the barrier ±1)" for i in range(len(peak))]
        head = [f"ξ{i + 1} [-]" for i in range(len(peak))]
    else:
        lim = [float(1.05 * max(p, 1e-6)) for p in peak]
        ylabel = [f"e{i + 1} = q{i + 1} − q_d{i + 1} [rad] (dashed: ±ρ{i + 1})" for i in range(len(peak))]
        head = [f"e{i + 1} [rad]" for i in range(len(peak))]
    return {
        "mode": mode,
        "joints": joints,
        "ylim": lim,
        "ylabel": ylabel,
        "readout_head": head,
        "runs": runs,
        "unusable": unusable,
    }


def _r(a):
    """Nested lists of floats at 4 significant digits (the page's JSON)."""
    return np.vectorize(lambda v: float(f"{v:.4g}"), otypes=[float])(np.asarray(a, dtype=float)).tolist()


def build_scene(records: dict[str, RunRecord], fps: float = 30.0, robot: RobotModel | None = None):
    """(SceneRecorder, ReplayInfo, colours) for the runs. fps > 0 [1/s]."""
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"--fps must be positive, got {fps}")
    if not records:
        raise InputError("no run records to replay")
    robot = robot or model_for_records(records)
    colours = run_colours(records)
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

    def tip(q):
        pin.framesForwardKinematics(robot.model, data, q)
        return data.oMf[tip_id].translation.copy()

    runs, reach, top = [], 0.0, 0.0
    for r, (name, rec) in enumerate(records.items()):
        colour = colours[name]
        node = f"runs/{name}"
        vis[node].set_transform(pin.SE3(np.eye(3), np.array([0.0, SPACING * r, 0.0])).homogeneous)
        arm = _arm(vis, robot, f"{node}/arm", (*colour, 1.0))
        ghost = _arm(vis, robot, f"{node}/ghost", (0.45, 0.45, 0.5, 0.35))
        vis[f"{node}/error"].set_object(mg.Box([1.0, 0.006, 0.006]), mg.MeshLambertMaterial(color=_ERROR_COLOUR))
        vis[f"{node}/tip_d"].set_object(mg.Sphere(0.009), mg.MeshLambertMaterial(color=0xFFFFFF))
        t_end = float(rec.t[-1] - rec.t[0])
        times = np.minimum(frame_idx / fps, t_end)  # an incomplete run holds its last state
        q = _resample(rec.t - rec.t[0], rec.q, times)
        qd = _resample(rec.t - rec.t[0], rec.q_des, times)
        tips = np.array([tip(qf) for qf in q])
        tips_d = np.array([tip(qf) for qf in qd])
        for f, (qf, qdf) in enumerate(zip(q, qd, strict=True)):
            with anim.at_frame(vis, frame_idx[f]) as frame:
                arm.viewer, ghost.viewer = frame, frame
                arm.display(qf)
                ghost.display(qdf)
                M, length = _segment(tips[f], tips_d[f])
                frame[f"{node}/error"].set_transform(M)
                frame[f"{node}/error"].set_property("scale", "vector3", [length, 1.0, 1.0])
                frame[f"{node}/tip_d"].set_transform(pin.SE3(np.eye(3), tips_d[f]).homogeneous)
        arm.viewer, ghost.viewer = vis, vis
        arm.display(q[0])
        ghost.display(qd[0])
        M, length = _segment(tips[0], tips_d[0])
        vis[f"{node}/error"].set_transform(M)
        vis[f"{node}/error"].set_property("scale", [length, 1.0, 1.0])
        vis[f"{node}/tip_d"].set_transform(pin.SE3(np.eye(3), tips_d[0]).homogeneous)
        own = tips[: np.searchsorted(times, t_end) + 1]  # the run's own span (a stopped run holds)
        vis[f"{node}/tip_path"].set_object(
            mg.Line(mg.PointsGeometry(own.T), mg.LineBasicMaterial(color=_hex(colour), linewidth=2))
        )
        reach = max(reach, float(np.abs(tips[:, 0]).max()))
        top = max(top, float(tips[:, 2].max()))
        runs.append(
            {
                "name": name,
                "duration": t_end,
                "complete": rec.complete,
                "stop_reason": rec.meta.get("stop_reason"),
                "colour": _css(colour),
                "controller": rec.meta.get("controller", {}).get("name", name),
                "variant": str(
                    rec.meta.get("controller", {}).get("reading") or rec.meta.get("controller", {}).get("form") or ""
                ),
            }
        )
    _drop_static_clips(anim)
    vis.set_animation(anim, play=True, repetitions=1)  # played so that seeking applies; the page pauses it
    _floor(vis, len(records), reach)
    # camera: looking at the middle of the arms from the front-left and above (world offset below)
    # camera (set by the page): looking at the middle of the arms from the front-left, above them
    centre = np.array([0.5 * reach, SPACING * (len(records) - 1) / 2, 0.8 * top])
    width = max(reach, SPACING * (len(records) - 1) + 0.4)
    eye = centre + np.array([0.7, -1.4, 0.65]) * 1.3 * width
    camera = {"target": centre.tolist(), "position": eye.tolist(), "fov": CAMERA_FOV}
    info = ReplayInfo(float(frame_idx[-1] / fps), float(fps), runs, camera=camera)
    return rec0, info, colours


def _hex(c) -> int:
    return int(round(c[0] * 255)) << 16 | int(round(c[1] * 255)) << 8 | int(round(c[2] * 255))


def _css(c) -> str:
    return f"#{_hex(c):06x}"


def replay_html(
    records: dict[str, RunRecord], fps: float = 30.0, title: str = "Scorbot replay"
) -> tuple[str, ReplayInfo]:
    """A self-contained HTML page replaying the runs offline, and its :class:`ReplayInfo`."""
    scene, info, colours = build_scene(records, fps)
    plot = _plot_data(records, info.duration, fps, colours)
    info = ReplayInfo(info.duration, info.fps, info.runs, plot["mode"], info.camera)
    mainjs = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
    legend = "".join(
        f'<span class="run"><span class="swatch" style="background:{r["colour"]}"></span>'
        f"{html.escape(r['name'])} ({html.escape(' '.join(x for x in (r['controller'], r['variant']) if x))}, "
        f"{r['duration']:.3f} s)"
        + (
            ""
            if r["complete"]
            else f' <span class="incomplete">INCOMPLETE: {html.escape(str(r["stop_reason"]))}</span>'
        )
        + "</span>"
        for r in info.runs
    )
    unusable = plot.pop("unusable")
    unknown = [
        r["name"] for r in plot["runs"] if plot["mode"] == "e" and "rho_band" not in r and r["name"] not in unusable
    ]
    notes = (
        "Arms left to right in the legend's order (front to back). Grey ghosts: the desired trajectory "
        "q<sub>d</sub>; black segment: from the tip to the desired tip (white ball), to scale; lines: tip paths. "
        f"Floor grid 0.1 m. Duration {info.duration:.3f} s at {fps:g} frames/s. "
        + (
            f"|ξ| beyond {XI_LIMIT:g} is drawn at the plot's edge (the readout gives the value). "
            if plot["mode"] == "xi"
            else ""
        )
        + f"Plot: min and max of each 1/{PLOT_BUCKETS} of the time; click it to jump there; drag the 3-D view "
        "to turn it, scroll to zoom."
        + (f" No funnel is known for {html.escape(', '.join(unknown))}: the plot shows e, not e/ρ." if unknown else "")
        + "".join(
            f" The funnel of {html.escape(n)} is unusable ({html.escape(w)}): e is shown." for n, w in unusable.items()
        )
    )
    data = {"duration": info.duration, "fps": info.fps, "camera": info.camera, **plot}
    for run, r in zip(data["runs"], info.runs, strict=True):
        run.update({k: r[k] for k in ("complete", "stop_reason", "controller")})
    commands = [base64.b64encode(c).decode("ascii") for c in scene.commands()]
    page = render_page(html.escape(title), legend, notes, mainjs, commands, data)
    return page, info


_CLIENT_GONE = (BrokenPipeError, ConnectionResetError, ConnectionAbortedError, TimeoutError)


class _Server(http.server.ThreadingHTTPServer):
    """The replay's server: a client that disconnects is ignored; any other error in a request is
    one line on stderr (socketserver would print a traceback per request)."""

    def handle_error(self, request, client_address):
        import sys

        exc = sys.exc_info()[1]
        if isinstance(exc, _CLIENT_GONE):
            return
        sys.stderr.write(f"scorbot replay: a request from {client_address[0]} failed: {' '.join(str(exc).split())}\n")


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

        def handle(self):  # a client closing early (aborted load, closed tab) is not an error
            try:
                super().handle()
            except _CLIENT_GONE:
                self.close_connection = True

    candidates = [*range(port, min(port + tries, 65536)), 0] if port else [0]
    for p in candidates:
        try:
            server = _Server(("127.0.0.1", p), Handler)
            break
        except OSError:
            continue
    else:  # pragma: no cover
        raise ToolkitError("no free port on 127.0.0.1")
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server

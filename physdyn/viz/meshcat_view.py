"""MeshCat viewer: the body, the scene and the contact forces, as one HTML file.

The scene is built with meshcat-python's own objects (``meshcat.Visualizer``,
``meshcat.geometry``, ``meshcat.animation.Animation``), but the visualizer is
attached to an in-process :class:`OfflineWindow` instead of meshcat's ZMQ
server: building and exporting a viewer starts no subprocess and opens no
socket. ``vis.static_html()`` then returns one self-contained HTML page (the
meshcat JavaScript bundle inlined, every command embedded as base64 msgpack and
replayed synchronously, in order, when the page loads). :func:`serve` replays
the same commands into a real meshcat server for a live view.

Display conventions:

* physdyn's world is y up (metres); meshcat displays z up. Everything is drawn
  under the node ``/meshcat/physdyn`` whose fixed transform is a +90 degree
  rotation about x (world (x, y, z) -> display (x, -z, y)), so all geometry and
  animation tracks below it are in physdyn's world coordinates.
* Node tree (below ``/meshcat/physdyn``): ``scene`` (the scene mesh),
  ``floor_grid`` (grid lines on the lowest floor), ``body/<segment>`` (one node
  per SMPL link, animated with the joint's world placement; children ``capsule``
  = cylinder + two spheres along the segment, or ``box``), ``<overlay>/<segment>``
  for extra bodies (``reference``, ``gt``: other colours, transparent),
  ``forces/<foot point>`` (arrow: ``shaft`` cylinder + ``head`` cone, length
  ``force_scale`` metres per newton, hidden below ``min_force``),
  ``residual/root`` (the root residual force at the pelvis, the same arrow),
  ``contacts/<foot point>`` (a small sphere shown while the contact label is
  >= 0.5) and ``trajectory/<name>`` (root path as a line).
* Long sequences are subsampled to at most ``max_fps`` displayed frames per
  second (default 30): every ``ceil(fps / max_fps)``-th frame, plus the last
  one; the animation clip plays at ``fps / stride`` so its duration is the
  motion's. Track values are packed as float32 to keep the file small (about
  80 kB per second of motion per body at 30 fps, plus the 0.85 MB bundle).
"""

from __future__ import annotations

import base64
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from physdyn.errors import InputError, check_shape, describe_value

if TYPE_CHECKING:
    import meshcat

    from physdyn.body import Humanoid

__all__ = [
    "FOOT_POINTS",
    "LiveViewer",
    "OfflineWindow",
    "Overlay",
    "build_viewer",
    "display_frames",
    "export_html",
    "result_arrays",
    "result_scene",
    "serve",
    "view_result",
]

#: Foot contact points, in the order of ``contact_forces`` / ``contact_labels``.
FOOT_POINTS = ("left_heel", "left_toe", "right_heel", "right_toe")

ROOT = "physdyn"
#: world (y up) -> meshcat display (z up): +90 degrees about x.
Y_UP_TO_Z_UP = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

BODY_COLOR = 0xE8823A
REFERENCE_COLOR = 0x3A7BD5
GT_COLOR = 0x2CA02C
SCENE_COLOR = 0xB4B4B4
GRID_COLOR = 0x7A7A7A
FORCE_COLORS = (0xD62728, 0xD62728, 0x7B3FB5, 0x7B3FB5)
CONTACT_COLOR = 0xFFD400
RESIDUAL_COLOR = 0xE41A9B


@dataclass
class Overlay:
    """An extra body drawn beside the main one (reference motion, ground truth).

    Attributes:
        name: Node name (``reference``, ``gt``, ...): letters, digits, ``_``, ``-``.
        q: (T2, 99) configurations (Pinocchio layout).
        color: 0xRRGGBB.
        opacity: In (0, 1]; below 1 the body is transparent.
        fps: Frame rate of ``q`` [Hz]; ``None`` = the main motion's.
        body: Body to draw it with; ``None`` = the main body.
        label: Text for the legend (default: ``name``).
    """

    name: str
    q: np.ndarray
    color: int = REFERENCE_COLOR
    opacity: float = 0.35
    fps: float | None = None
    body: Humanoid | None = None
    label: str | None = None


def _import_meshcat() -> Any:
    """``import meshcat`` without its pyzmq DeprecationWarning (zmq.eventloop.ioloop)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.visualizer
    return meshcat


# ------------------------------------------------------------------ offline window
class OfflineWindow:
    """Stand-in for ``meshcat.visualizer.ViewerWindow`` that needs no server.

    ``meshcat.Visualizer(window=OfflineWindow())`` sends its commands here; they
    are kept (objects for :meth:`replay`, msgpack bytes for the HTML) and
    :meth:`get_scene` (what ``Visualizer.static_html`` calls) renders them into
    one self-contained HTML page.

    Args:
        title: Page title.
        legend: HTML snippet shown top-left over the viewer (or ``None``).
        manifest: JSON-serialisable description embedded as
            ``<script type="application/json" id="physdyn-manifest">``.
    """

    def __init__(
        self, title: str = "physdyn viewer", legend: str | None = None, manifest: Any = None
    ) -> None:
        self.title = title
        self.legend = legend
        self.manifest = manifest
        self.commands: list[Any] = []
        self.packed: list[bytes] = []
        self.web_url = None
        self.server_proc = None

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        import umsgpack

        self.commands.append(command)
        self.packed.append(umsgpack.packb(command.lower(), force_float_precision="single"))

    def replay(self, window: Any) -> None:
        """Send every recorded command, in order, to another (live) window."""
        for cmd in self.commands:
            window.send(cmd)

    def get_scene(self) -> str:
        """The self-contained HTML page of the recorded scene."""
        meshcat = _import_meshcat()

        bundle_path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
        bundle = bundle_path.read_text(encoding="utf-8")
        if "</script" in bundle.lower():  # pragma: no cover - guards the inlining
            raise RuntimeError(f"{bundle_path} contains '</script' and cannot be inlined")
        cmds = ",\n".join('"' + base64.b64encode(p).decode("ascii") + '"' for p in self.packed)
        manifest = json.dumps(self.manifest, separators=(",", ":")).replace("</", "<\\/")
        legend = f'<div id="physdyn-legend">{self.legend}</div>' if self.legend else ""
        return _HTML.format(
            title=_escape(self.title),
            bundle=bundle,
            manifest=manifest,
            commands=cmds,
            legend=legend,
        )

    def close(self) -> None:
        """Nothing to release (no server)."""


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


_HTML = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#physdyn-legend {{ position: fixed; left: 8px; top: 8px; padding: 6px 10px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px;
  font: 13px/1.45 sans-serif; color: #222; pointer-events: none; }}
#physdyn-legend .sw {{ display: inline-block; width: 11px; height: 11px;
  margin-right: 5px; vertical-align: -1px; border-radius: 2px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{legend}
<script>
{bundle}
</script>
<script type="application/json" id="physdyn-manifest">{manifest}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  function bytes(b64) {{
    var s = atob(b64), out = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }}
  var done = 0;
  for (var k = 0; k < commands.length; k++) {{
    try {{ viewer.handle_command_bytearray(bytes(commands[k])); done++; }}
    catch (e) {{ console.error("physdyn: command " + k + " failed", e); }}
  }}
  document.body.setAttribute("data-physdyn-commands", String(done) + "/" + commands.length);
}})();
</script>
</body>
</html>
"""


# ------------------------------------------------------------------------ helpers
def _on_top_mesh(geometry: Any, material: Any) -> Any:
    """A meshcat Mesh drawn after everything else without depth test (force arrows).

    Forces act upward at the soles, so their arrows run inside the legs; drawn
    on top they stay visible.
    """
    import meshcat.geometry as g

    class OnTopMesh(g.Mesh):
        def lower(self) -> dict[str, Any]:
            data = super().lower()
            data["object"]["renderOrder"] = 10
            return data

    material.properties.update(depthTest=False, depthWrite=False, transparent=True)
    return OnTopMesh(geometry, material)


def _check_q(q: Any, body: Humanoid, field: str, source: str) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    if q.ndim == 1:
        q = q[None]
    q = check_shape(q, (None, body.model.nq), field, source)
    if q.shape[0] < 1:
        raise InputError(source, field, f"at least one frame (T, {body.model.nq})", "0 frames")
    return q


def _positive_fps(fps: Any, source: str) -> float:
    try:
        f = float(np.asarray(fps).reshape(()))
    except (TypeError, ValueError) as exc:
        raise InputError(source, "fps", "a positive frame rate [Hz]", repr(fps)) from exc
    if not math.isfinite(f) or f <= 0:
        raise InputError(source, "fps", "a positive frame rate [Hz]", f"{f}")
    return f


def display_frames(T: int, fps: float, max_fps: float = 30.0) -> tuple[np.ndarray, float]:
    """Frames shown by the viewer and the clip's frame rate.

    Args:
        T: Number of frames of the motion.
        fps: Its frame rate [Hz].
        max_fps: Highest display rate [Hz].

    Returns:
        ``(frames, clip_fps)``: (K,) int indices (every ``stride``-th frame plus
        the last) and ``fps / stride`` [Hz].
    """
    stride = max(1, math.ceil(fps / max_fps - 1e-9))
    frames = np.arange(0, T, stride)
    if frames[-1] != T - 1:
        frames = np.append(frames, T - 1)
    return frames, fps / stride


def _placements(body: Humanoid, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World placements of the 24 SMPL joints and the 4 foot points.

    Args:
        body: The body.
        q: (K, 99) configurations.

    Returns:
        ``(T_joint, feet)``: (K, 24, 4, 4) homogeneous joint frames in world [m]
        and (K, 4, 3) foot point positions [m] (order :data:`FOOT_POINTS`).
    """
    import pinocchio as pin

    from physdyn.skeleton import JOINT_NAMES

    model = body.model
    data = model.createData()
    jids = [model.getJointId(n) for n in JOINT_NAMES]
    fids = [model.getFrameId(n) for n in FOOT_POINTS]
    K = q.shape[0]
    out = np.zeros((K, len(jids), 4, 4))
    feet = np.zeros((K, len(fids), 3))
    for k in range(K):
        pin.forwardKinematics(model, data, q[k])
        for j, jid in enumerate(jids):
            out[k, j] = data.oMi[jid].homogeneous
        for j, fid in enumerate(fids):
            feet[k, j] = pin.updateFramePlacement(model, data, fid).translation
    return out, feet


def _quat_xyzw(R: np.ndarray) -> np.ndarray:
    """(K, 3, 3) rotations -> (K, 4) quaternions xyzw, sign-continuous along K."""
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_matrix(R).as_quat()
    for k in range(1, len(quat)):
        if np.dot(quat[k], quat[k - 1]) < 0:
            quat[k] = -quat[k]
    return quat


def _y_to(d: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) taking the +y axis onto the unit vector ``d`` (3,)."""
    y = np.array([0.0, 1.0, 0.0])
    c = float(np.dot(y, d))
    if c < -1 + 1e-9:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(y, d)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _tf(R: np.ndarray | None = None, p: Any = None) -> np.ndarray:
    M = np.eye(4)
    if R is not None:
        M[:3, :3] = R
    if p is not None:
        M[:3, 3] = p
    return M


def _track(name: str, jstype: str, frames: Sequence[float], values: np.ndarray) -> Any:
    from meshcat.animation import AnimationTrack

    vals = np.round(np.asarray(values, dtype=np.float64), 5)
    out: list[Any] = (
        [bool(v) for v in vals]
        if jstype == "boolean"
        else [[float(x) for x in row] for row in vals.reshape(len(frames), -1)]
    )
    return AnimationTrack(name, jstype, [float(f) for f in frames], out)


def _animate(node: Any, anim: Any, clip_fps: float, tracks: list[Any]) -> None:
    """Add a clip of ``tracks`` for ``node`` and set the node to their first values.

    meshcat applies a clip only while it plays, so without the static values
    the page would open with the un-animated state.
    """
    from meshcat.animation import AnimationClip

    clip = AnimationClip(fps=clip_fps)
    for t in tracks:
        clip.tracks[t.name] = t
        node.set_property(t.name, t.values[0])
    anim.clips[node.path] = clip


def _pose_tracks(frames: Sequence[float], M: np.ndarray) -> list[Any]:
    """Position + quaternion tracks from (K, 4, 4) transforms."""
    return [
        _track("position", "vector3", frames, M[:, :3, 3]),
        _track("quaternion", "quaternion", frames, _quat_xyzw(M[:, :3, :3])),
    ]


def _scene_mesh(scene: Any) -> Any:
    """A trimesh.Trimesh from a Scene (``.mesh``), a Trimesh or None."""
    if scene is None:
        return None
    mesh = getattr(scene, "mesh", scene)
    if callable(mesh) and not hasattr(mesh, "vertices"):
        mesh = mesh()
    if not (hasattr(mesh, "vertices") and hasattr(mesh, "faces")):
        raise InputError(
            "scene", "mesh", "a physdyn Scene, a trimesh.Trimesh or None", type(scene).__name__
        )
    return mesh


def _floor_height(scene: Any, mesh: Any) -> float:
    floors = getattr(scene, "floors", None)
    if floors:
        return float(min(f.height for f in floors))
    if mesh is not None:
        return float(np.asarray(mesh.vertices)[:, 1].min())
    return 0.0


def _grid_lines(lo: np.ndarray, hi: np.ndarray, y: float, step: float) -> np.ndarray:
    """(3, 2N) endpoints of grid lines on the plane y covering [lo, hi] in (x, z)."""
    xs = np.arange(math.floor(lo[0] / step), math.ceil(hi[0] / step) + 1) * step
    zs = np.arange(math.floor(lo[1] / step), math.ceil(hi[1] / step) + 1) * step
    pts = []
    for x in xs:
        pts += [[x, y, zs[0]], [x, y, zs[-1]]]
    for z in zs:
        pts += [[xs[0], y, z], [xs[-1], y, z]]
    return np.asarray(pts, dtype=np.float32).T


def _draw_body(
    vis: Any,
    body: Humanoid,
    name: str,
    color: int,
    opacity: float,
) -> list[str]:
    """Static geometry of one body under ``name/<segment>``; returns the node paths."""
    import meshcat.geometry as g

    mat = g.MeshPhongMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)
    if opacity < 1.0:
        mat.properties["depthWrite"] = False
    paths = []
    for seg in body.segments:
        node = vis[name][seg.name]
        paths.append(f"{name}/{seg.name}")
        if seg.shape == "box":
            node["box"].set_object(g.Box([float(s) for s in seg.size]), mat)
            node["box"].set_transform(_tf(p=seg.center))
            continue
        p0, p1 = np.asarray(seg.p0, float), np.asarray(seg.p1, float)
        axis = p1 - p0
        length = float(np.linalg.norm(axis))
        r = float(seg.radius)
        cap = node["capsule"]
        if length > 1e-6:
            cap["cylinder"].set_object(g.Cylinder(length, r), mat)
            cap["cylinder"].set_transform(_tf(_y_to(axis / length), 0.5 * (p0 + p1)))
        cap["end0"].set_object(g.Sphere(r), mat)
        cap["end0"].set_transform(_tf(p=p0))
        cap["end1"].set_object(g.Sphere(r), mat)
        cap["end1"].set_transform(_tf(p=p1))
    return paths


def _animate_body(
    vis: Any,
    anim: Any,
    name: str,
    body: Humanoid,
    M: np.ndarray,
    clip_fps: float,
    frames: Sequence[float],
) -> None:
    """Tracks of ``name/<segment>`` from (K, 24, 4, 4) joint placements at key ``frames``."""
    for seg in body.segments:
        node = vis[name][seg.name]
        _animate(node, anim, clip_fps, _pose_tracks(frames, M[:, seg.joint]))


def _draw_arrow(
    node: Any,
    anim: Any,
    clip_fps: float,
    kf: list[float],
    origins: np.ndarray,
    forces: np.ndarray,
    color: int,
    force_scale: float,
    min_force: float,
) -> None:
    """An animated force arrow under ``node``: ``shaft`` cylinder and ``head`` cone.

    Args:
        node: The meshcat node of the arrow.
        anim: The animation the tracks go into.
        clip_fps: Frame rate of the clip [Hz]; ``kf`` the key times in its frames.
        kf: (K,) key times.
        origins: (K, 3) where the force acts, world [m].
        forces: (K, 3) the force, world [N]; its arrow is ``force_scale`` m/N long and
            hidden below ``min_force`` N.
        color: Arrow colour (0xRRGGBB).
        force_scale: Arrow length per force [m/N].
        min_force: Smallest force drawn [N].
    """
    import meshcat.geometry as g

    shaft_r, head_len, head_r = 0.015, 0.06, 0.035
    mat = g.MeshPhongMaterial(color=color)
    node["shaft"].set_object(_on_top_mesh(g.Cylinder(1.0, shaft_r), mat))
    node["head"].set_object(
        _on_top_mesh(g.Cylinder(head_len, radiusTop=0.0, radiusBottom=head_r), mat)
    )
    K = len(kf)
    mag = np.linalg.norm(forces, axis=1)
    shaft = np.maximum(mag * force_scale - head_len, 1e-4)
    R = np.stack(
        [_y_to(f / n) if n > 1e-9 else np.eye(3) for f, n in zip(forces, mag, strict=True)]
    )
    A = np.tile(np.eye(4), (K, 1, 1))
    A[:, :3, :3] = R
    A[:, :3, 3] = origins
    _animate(
        node,
        anim,
        clip_fps,
        [*_pose_tracks(kf, A), _track("visible", "boolean", kf, mag >= min_force)],
    )
    zeros = np.zeros(K)
    _animate(
        node["shaft"],
        anim,
        clip_fps,
        [
            _track("position", "vector3", kf, np.stack([zeros, shaft / 2, zeros], 1)),
            _track("scale", "vector3", kf, np.stack([zeros + 1, shaft, zeros + 1], 1)),
        ],
    )
    _animate(
        node["head"],
        anim,
        clip_fps,
        [_track("position", "vector3", kf, np.stack([zeros, shaft + head_len / 2, zeros], 1))],
    )


def _legend(entries: list[tuple[int | None, str]]) -> str:
    rows = []
    for color, text in entries:
        sw = (
            f'<span class="sw" style="background:#{color:06x}"></span>' if color is not None else ""
        )
        rows.append(f"{sw}{_escape(text)}")
    return "<br>".join(rows)


# -------------------------------------------------------------------------- build
def build_viewer(
    q: np.ndarray,
    fps: float,
    body: Humanoid,
    scene: Any = None,
    *,
    contact_forces: np.ndarray | None = None,
    contact_labels: np.ndarray | None = None,
    root_force: np.ndarray | None = None,
    overlays: Sequence[Overlay] = (),
    force_scale: float = 0.001,
    min_force: float = 1.0,
    max_fps: float = 30.0,
    show_trajectory: bool = True,
    play: bool = False,
    window: Any = None,
    title: str = "physdyn viewer",
) -> meshcat.Visualizer:
    """Build the animated MeshCat scene of a motion.

    Args:
        q: (T, 99) configurations of the main body (Pinocchio layout, world y up [m]).
        fps: Frame rate of ``q`` [Hz].
        body: The :class:`~physdyn.body.Humanoid` that ``q`` configures.
        scene: A :class:`~physdyn.scene.Scene` (its ``.mesh``), a ``trimesh.Trimesh``
            in world coordinates, or ``None`` (a floor grid at y = 0).
        contact_forces: (T, 4, 3) ground reaction force at each foot point [N],
            world frame, order :data:`FOOT_POINTS`; drawn as arrows.
        contact_labels: (T, 4) contact probability in [0, 1]; a yellow dot marks
            each foot point while its label is >= 0.5.
        root_force: (T, 3) root residual force [N], world frame (the base-frame
            ``tau[:, :3]`` rotated by the root orientation); drawn as an arrow at the
            pelvis, at the scale of the contact forces.
        overlays: Extra bodies (reference, ground truth), see :class:`Overlay`.
        force_scale: Arrow length per force [m/N] (default 1 mm per N).
        min_force: Arrows of forces below this norm [N] are hidden.
        max_fps: Highest displayed frame rate [Hz] (frames are subsampled).
        show_trajectory: Draw the root (pelvis) path of each body as a line.
        play: Start the animation when the page opens.
        window: Where commands go: an :class:`OfflineWindow` (default, no server)
            or a live ``meshcat.visualizer.ViewerWindow``.
        title: Page title of the exported HTML.

    Returns:
        The ``meshcat.Visualizer`` (``vis.static_html()`` gives the page when the
        window is an :class:`OfflineWindow`).

    Raises:
        InputError: On arrays of the wrong shape, NaN, or a non-positive fps.
    """
    meshcat = _import_meshcat()
    import meshcat.geometry as g
    from meshcat.animation import Animation

    q = _check_q(q, body, "q", "view")
    fps = _positive_fps(fps, "view")
    T = q.shape[0]
    if contact_forces is not None:
        contact_forces = check_shape(contact_forces, (T, 4, 3), "contact_forces", "view")
    if contact_labels is not None:
        contact_labels = check_shape(contact_labels, (T, 4), "contact_labels", "view")
    if root_force is not None:
        root_force = check_shape(root_force, (T, 3), "root_force", "view")
    if not (force_scale > 0 and math.isfinite(force_scale)):
        raise InputError(
            "view", "force_scale", "a positive length per force [m/N]", f"{force_scale}"
        )
    if not (max_fps > 0):
        raise InputError("view", "max_fps", "a positive frame rate [Hz]", f"{max_fps}")

    if window is None:
        window = OfflineWindow(title=title)
    vis = meshcat.Visualizer(window=window)
    frames, clip_fps = display_frames(T, fps, max_fps)
    K = len(frames)
    anim = Animation(default_framerate=clip_fps)
    root = vis[ROOT]
    root.set_transform(Y_UP_TO_Z_UP)
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)

    M, feet = _placements(body, q[frames])
    pelvis_all = q[:, :3]

    # ---- scene
    mesh = _scene_mesh(scene)
    floor_y = _floor_height(scene, mesh)
    pts = [pelvis_all]
    for ov in overlays:
        pts.append(np.asarray(ov.q, float)[:, :3])
    allp = np.vstack(pts)
    step = 0.5  # grid spacing [m]; the floor quad and grid are snapped to it
    lo = np.floor((allp[:, [0, 2]].min(axis=0) - 3.0) / step) * step
    hi = np.ceil((allp[:, [0, 2]].max(axis=0) + 3.0) / step) * step
    if mesh is not None:
        root["scene"].set_object(
            g.TriangularMeshGeometry(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
            g.MeshPhongMaterial(color=SCENE_COLOR, reflectivity=0.2),
        )
    else:
        quad = np.array(
            [[lo[0], floor_y, lo[1]], [hi[0], floor_y, lo[1]], [hi[0], floor_y, hi[1]],
             [lo[0], floor_y, hi[1]]]
        )  # fmt: skip
        root["scene"].set_object(
            g.TriangularMeshGeometry(quad, np.array([[0, 2, 1], [0, 3, 2]])),
            g.MeshPhongMaterial(color=SCENE_COLOR, reflectivity=0.2),
        )
    root["floor_grid"].set_object(
        g.LineSegments(
            g.PointsGeometry(_grid_lines(lo, hi, floor_y + 0.002, step)),
            g.LineBasicMaterial(color=GRID_COLOR),
        )
    )

    # ---- bodies
    nodes = _draw_body(root, body, "body", BODY_COLOR, 1.0)
    # key times in clip frames (exact times: the appended last frame is off the stride)
    kf = [round(float(f), 6) for f in frames * clip_fps / fps]
    _animate_body(root, anim, "body", body, M, clip_fps, kf)
    legend: list[tuple[int | None, str]] = [(BODY_COLOR, "physdyn result")]
    if show_trajectory:
        root["trajectory"]["body"].set_object(
            g.Line(
                g.PointsGeometry(pelvis_all.T.astype(np.float32)),
                g.LineBasicMaterial(color=BODY_COLOR),
            )
        )
    times = frames / fps
    for ov in overlays:
        ob = ov.body or body
        oq = _check_q(ov.q, ob, f"{ov.name} q", "view")
        ofps = fps if ov.fps is None else _positive_fps(ov.fps, ov.name)
        idx = np.clip(np.rint(times * ofps).astype(int), 0, oq.shape[0] - 1)
        OM, _ = _placements(ob, oq[idx])
        nodes += _draw_body(root, ob, ov.name, ov.color, ov.opacity)
        _animate_body(root, anim, ov.name, ob, OM, clip_fps, kf)
        legend.append((ov.color, ov.label or ov.name))
        if show_trajectory:
            root["trajectory"][ov.name].set_object(
                g.Line(
                    g.PointsGeometry(oq[:, :3].T.astype(np.float32)),
                    g.LineBasicMaterial(color=ov.color),
                )
            )

    # ---- contact force arrows, and the root residual at the pelvis
    if contact_forces is not None:
        for j, pname in enumerate(FOOT_POINTS):
            _draw_arrow(
                root["forces"][pname],
                anim,
                clip_fps,
                kf,
                feet[:, j],
                contact_forces[frames, j],
                FORCE_COLORS[j],
                force_scale,
                min_force,
            )
        legend.append((FORCE_COLORS[0], f"contact force, left ({force_scale * 1000:g} mm/N)"))
        legend.append((FORCE_COLORS[2], "contact force, right"))
    if root_force is not None:
        _draw_arrow(
            root["residual"]["root"],
            anim,
            clip_fps,
            kf,
            q[frames, :3],
            root_force[frames],
            RESIDUAL_COLOR,
            force_scale,
            min_force,
        )
        legend.append((RESIDUAL_COLOR, "root residual force (no physical cause)"))
    if contact_labels is not None:
        lab = contact_labels[frames] >= 0.5
        mat = g.MeshPhongMaterial(color=CONTACT_COLOR)
        for j, pname in enumerate(FOOT_POINTS):
            node = root["contacts"][pname]
            node.set_object(g.Sphere(0.025), mat)
            _animate(
                node,
                anim,
                clip_fps,
                [
                    _track("position", "vector3", kf, feet[:, j]),
                    _track("visible", "boolean", kf, lab[:, j]),
                ],
            )
        legend.append((CONTACT_COLOR, "foot point in contact"))

    # ---- camera: orbit centre above the mean pelvis, viewed from the side/front. The
    # viewer's orbit controls look at the world origin whatever /Cameras/default's
    # transform (three.js lookAt takes the target in world coordinates), so the scene is
    # moved to put that centre at the origin: a motion 3 m away was shown off-screen.
    centre = pelvis_all.mean(axis=0)
    centre[1] = max(floor_y + 0.9 * body.height / 1.7, float(np.mean(pelvis_all[:, 1])))
    extent = float(max(np.ptp(allp[:, [0, 2]], axis=0).max(), np.ptp(allp[:, 1]) + body.height))
    dist = max(2.4, 1.2 * extent + 1.2)
    root.set_transform(Y_UP_TO_Z_UP @ _tf(p=-centre))
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(v) for v in dist * np.array([0.95, 0.4, 0.3])]
    )

    vis.set_animation(anim, play=play, repetitions=1 if not play else 0)
    if isinstance(window, OfflineWindow):
        rates = f"{T} frames at {round(fps, 2):g} Hz (shown at {round(clip_fps, 2):g} Hz)"
        legend.append((None, f"{rates}; Animations panel: play / time"))
        window.legend = _legend(legend)
        window.manifest = {
            "generator": "physdyn.viz",
            "root": f"/meshcat/{ROOT}",
            "up": "world y up, shown z up (+90 deg about x on the root node)",
            "origin": [float(v) for v in centre],
            "frames": T,
            "fps": fps,
            "display_frames": K,
            "display_fps": clip_fps,
            "duration_s": (T - 1) / fps,
            "nodes": nodes,
            "overlays": [ov.name for ov in overlays],
            "forces": contact_forces is not None,
            "root_force": root_force is not None,
            "force_scale_m_per_N": force_scale,
            "scene": getattr(scene, "name", None if scene is None else "mesh"),
        }
    return vis


def export_html(
    q: np.ndarray,
    fps: float,
    body: Humanoid,
    path: str | os.PathLike[str] = "viewer.html",
    scene: Any = None,
    **kwargs: Any,
) -> Path:
    """Write the animated viewer of a motion as one self-contained HTML file.

    Args:
        q: (T, 99) configurations [Pinocchio layout, world y up, m].
        fps: Frame rate [Hz].
        body: The body ``q`` configures.
        path: Output ``.html`` (written atomically).
        scene: Scene, ``trimesh.Trimesh`` or ``None`` (see :func:`build_viewer`).
        **kwargs: Passed to :func:`build_viewer` (``contact_forces`` (T, 4, 3) N,
            ``contact_labels`` (T, 4), ``overlays``, ``force_scale`` m/N, ``max_fps``, ...).

    Returns:
        The path written. No server or subprocess is started.
    """
    from physdyn.io import atomic_write_text

    kwargs.pop("window", None)
    vis = build_viewer(q, fps, body, scene, **kwargs)
    return atomic_write_text(path, vis.static_html())


# ---------------------------------------------------------------------- live mode
class LiveViewer:
    """A running meshcat server showing a scene; :meth:`close` stops it.

    Attributes:
        vis: The ``meshcat.Visualizer`` connected to the server.
        url: The page to open in a browser (``http://127.0.0.1:PORT/static/``).
    """

    def __init__(self, vis: Any) -> None:
        self.vis = vis
        self.url: str = vis.window.web_url

    def close(self) -> None:
        """Stop the meshcat server subprocess and close the ZMQ socket."""
        window = self.vis.window
        proc = getattr(window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        sock = getattr(window, "zmq_socket", None)
        if sock is not None:
            sock.close(linger=0)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(
    q: np.ndarray,
    fps: float,
    body: Humanoid,
    scene: Any = None,
    *,
    open_browser: bool = False,
    zmq_url: str | None = None,
    **kwargs: Any,
) -> LiveViewer:
    """Show a motion in a live meshcat server on localhost (and play it).

    Starts meshcat's ZMQ/web server as a subprocess (or connects to ``zmq_url``),
    sends the same scene as :func:`export_html` and starts the animation. Call
    ``close()`` on the result (or use it as a context manager) to stop the server.

    Args:
        q: (T, 99) configurations.
        fps: Frame rate [Hz].
        body: The body.
        scene: Scene, ``trimesh.Trimesh`` or ``None``.
        open_browser: Open the page in the default browser.
        zmq_url: An already running meshcat server (``tcp://127.0.0.1:6000``).
        **kwargs: Passed to :func:`build_viewer`.

    Returns:
        A :class:`LiveViewer` (``.url`` is the page).
    """
    import contextlib
    import io

    _import_meshcat()
    from meshcat.visualizer import ViewerWindow, Visualizer

    kwargs.pop("window", None)
    kwargs.setdefault("play", True)
    offline = OfflineWindow()
    build_viewer(q, fps, body, scene, window=offline, **kwargs)
    with contextlib.redirect_stdout(io.StringIO()):
        window = ViewerWindow(zmq_url=zmq_url, start_server=zmq_url is None, server_args=[])
    live = LiveViewer(Visualizer(window=window))
    try:
        offline.replay(window)
        if open_browser:
            window.open()
    except BaseException:
        live.close()
        raise
    return live


# ------------------------------------------------------------------ result input
_RESULT_KEYS = (
    "q",
    "v",
    "fps",
    "contact_forces",
    "contact_labels",
    "tau",
    "status",
    "solve_time",
    "joints",
    "poses",
    "pelvis",
    "height",
    "mass",
    "contacts",
)


def result_scene(result: Any, source: str = "result") -> Any:
    """The scene a result was refined on, or None if it carries none.

    Args:
        result: ``RefinedMotion`` (its ``scene``), a mapping or ``NpzFile`` with
            the result file's :data:`physdyn.scene.SCENE_KEYS`, or a path to one.
        source: Name used in error messages.
    """
    from physdyn.scene import Scene

    if isinstance(result, (str, os.PathLike)):
        from physdyn.io import load_npz

        return Scene.from_arrays(load_npz(result, "a physdyn result .npz"), str(result))
    if hasattr(result, "files") or isinstance(result, Mapping):
        return Scene.from_arrays(result, source)
    return getattr(result, "scene", None)


def result_arrays(
    result: Any, body: Humanoid | None = None, source: str = "result"
) -> dict[str, Any]:
    """Read a result-like object into plain arrays.

    Args:
        result: An object with attributes (``RefinedMotion``), a mapping, an
            ``NpzFile`` (``numpy.load`` of a DESIGN §9 result or motion file) or a
            path to such an ``.npz``.
        body: Needed only when ``q`` is absent: ``q`` is then built from
            ``poses`` (T, 24, 3) and ``pelvis`` (T, 3) with ``body.q_from_smpl``.
        source: Name used in error messages.

    Returns:
        Dict with ``q`` (T, nq), ``fps`` (float) and whichever of
        ``contact_forces`` (T, 4, 3) N, ``contact_labels`` (T, 4), ``tau`` (T, 75),
        ``status`` (T,), ``solve_time`` (T,) s, ``joints``, ``poses``, ``pelvis``,
        ``height``, ``mass`` were present (as numpy arrays).

    Raises:
        InputError: A missing ``fps``/``q`` (and no poses + pelvis) or a wrong shape.
    """
    if isinstance(result, (str, os.PathLike)):
        from physdyn.io import load_npz

        data = load_npz(result, "a physdyn result or motion .npz")
        return result_arrays(data, body, str(result))

    get: Callable[[str], Any]
    if hasattr(result, "files") and hasattr(result, "__getitem__"):  # NpzFile
        get = {k: result[k] for k in result.files}.get
        keys = list(result.files)
    elif isinstance(result, Mapping):
        get, keys = result.get, list(result.keys())
    else:
        get = lambda k: getattr(result, k, None)  # noqa: E731
        keys = [k for k in _RESULT_KEYS if getattr(result, k, None) is not None]

    out: dict[str, Any] = {}
    for k in _RESULT_KEYS:
        v = get(k)
        if v is not None:
            out[k] = v
    if "fps" not in out:
        raise InputError(
            source, "fps", "a positive frame rate [Hz]", f"no such key (keys {sorted(keys)})"
        )
    out["fps"] = _positive_fps(out["fps"], source)
    if "q" in out:
        q = check_shape(out["q"], (None, None), "q", source)
        if body is not None and q.shape[1] != body.model.nq:
            raise InputError(source, "q", f"an array (T, {body.model.nq})", f"{q.shape}")
        out["q"] = q
    elif "poses" in out and "pelvis" in out and body is not None:
        poses = check_shape(out["poses"], (None, 24, 3), "poses", source)
        pelvis = check_shape(out["pelvis"], (poses.shape[0], 3), "pelvis", source)
        out["q"] = body.q_from_smpl(poses, pelvis)
    else:
        raise InputError(
            source,
            "q",
            "an array (T, 99), or 'poses' (T, 24, 3) and 'pelvis' (T, 3)",
            f"no such key (keys {sorted(keys)})",
        )
    T = out["q"].shape[0]
    if T < 1:
        raise InputError(source, "q", "at least one frame", "0 frames")
    shapes = {
        "contact_forces": (T, 4, 3),
        "contact_labels": (T, 4),
        "tau": (T, None if body is None else body.model.nv),
        "status": (T,),
        "solve_time": (T,),
    }
    for k, shape in shapes.items():
        if k in out:
            if k == "status":
                arr = np.asarray(out[k])
                whole = arr.dtype.kind in "iub" or (
                    arr.dtype.kind == "f"
                    and bool(np.all(np.isfinite(arr) & (arr == np.round(arr))))
                )
                if arr.shape != shape or not whole or bool(np.any(arr < 0)):
                    found = f"{arr.shape}" if arr.shape != shape else describe_value(arr)
                    raise InputError(source, k, f"an array {shape} of status codes >= 0", found)
                out[k] = arr.astype(np.int64)
            else:
                out[k] = check_shape(out[k], shape, k, source)
    return out


def view_result(
    result: Any,
    body: Humanoid,
    scene: Any = None,
    reference_q: np.ndarray | None = None,
    gt_q: np.ndarray | None = None,
    out: str | os.PathLike[str] = "viewer.html",
    *,
    reference_fps: float | None = None,
    gt_fps: float | None = None,
    **kwargs: Any,
) -> Path:
    """Write the HTML viewer of a refinement result (duck-typed).

    Args:
        result: ``RefinedMotion``, dict, ``NpzFile`` or path of a result/motion
            ``.npz`` (see :func:`result_arrays`): ``q`` (T, 99), ``fps`` and
            optionally ``contact_forces`` (T, 4, 3) N, ``contact_labels`` (T, 4),
            ``tau`` (T, 75) (its root residual force is drawn at the pelvis).
        body: The body.
        scene: Scene, ``trimesh.Trimesh`` or ``None``: the scene the result
            carries (:func:`result_scene`), else a floor grid at y = 0.
        reference_q: (T2, 99) the reference (input) motion, drawn blue, transparent.
        gt_q: (T3, 99) ground truth, drawn green, transparent.
        out: Output ``.html``.
        reference_fps: Frame rate of ``reference_q`` [Hz] (default: the result's).
        gt_fps: Frame rate of ``gt_q`` [Hz] (default: the result's).
        **kwargs: Passed to :func:`build_viewer`.

    Returns:
        The path written.
    """
    r = result_arrays(result, body)
    if scene is None:
        scene = result_scene(result)
    overlays = list(kwargs.pop("overlays", ()))
    if reference_q is not None:
        overlays.append(
            Overlay("reference", reference_q, REFERENCE_COLOR, 0.35, reference_fps, None,
                    "reference (input)")
        )  # fmt: skip
    if gt_q is not None:
        overlays.append(Overlay("gt", gt_q, GT_COLOR, 0.35, gt_fps, None, "ground truth"))
    root_force = None
    if "tau" in r:  # base frame -> world: the root orientation (xyzw) of each frame
        from scipy.spatial.transform import Rotation

        root_force = Rotation.from_quat(r["q"][:, 3:7]).apply(r["tau"][:, :3])
    return export_html(
        r["q"],
        r["fps"],
        body,
        out,
        scene,
        contact_forces=r.get("contact_forces"),
        contact_labels=r.get("contact_labels"),
        root_force=root_force,
        overlays=overlays,
        **kwargs,
    )

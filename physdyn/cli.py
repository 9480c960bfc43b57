"""The ``physdyn`` command (also ``python -m physdyn``).

Each subcommand is a pair of functions: ``_add_NAME(subparsers)`` declares its
arguments and ``_run_NAME(args) -> int`` does the work. Bad input raises
:class:`physdyn.errors.InputError`, printed as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn

from physdyn.errors import InputError

__all__ = ["main"]

Runner = Callable[[argparse.Namespace], int]


@contextlib.contextmanager
def _about(path: str) -> Iterator[None]:
    """Errors raised while reading ``path`` name it, not a function's argument."""
    try:
        yield
    except InputError as exc:
        if exc.source == path:
            raise
        raise exc.about(path) from exc


def _load_npz(path: str) -> dict:
    """All arrays of an .npz file, or InputError naming the file and what it is."""
    from physdyn.io import load_npz

    return load_npz(path, "a physdyn result or motion .npz")


def _row_names(paths: Sequence[str]) -> list[str]:
    """Each file's row name: its stem, or its path where stems repeat (then "#2", ...)."""
    from collections import Counter
    from pathlib import Path

    stems = Counter(Path(p).stem for p in paths)
    names = [Path(p).stem if stems[Path(p).stem] == 1 else str(p) for p in paths]
    seen: Counter[str] = Counter()
    out = []
    for n in names:
        seen[n] += 1
        out.append(n if seen[n] == 1 else f"{n} #{seen[n]}")
    return out


def _in_range(text: str, bounds: tuple[float, float], unit: str, what: str, example: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number [{unit}], found {text!r}") from None
    lo, hi = bounds
    if not lo <= value <= hi:  # also refuses nan
        raise argparse.ArgumentTypeError(
            f"expected a person's {what} in [{lo:g}, {hi:g}] {unit}, found {text} ({example})"
        )
    return value


def _positive(text: str) -> float:
    """Argument type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, found {text!r}") from None
    if not (value > 0 and value < float("inf")):  # also refuses nan
        raise argparse.ArgumentTypeError(f"expected a positive number, found {text}")
    return value


def _whole(text: str) -> int:
    """Argument type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, found {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, found {text}")
    return value


def _scale_or_auto(text: str) -> float | str:
    """The ``--camera-scale`` option's type: ``auto`` or a positive number."""
    return text if text == "auto" else _positive(text)


def _focal(text: str) -> float | str:
    """The ``--focal`` option's value: a focal length in pixels, else a convention's name."""
    try:
        return float(text)
    except ValueError:
        return text


FOCAL_HELP = (
    "PHALP/4D-Humans focal length: the camera's focal length in pixels (1500 for the tracks "
    "in ../shared/data), 'diagonal' (the default: the video's diagonal in pixels, a guess "
    "for an unknown camera) or a stored convention, phalp or 4dhumans (a 37500 px lens for "
    "1080p)"
)


def _stature(text: str) -> float:
    """The ``--height`` option's type: metres, within :data:`physdyn.motion.STATURE_RANGE`."""
    from physdyn.motion import STATURE_RANGE

    return _in_range(text, STATURE_RANGE, "m", "height", "in metres: 1.75, not 175")


def _body_mass(text: str) -> float:
    """The ``--mass`` option's type: kilograms, within :data:`physdyn.motion.MASS_RANGE`."""
    from physdyn.motion import MASS_RANGE

    return _in_range(text, MASS_RANGE, "kg", "mass", "in kilograms, not pounds")


# --------------------------------------------------------------------------- urdf
def _add_urdf(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="write the humanoid as a standard URDF file")
    p.add_argument(
        "--height",
        type=_stature,
        default=None,
        help="subject height [m] (default: SMPL neutral, 1.70)",
    )
    p.add_argument("--mass", type=_body_mass, default=70.0, help="subject mass [kg] (default 70)")
    p.add_argument(
        "--gender",
        choices=["neutral", "male", "female"],
        default="neutral",
        help="which de Leva segment-mass table (neutral: the mean of the two; default)",
    )
    p.add_argument("-o", "--out", required=True, help="output .urdf path")


def _run_urdf(args: argparse.Namespace) -> int:
    from physdyn.body import Humanoid

    if args.height is None:
        body = Humanoid.default(mass=args.mass, gender=args.gender)
    else:
        body = Humanoid.from_height(args.height, mass=args.mass, gender=args.gender)
    path = body.write_urdf(args.out)
    print(f"wrote {path} (height {body.height:.3f} m, mass {body.total_mass:.2f} kg)")
    return 0


# --------------------------------------------------------------------------- eval
def _common_scene(scenes: dict[str, Any]) -> Any:
    """The one scene the result files of ``eval`` carry (None if none does).

    Raises:
        InputError: Two files refined on different scenes (the metrics need one:
            pass ``--scene``).
    """
    if not scenes:
        return None
    # Geometry only (floor heights, triangles): two names for the same stairs agree.
    grid = ((2, 2), 0.0, (0.0, 0.0, 1.0, 1.0))
    (first, scene), *others = scenes.items()
    for path, other in others:
        if other.content_hash(*grid) != scene.content_hash(*grid):
            raise InputError(
                path,
                "scene",
                f"the scene {first} was refined on ({scene.name}), or --scene to score both on one",
                other.name,
            )
    print(
        f"scene: {scene.name} (the one {first} was refined on; --scene to change)", file=sys.stderr
    )
    return scene


def _add_eval(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "eval",
        help="benchmark metrics of predicted motions against ground truth (DESIGN.md §8)",
        description="Compare one or more predicted motions with a ground truth; one table row "
        "per PRED. Each file is an .npz with 'joints' (T,24,3) and 'fps' (a physdyn result "
        "or motion file; a PRED without 'fps' is taken at GT's) or any motion file "
        "'physdyn refine' reads (BVH, AMASS .npz, AIST++ "
        ".pkl), whose joints and sole points then come from its subject's body. Foot metrics "
        "use a result's own sole points (its q on its body) and a read motion's body's; "
        "the sole points of other .npz files are approximated from their joints. All files "
        "must have the same frame rate and number of frames.",
    )
    p.add_argument("pred", nargs="+", metavar="PRED", help="predicted motion (result .npz, ...)")
    p.add_argument("gt", metavar="GT", help="ground-truth motion (.npz with 'joints', BVH, ...)")
    p.add_argument(
        "--scene",
        default=None,
        help="flat | stairs | MESH file for the penetration metrics (default: the scene the "
        "physdyn results among the files were refined on, else a floor at y = 0)",
    )
    p.add_argument(
        "--contacts",
        default=None,
        help="ground-truth contact labels for foot sliding: .npy (T,4), .csv, or a .npz with "
        "'contacts' (default: GT's 'contacts' if present, else GT toe displacement < 1 cm/frame)",
    )
    p.add_argument("--window", type=int, default=100, help="W-/WA-MPJPE window [frames]")
    p.add_argument(
        "--frame",
        choices=("result", "input"),
        default="result",
        help="where a physdyn result refined with --scene floor or auto is scored: 'result' "
        "as stored, in the scene's world (default); 'input' moved back by its input_frame "
        "into the frame of the file it was refined from, for a GT in that file's frame "
        "(pose and trajectory metrics; penetration stays on the scene)",
    )
    p.add_argument(
        "--focal", type=_focal, default=None, help=f"{FOCAL_HELP}, for PHALP files among them"
    )
    output = p.add_mutually_exclusive_group()
    output.add_argument("--json", action="store_true", help="print {name: metrics} as JSON")
    output.add_argument("--markdown", action="store_true", help="print a Markdown table")
    p.add_argument(
        "--physics",
        action="store_true",
        help="also the physics diagnostics of each physdyn result (root residual force and "
        "torque, the feet's share of the body weight, force applied above 1 cm, airborne "
        "frames, friction-cone violations), on the same scene",
    )
    p.add_argument(
        "--plots",
        default=None,
        metavar="DIR",
        help="also write trajectories.png, foot_sliding.png and foot_clearance.png here",
    )


def _scored_frame(joints: Any, input_frame: Any, path: str, frame: str) -> Any:
    """A result's joints in the frame ``eval --frame`` scores them in, said on stderr.

    Args:
        joints: (T, 24, 3) the result's joints in its scene's world [m].
        input_frame: (4, 4) its rigid transform to its input file's frame.
        path: The result file, for the message.
        frame: ``"result"`` (joints as stored) or ``"input"`` (moved back).

    Returns:
        (T, 24, 3) joints [m]; the result's sole points stay in the scene's world.
    """
    import numpy as np

    R, t = input_frame[:3, :3], input_frame[:3, 3]
    turn = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
    moved = f"turned {turn:.1f} deg and moved {float(np.linalg.norm(t)):.3f} m"
    if frame == "input":
        print(f"{path}: scored in its input file's frame ({moved}; --frame)", file=sys.stderr)
        return joints @ R.T + t
    print(
        f"{path}: scored in the world it was refined in, {moved} from its input file's "
        "(--frame input scores it against a ground truth in that file's frame)",
        file=sys.stderr,
    )
    return joints


def _run_eval(args: argparse.Namespace) -> int:
    import json
    import math

    import numpy as np

    from physdyn import metrics
    from physdyn.errors import check_positive, check_shape
    from physdyn.result import RefinedMotion, result_body
    from physdyn.scene import Scene

    stored_scenes: dict[str, Scene] = {}
    input_frames: dict[str, np.ndarray] = {}  # results that refine moved before refining
    results: set[str] = set()  # the files that are physdyn results (forces, torques)

    def load(path: str) -> tuple[np.ndarray, float | None, np.ndarray | None, np.ndarray | None]:
        with _about(path):
            return read(path)

    def read(path: str) -> tuple[np.ndarray, float | None, np.ndarray | None, np.ndarray | None]:
        """Joints (T, 24, 3), fps, contact labels and exact sole points (T, 4, 3) of a file.

        A physdyn result's scene goes into ``stored_scenes``.

        An .npz with 'joints' (a physdyn result or motion file) is scored as it is, on
        its own body's soles when it carries one (a result); any other motion file
        (BVH, AMASS, AIST++, a physdyn motion without joints) is read by
        physdyn.formats.read and scored on its subject's body (subject_body).
        """
        from physdyn.refinement import subject_body

        def incomplete(frames: int, lost: int) -> NoReturn:
            raise InputError(
                path,
                "joints",
                "a complete motion (eval scores every frame)",
                f"{lost} of {frames} frames missing (NaN/inf)",
                hint="refine the file first (it fills missing frames), or cut them",
            )

        data = _load_npz(path) if path.endswith(".npz") else {}
        if data and "joints" not in data and "poses" not in data:
            raise InputError(
                path,
                "joints",
                "an array (T, 24, 3) [m], or 'poses' to compute it from",
                f"no such key (keys {sorted(data)})",
            )
        if "joints" in data:
            joints = np.asarray(data["joints"], dtype=np.float64)
            fps = (
                check_positive(data["fps"], "fps", path, "a positive frame rate [Hz]")
                if "fps" in data
                else None
            )
            contacts = np.asarray(data["contacts"]) if "contacts" in data else None
            body = result_body(data) if "q" in data else None
            feet = None
            if body is not None:
                want = (len(joints), body.model.nq)
                q = check_shape(data["q"], want, "q", f"{path} (one row per frame of 'joints')")
                feet = body.point_positions(q)[:, 24:]
            stored = Scene.from_arrays(data, path)
            if stored is not None:
                stored_scenes[path] = stored
            if body is not None and "input_frame" in data:
                from physdyn.result import checked_input_frame

                frame = checked_input_frame(data["input_frame"], path)
                if frame is not None and not np.allclose(frame, np.eye(4), atol=1e-9):
                    input_frames[path] = frame
            if body is not None and {"tau", "contact_forces", "config"} <= set(data):
                results.add(path)
        else:
            motion, _ = _read_motion(path, args.focal)
            if motion.missing.any():
                incomplete(motion.n_frames, int(motion.missing.sum()))
            body = subject_body(motion)
            points = body.point_positions(body.q_from_smpl(motion.poses, motion.pelvis))
            own = motion.joints is not None and bool(np.isfinite(motion.joints).all())
            joints = motion.joints if own else points[:, :24]
            fps, contacts, feet = motion.fps, motion.contacts, points[:, 24:]
        if joints.ndim != 3 or joints.shape[1:] != (24, 3) or joints.shape[0] < 1:
            raise InputError(path, "joints", "an array (T, 24, 3) [m]", f"{joints.shape}")
        if not np.all(np.isfinite(joints)):
            incomplete(len(joints), int(np.sum(~np.isfinite(joints).all(axis=(1, 2)))))
        return joints, fps, contacts, feet

    gt, fps, gt_contacts, gt_feet = load(args.gt)
    if fps is None or not math.isfinite(fps) or fps <= 0:
        raise InputError(
            args.gt, "fps", "a positive frame rate", "missing" if fps is None else str(fps)
        )
    T = gt.shape[0]
    contacts = gt_contacts
    if args.contacts is not None:
        src = args.contacts
        if not src.endswith(".npz"):
            contacts = _read_labels(src)
        else:
            from physdyn.io import load_npz

            archive = load_npz(src, "a .npz with 'contacts' (T, 4)")
            if "contacts" not in archive:
                raise InputError(
                    src, "contacts", "an array (T, 4)", f"no such key (keys {sorted(archive)})"
                )
            contacts = archive["contacts"]
    else:
        src = args.gt
    if contacts is not None:
        from physdyn.reference import checked_labels

        contacts = checked_labels(contacts, T, src, of=f"the ground truth {args.gt}")

    loaded = [load(path) for path in args.pred]
    if args.scene == "auto":
        raise InputError(
            "--scene",
            "scene",
            "flat, stairs or a mesh file",
            "auto",
            hint="without --scene, a physdyn result is scored on the scene it was refined on, "
            "--scene auto's footholds included",
        )
    scene = Scene.from_spec(args.scene) if args.scene is not None else _common_scene(stored_scenes)

    rows: dict[str, dict[str, float]] = {}
    physics: dict[str, dict[str, float]] = {}
    joints_of: dict[str, np.ndarray] = {}
    feet_of: dict[str, np.ndarray] = {}
    names = _row_names(args.pred)
    for path, name, (joints, pfps, _, feet) in zip(args.pred, names, loaded, strict=True):
        if joints.shape[0] != T:
            raise InputError(
                path, "joints", f"({T}, 24, 3) (as many frames as {args.gt})", f"{joints.shape}"
            )
        if pfps is not None and abs(pfps - fps) > 1e-6 * fps:
            raise InputError(path, "fps", f"{fps:g} (the frame rate of {args.gt})", f"{pfps:g}")
        if path in input_frames:
            joints = _scored_frame(joints, input_frames[path], path, args.frame)
        # A physdyn result carries its body: score its own soles, not the joint
        # approximation (which puts them a few millimetres off).
        rows[name] = metrics.evaluate(
            joints,
            gt,
            fps=fps,
            scene=scene,
            contacts=contacts,
            window=args.window,
            pred_feet=feet,
            gt_feet=gt_feet,
        )
        joints_of[name] = joints
        if feet is not None:
            feet_of[name] = feet
        if args.physics and path in results:
            with _about(path):
                physics[name] = RefinedMotion.load(path).physics(scene)
        _note_far_from_scene(path, rows[name], scene)

    if args.json:
        clean = {
            n: {
                k: (v if math.isfinite(v) else None) for k, v in {**m, **physics.get(n, {})}.items()
            }
            for n, m in rows.items()
        }
        print(json.dumps(clean, indent=2))
    else:
        print(metrics.format_table(rows, markdown=args.markdown))
        if args.physics:
            print("\nPhysics of the physdyn results (forces N, torques N m, shares 0..1):\n")
            if physics:
                print(metrics.format_table(physics, args.markdown, metrics.PHYSICS_COLUMNS))
            else:
                print("(no PRED is a physdyn result: no forces to show)")
    if args.plots:
        from physdyn.viz import plot_comparison

        written = plot_comparison(joints_of, gt, fps, args.plots, scene, contacts, feet_of, gt_feet)
        # stderr: --json's stdout stays one JSON document
        for path in written.values():
            print(f"wrote {path}", file=sys.stderr)
    return 0


#: Mean depth under, or height above, the scene of a row's lowest sole point [mm] beyond
#: which eval says the motion is not standing in that scene.
FAR_FROM_SCENE_MM = 300.0


def _note_far_from_scene(path: str, row: dict[str, float], scene: Any) -> None:
    """A note (stderr) when a scored motion's feet are far under or over the scene.

    Its scene metrics are then those of another world: a camera-frame 4D-Humans /
    PHALP track (y down the image, the person metres in front of the lens), or a
    motion in other units. ``eval`` scores files as they are; ``refine`` puts a track
    on a floor.
    """
    import math

    name = "the floor y = 0" if scene is None else scene.name
    for key, where in (("penetration_mm", "under"), ("above_mm", "above")):
        value = row.get(key, float("nan"))
        if math.isfinite(value) and value > FAR_FROM_SCENE_MM:
            print(
                f"note: the feet of {path} are {value / 1000:.2f} m {where} the scene "
                f"({name}) on average: its scene metrics are not about standing in it "
                "(a camera-frame track? physdyn refine levels a PHALP track onto a floor; "
                "eval scores a file as it is)",
                file=sys.stderr,
            )


# -------------------------------------------------------------------------- scene
def _add_scene(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scene",
        help="build the height map of a mesh (or 'flat', 'stairs')",
        description="Build the height map of a scene's ground (a mesh file, or the words flat "
        "or stairs), save it as an .npz (physdyn.scene.HeightMap.load reads it) and, with "
        "--png, draw it: a way to check a mesh's up axis, units and extent before refining on "
        "it (refine --scene MESH builds and caches its own).",
    )
    p.add_argument("mesh", metavar="MESH", help="mesh file (obj, ply, stl, glb), flat or stairs")
    p.add_argument("--heightmap", required=True, metavar="OUT.npz", help="output height map")
    p.add_argument("--resolution", type=int, default=1024, help="nodes per axis (default 1024)")
    p.add_argument("--up", choices=["y", "z"], default=None, help="up axis of the file (default y)")
    p.add_argument(
        "--scale", type=_positive, default=None, help="factor to metres (0.001 for mm; default 1)"
    )
    p.add_argument("--margin", type=_positive, default=0.5, help="margin around the mesh [m]")
    p.add_argument("--png", default=None, metavar="FILE", help="also draw the height map to a PNG")


def _run_scene(args: argparse.Namespace) -> int:
    import time

    from physdyn.scene import Scene, plot_heightmap

    if args.resolution < 2:
        raise InputError("--resolution", "resolution", "an integer >= 2", f"{args.resolution}")
    kw = {"resolution": args.resolution, "margin": args.margin}
    scene = Scene.from_spec(args.mesh, up=args.up, scale=args.scale, **kw)
    t0 = time.perf_counter()
    hm = scene.heightmap()
    elapsed = time.perf_counter() - t0
    hm.save(args.heightmap)
    if args.png:
        plot_heightmap(hm, args.png, title=scene.name)
    x0, z0, x1, z1 = hm.bounds
    print(f"scene {scene.name}: bounds x [{x0:.3f}, {x1:.3f}] m, z [{z0:.3f}, {z1:.3f}] m")
    dx, dz = hm.spacing
    print(
        f"resolution {hm.resolution[0]} x {hm.resolution[1]} (cell {dx * 1000:.1f} x "
        f"{dz * 1000:.1f} mm), height range [{hm.grid.min():.3f}, {hm.grid.max():.3f}] m"
    )
    extra = f" and {args.png}" if args.png else ""
    print(f"built in {elapsed:.2f} s; wrote {args.heightmap}{extra}")
    return 0


# --------------------------------------------------------------------------- view
def _add_view(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="write a self-contained HTML viewer (MeshCat) of a result or motion file",
        description="Animate a result .npz (q, fps, contact_forces, ...; or a motion file with "
        "poses, pelvis, fps) with its contact forces, optionally beside the reference and the "
        "ground truth, in one HTML file that opens in any browser offline.",
    )
    p.add_argument("result", metavar="RESULT", help="result or motion .npz (DESIGN.md §9)")
    motion = "motion: a physdyn .npz, or any file `refine` reads (BVH, AMASS, ...), as it stores it"
    p.add_argument("--reference", default=None, metavar="IN", help=f"reference {motion} (blue)")
    p.add_argument("--gt", default=None, metavar="GT", help=f"ground-truth {motion} (green)")
    p.add_argument(
        "--scene",
        default=None,
        help="flat | stairs | auto (footholds found again on the result's raised plants, as "
        "`refine --scene auto` finds them) | MESH file (default: the scene a physdyn result "
        "was refined on, which it carries; else a floor grid at y = 0)",
    )
    p.add_argument(
        "--height",
        type=_stature,
        default=None,
        help="subject height [m] (default: the file's 'height', else measured from its "
        "'joints', else SMPL neutral 1.70)",
    )
    p.add_argument(
        "--mass", type=_body_mass, default=None, help="subject mass [kg] (default: file's, else 70)"
    )
    p.add_argument(
        "--focal", type=_focal, default=None, help=f"{FOCAL_HELP}, for --reference and --gt"
    )
    p.add_argument("--force-scale", type=_positive, default=0.001, help="arrow length [m/N]")
    p.add_argument("--max-fps", type=_positive, default=30.0, help="highest displayed frame rate")
    p.add_argument("-o", "--out", required=True, metavar="viewer.html", help="output HTML file")
    p.add_argument("--plots", default=None, metavar="DIR", help="also write diagnostic PNGs here")


def _run_view(args: argparse.Namespace) -> int:

    import numpy as np

    from physdyn.body import Humanoid
    from physdyn.motion import check_subject
    from physdyn.result import result_body

    raw = _load_npz(args.result)
    mass = args.mass
    if mass is None:
        mass = check_subject("mass", raw["mass"], args.result) if "mass" in raw else 70.0
    with _about(args.result):
        stored = result_body(raw, mass=mass)  # a physdyn result: the very body it was refined on
    if args.height is not None:
        body = Humanoid.from_height(args.height, mass=mass)
    elif stored is not None:
        body = stored
    elif "height" in raw:
        body = Humanoid.from_height(check_subject("height", raw["height"], args.result), mass=mass)
    elif "joints" in raw and np.shape(raw["joints"])[1:] == (24, 3):
        body = Humanoid.from_joints(raw["joints"], mass=mass, source=args.result)
    else:
        body = Humanoid.default(mass=mass)

    from physdyn.viz import display_frames, plot_all, result_arrays, view_result

    with _about(args.result):
        result = result_arrays(raw, body, source=args.result)
    extra = {}
    length = result["q"].shape[0] / result["fps"]
    for key, path in (("reference", args.reference), ("gt", args.gt)):
        if path is not None:
            data = _load_npz(path) if path.lower().endswith(".npz") else None
            if data is None or "q" not in data:  # a motion, not a result: read as refine does
                input_frame = raw.get("input_frame") if key == "reference" else None
                data = _overlay_motion(path, args.focal, input_frame, key)
            extra[key] = arrays = result_arrays(data, body, source=path)
            other = arrays["q"].shape[0] / arrays["fps"]
            if abs(other - length) > 0.05 * length:  # the viewer plays all on one clock
                print(
                    f"warning: {path} lasts {other:.2f} s and {args.result} {length:.2f} s: "
                    "they are played from the same start, so one runs out first",
                    file=sys.stderr,
                )

    from physdyn.scene import Scene

    scene: Scene | None
    if args.scene == "auto":
        # What `refine --scene auto` stood the motion on: its plants' footholds (the
        # result is already levelled on its floor).
        from physdyn.frontend import find_footholds, foothold_scene
        from physdyn.motion import Motion

        poses, pelvis = body.smpl_from_q(result["q"])
        refined = Motion(
            poses=poses, pelvis=pelvis, fps=result["fps"], joints=body.joint_positions(result["q"])
        )
        scene = foothold_scene(find_footholds(refined))
    elif args.scene is not None:
        scene = Scene.from_spec(args.scene, others=("auto",))
    else:
        scene = Scene.from_arrays(raw, args.result)  # the one it was refined on

    ref, gt = extra.get("reference"), extra.get("gt")
    out = view_result(
        result,
        body,
        scene,
        reference_q=None if ref is None else ref["q"],
        gt_q=None if gt is None else gt["q"],
        out=args.out,
        reference_fps=None if ref is None else ref["fps"],
        gt_fps=None if gt is None else gt["fps"],
        force_scale=args.force_scale,
        max_fps=args.max_fps,
    )
    T, fps = result["q"].shape[0], result["fps"]
    shown, clip_fps = display_frames(T, fps, args.max_fps)
    # Rates to 2 decimals: a BVH's rounded Frame Time reads 120 fps as 120.00005.
    played = "" if len(shown) == T else f", shown as {len(shown)} at {round(clip_fps, 2):g} Hz"
    size = out.stat().st_size / 1e6
    print(f"wrote {out} ({T} frames at {round(fps, 2):g} Hz{played}, {size:.1f} MB)")
    if args.plots:
        for name, path in plot_all(result, body, scene, args.plots).items():
            print(f"wrote {path} ({name})")
    return 0


def _read_motion(path: str, focal: float | str | None) -> tuple[Any, bool]:
    """A motion file read as ``refine`` reads it, ``focal`` passed to a camera-frame track.

    Returns:
        (the Motion, whether it is a camera-frame track: a PHALP pickle or MoviCam folder).
    """
    from physdyn import formats

    fmt = formats.detect_format(path)
    camera_frame = fmt in ("phalp", "movicam")
    options: dict[str, Any] = {"focal": focal} if camera_frame and focal is not None else {}
    return formats.read(path, format=fmt, **options), camera_frame


def _overlay_motion(
    path: str, focal: float | str | None, input_frame: Any = None, role: str = "reference"
) -> Any:
    """A motion file for ``view``'s overlays, read as ``refine`` reads it.

    Args:
        path: Any motion file or folder ``physdyn.formats.read`` takes.
        focal: ``--focal``, passed to a PHALP track or a MoviCam folder.
        input_frame: A result's ``input_frame`` when ``path`` is the input it was
            refined from: the motion is moved by its inverse into the result's world
            (``--scene floor``'s shift, ``--scene auto``'s levelling), where it would
            otherwise stand apart (the real PHALP walk: 1.10 m, against 0.08 m).
        role: What the motion is, for the lines printed ("reference", "gt").
    """
    import numpy as np

    motion, camera_frame = _read_motion(path, focal)
    if motion.missing.any():  # the viewer draws every frame: fill them as refine does
        from physdyn.reference import fill_missing

        print(f"{role}: {path}: {int(motion.missing.sum())} missing frames interpolated")
        motion = fill_missing(motion)
    if input_frame is not None:
        from physdyn.frontend import transform_motion

        motion = transform_motion(motion, np.linalg.inv(np.asarray(input_frame)))
        print(f"{role}: {path} moved into the result's world (its input_frame)")
    if camera_frame and focal is None:
        print(
            f"{role}: {path} read at a focal length of the video's diagonal in pixels: give "
            "--focal as to refine"
        )
    return motion


# ------------------------------------------------------------------------- refine
def _add_refine(sub: argparse._SubParsersAction) -> None:
    from physdyn.config import PRESETS
    from physdyn.formats import FORMATS

    p = sub.add_parser(
        "refine",
        help="refine a kinematic motion into physically plausible motion (DESIGN.md §5-6)",
        description="Read a motion (physdyn npz, 4D-Humans/PHALP pickle, AMASS, BVH, MoviCam "
        "folder...), refine it with the per-frame QP on a scene, and write the result file "
        "(poses, joints, q, v, contact forces, torques, per-frame solver status).",
    )
    p.add_argument("input", metavar="INPUT", help="motion file or folder")
    p.add_argument("--format", choices=FORMATS, default=None, help="input format (default: detect)")
    p.add_argument(
        "--camera",
        default=None,
        metavar="TRAJ",
        help="camera trajectory for camera-frame input: TUM/DROID txt, a DROID-SLAM "
        "reconstruction folder (poses.npy, tstamps.npy) or (N,4,4) world-to-camera .npy",
    )
    p.add_argument(
        "--camera-start",
        type=float,
        default=None,
        metavar="S",
        help="timestamp [s] of the video's first frame in a --camera TUM file whose poses "
        "are not one per frame (key frames; default: its timestamps count from the video's "
        "start, or are frame indices when all are whole numbers)",
    )
    p.add_argument(
        "--camera-scale",
        type=_scale_or_auto,
        default=1.0,
        metavar="S|auto",
        help="metres per unit of the --camera trajectory's translation (a monocular SLAM run "
        "has none of its own); auto: the scale under which the planted feet stay put",
    )
    p.add_argument(
        "--camera-stride",
        type=_whole,
        default=1,
        metavar="K",
        help="video frames per frame index of a --camera timed in frame indices: the --stride "
        "DROID-SLAM ran with (its demo.py's default is 3)",
    )
    p.add_argument(
        "--world",
        choices=["opencv", "y_up"],
        default=None,
        help="the world of a camera trajectory: opencv (y down, as monocular SLAM gives it; "
        "the default with --camera) or y_up (the default in a MoviCam folder)",
    )
    p.add_argument("--focal", type=_focal, default=None, help=FOCAL_HELP)
    p.add_argument("--fps", type=_positive, default=None, help="frame rate of inputs that lack one")
    p.add_argument(
        "--track",
        type=int,
        default=None,
        metavar="TID",
        help="PHALP/4D-Humans track id to refine (default: the first person that appears)",
    )
    p.add_argument(
        "--gaps",
        choices=["error", "interpolate", "skip"],
        default=None,
        help="PHALP/4D-Humans frames where the track is missing: error (the reader's "
        "default), interpolate (refined through and flagged), skip (an uneven time base)",
    )
    p.add_argument(
        "--smooth",
        choices=["auto", "on", "off", "zero-lag"],
        default="auto",
        help="One-Euro filter on the motion before refining (frontend.ESTIMATE_SMOOTHING); "
        "auto: on for per-frame estimates (a 4D-Humans/PHALP pickle, alone or in a MoviCam "
        "folder), off for motion capture; zero-lag: the filter run forward and backward "
        "(frontend.ZERO_LAG_SMOOTHING), on any input: it does not trail the video",
    )
    p.add_argument(
        "--tilt",
        choices=["auto", "on", "off"],
        default="auto",
        help="Config.tilt_correction (the body tilted about its pelvis onto its labelled "
        "feet); auto: the preset's for per-frame estimates, off for motion capture, whose "
        "orientation it only disturbs (the --config file's own value with --config)",
    )
    p.add_argument(
        "--scene",
        default=None,
        help="flat | floor (flat, the motion shifted up or down onto it: the 5th percentile "
        "of its lowest sole point at y = 0) | stairs | auto (fit the floor to the feet, a "
        "box under each plant above it; the motion is levelled onto it) | MESH file; "
        "default: auto for a 4D-Humans/PHALP pickle given without --camera (a camera-frame "
        "track: nothing else says where the floor is), else flat",
    )
    p.add_argument(
        "--up", choices=["y", "z"], default=None, help="up axis of a mesh --scene (default y)"
    )
    p.add_argument(
        "--scale", type=_positive, default=None, help="a mesh --scene's units to metres (default 1)"
    )
    p.add_argument(
        "--contacts",
        default=None,
        metavar="LABELS",
        help="contact labels: .npy (T,4) or .csv (default: the input's, else estimated)",
    )
    p.add_argument("--preset", choices=PRESETS, default="default", help="optimizer preset")
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help="a .json or .toml Config (overrides --preset)",
    )
    p.add_argument("--height", type=_stature, default=None, help="subject height [m]")
    p.add_argument("--mass", type=_body_mass, default=None, help="subject mass [kg] (default 70)")
    p.add_argument(
        "--dump-failures",
        default=None,
        metavar="DIR",
        help="save the QP of every frame that needed the fallback",
    )
    p.add_argument("-o", "--out", required=True, metavar="OUT.npz", help="result file")


def _read_labels(path: str) -> Any:
    from pathlib import Path

    if not Path(path).is_file():
        raise InputError(path, "(file)", "an existing .npy or .csv label file", "no such file")
    if path.endswith(".csv"):
        from physdyn.formats.csv import read_contact_labels

        return read_contact_labels(path)
    if not path.endswith(".npy"):
        found = f"a '{Path(path).suffix}' file" if Path(path).suffix else "a file without suffix"
        raise InputError(path, "(file)", "a .npy (T, 4) array or a .csv label file", found)
    from physdyn.io import load_npy

    return load_npy(path, "a (T, 4) .npy array")


def _run_refine(args: argparse.Namespace) -> int:
    import time
    import warnings

    import numpy as np

    from physdyn import formats
    from physdyn.config import Config
    from physdyn.qp import QPStatus
    from physdyn.refinement import MAX_RESET_SHARE, RefineWarning, refine, subject_body
    from physdyn.scene import Scene

    for option, value, default in (
        ("--camera-start", args.camera_start, None),
        ("--camera-stride", args.camera_stride, 1),
        ("--camera-scale", args.camera_scale, 1.0),
    ):
        if value != default and args.camera is None:
            field = option[2:].replace("-", "_")
            raise InputError(option, field, "a --camera trajectory to time", "no --camera")
    words = (None, "flat", "stairs", "floor", "auto")
    if (args.up, args.scale) != (None, None) and args.scene in words:
        found = args.scene or "no --scene (the default floor)"
        raise InputError(
            "--up/--scale", "scene", "a mesh --scene file (its up axis and units)", found
        )
    reader_options = ("focal", "fps", "track", "gaps", "world", "camera_start")
    options = {k: getattr(args, k) for k in reader_options if getattr(args, k) is not None}
    if args.camera_stride != 1:
        options["camera_stride"] = args.camera_stride
    if args.camera_scale != 1.0:
        options["camera_scale"] = args.camera_scale
    fmt = args.format or formats.detect_format(args.input)  # once: a pickle is unpickled
    if fmt == "phalp":  # read as a track, to say what its focal length and scale are
        from physdyn.formats.phalp import read_phalp_track

        track = read_phalp_track(args.input, camera=args.camera, **options)
        motion = track.motion
        if args.focal is None:
            H, W = track.image_size
            print(
                f"focal: {track.focal:.0f} px, the diagonal of the {W} x {H} video: a guess "
                "for an unknown camera (--focal PX, the camera's own)"
            )
        if args.camera_scale == "auto":
            print(
                f"camera: {track.camera_scale:.4g} m per unit of {args.camera}'s translation, "
                "the scale under which the planted feet stay put (--camera-scale auto)"
            )
    else:
        motion = formats.read(args.input, format=fmt, camera=args.camera, **options)
    if motion.source and motion.source != args.input:
        print(f"read: {motion.source}")  # which track and records of a PHALP file
    if args.fps is None and _rate_unknown(args.input, fmt):
        print(f"frame rate: {motion.fps:g} fps, the default: the input does not store it (--fps)")
    contacts = None  # checked before any work: one row per frame of the input
    if args.contacts is not None:
        from physdyn.reference import checked_labels

        contacts = checked_labels(
            _read_labels(args.contacts),
            motion.n_frames,
            args.contacts,
            of=motion.source or args.input,
        )
    estimate = formats.is_estimate(args.input, fmt)
    if estimate and fmt == "movicam" and args.focal is None:  # its PHALP pickle, read so
        print(
            "focal: the diagonal of the video in pixels: a guess for an unknown camera "
            "(--focal PX, the camera's own)"
        )
    zero_lag = args.smooth == "zero-lag"
    if args.smooth in ("on", "zero-lag") or (args.smooth == "auto" and estimate):
        from physdyn.frontend import estimate_smoothing, smooth_estimate

        motion = smooth_estimate(motion, zero_lag=zero_lag)
        cutoff, beta = estimate_smoothing(zero_lag)
        kind = "zero-lag (forward and backward) " if zero_lag else ""
        print(
            f"smoothed: {kind}One-Euro filter, min cutoff {cutoff:g} Hz, beta {beta:g} "
            "(--smooth off)"
        )
    body = None
    input_frame = None
    scene_spec = args.scene
    if scene_spec is None:
        scene_spec = "auto" if fmt == "phalp" and args.camera is None else "flat"
        if scene_spec == "auto":
            print(
                "scene: auto, the floor fitted to the feet (a camera-frame track has no "
                "floor of its own; --scene flat keeps y = 0)"
            )
    if scene_spec == "auto":
        from physdyn.frontend import auto_scene, levelling

        motion, scene, fit, holds = auto_scene(motion)
        input_frame = np.linalg.inv(levelling(fit))
        print(
            f"floor fitted to the feet: normal {np.round(fit.normal, 3).tolist()}, "
            f"residual {fit.residual_rms * 1000:.1f} mm over {int(np.sum(fit.inliers))} points"
        )
        if holds:
            print(f"plants above the floor: {scene.name}")
    elif scene_spec == "floor":
        from physdyn.estimate import ground_motion

        scene = Scene.flat()
        before = motion.pelvis[:, 1].copy()
        body = subject_body(motion, mass=args.mass, height=args.height)
        motion = ground_motion(motion, body)  # a vertical shift: the same body
        shift = float(np.nanmedian(motion.pelvis[:, 1] - before))
        input_frame = np.eye(4)
        input_frame[1, 3] = -shift
        print(f"floor: the motion moved by {shift:+.3f} m along y, its feet onto y = 0")
    else:
        scene = Scene.from_spec(scene_spec, up=args.up, scale=args.scale, others=("floor", "auto"))
    config = _tilted(
        Config.load(args.config) if args.config else Config.preset(args.preset),
        args.tilt,
        from_file=args.config is not None,
        estimate=estimate,
    )
    if body is None:
        body = subject_body(motion, mass=args.mass, height=args.height)
    # A track read at a guessed focal length (the diagonal, a convention): its depths may
    # be what is wrong, which the warnings say.
    guessed = estimate and (args.focal is None or isinstance(args.focal, str))
    fixes = _scene_fixes(scene_spec, args.focal, guessed)
    depth = ", or depths read at a wrong focal length: --focal PX, the camera's own"
    depth = depth if guessed else ""
    _warn_if_implausible(motion, args.input, _world_fix(fmt, args.world, args.camera), depth)
    if scene_spec != "floor":  # there the motion was just put on the floor
        _warn_if_floating(motion, body, scene, config, args.input, fixes)
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # said below, with the command's own fixes
        warnings.simplefilter("ignore", RefineWarning)
        result = refine(
            motion,
            body=body,
            scene=scene,
            config=config,
            contacts=contacts,
            dump_failures=args.dump_failures,
        )
    elapsed = time.perf_counter() - t0
    if input_frame is not None:  # what moved the file's motion into the scene's world
        from dataclasses import replace

        result = replace(result, input_frame=input_frame)
    codes, counts = np.unique(result.status, return_counts=True)
    print(
        f"refined {result.n_frames} frames at {round(result.fps, 2):g} fps on {scene.name} with "
        f"preset '{config.name}' in {elapsed:.2f} s ({result.n_frames / elapsed:.0f} frames/s)"
    )
    for code, count in zip(codes, counts, strict=True):
        name = QPStatus.NAMES.get(int(code) & 15, "?")
        flag = " (reference interpolated)" if int(code) & 16 else ""
        print(f"  status {int(code)}: {count} frames, {name}{flag}")
    _print_support(result, scene, fixes)
    _warn_if_inside(result, scene, fixes)
    if result.reset_share > MAX_RESET_SHARE:
        print(
            f"warning: {result.reset_share:.0%} of the frames diverged from the reference and "
            "were reset to it: the result is mostly the reference, not a refinement. The scene is "
            f"probably not where the motion is ({scene.name}), or the motion jumps: {fixes}",
            file=sys.stderr,
        )
    print(f"wrote {result.save(args.out)}")  # last: a run that fails on the way writes nothing
    return 0


def _tilted(config: Any, tilt: str, from_file: bool, estimate: bool) -> Any:
    """``config`` with ``tilt_correction`` as ``--tilt`` says.

    ``auto`` turns the correction off for motion capture given with a preset: it is
    tuned on monocular estimates that lean by 12-15 deg, and on the accuracy
    benchmark's clean motion it only tilts an upright body (the CMU walk refined with
    ``default``: MPJPE 35.5 mm with it, 27.1 without; the AIST++ dance 20.0 and 14.5;
    benchmarks/RESULTS.md). A ``--config`` file keeps its own value.
    """
    from dataclasses import replace

    want = {"on": True, "off": False}.get(tilt)
    if want is None:
        if from_file or estimate or not config.tilt_correction:
            return config
        print("tilt correction: off for motion capture (--tilt on turns it on)")
        want = False
    return replace(config, tilt_correction=want)


#: Above this pelvis speed [m/s] (sprinters peak near 12), ``refine`` warns of wrong
#: units or a broken frame: the forces that follow would be meaningless.
MAX_PELVIS_SPEED = 20.0


def _world_fix(fmt: str, world: str | None, camera: str | None) -> str:
    """The other ``--world`` of a camera-frame input, for an upside-down body's warning."""
    if fmt == "movicam" or (fmt == "phalp" and camera is not None):
        used = world or ("y_up" if fmt == "movicam" else "opencv")
        return f"; try --world {'opencv' if used == 'y_up' else 'y_up'}"
    return ""


#: Share of missing frames beyond which ``refine`` warns that much of the input is gaps.
MAX_MISSING_SHARE = 0.25


def _warn_if_implausible(motion: Any, source: str, fix: str = "", depth: str = "") -> None:
    """A warning when many frames are missing, the body is upside down, or moves too fast.

    ``fix``: what to try for an upside-down body, appended to its warning; ``depth``:
    another cause of a pelvis too fast, appended to that one (a track's focal length).
    """
    import numpy as np

    from physdyn.formats._smpl import fk

    ok = ~motion.missing
    if ok.mean() < 1.0 - MAX_MISSING_SHARE:
        print(
            f"warning: {int((~ok).sum())} of {motion.n_frames} frames of {source} are missing "
            "(NaN pose or pelvis): they are refined through a reference interpolated "
            f"between the {int(ok.sum())} that are not",
            file=sys.stderr,
        )
    joints = motion.joints if motion.joints is not None else fk(motion.poses, motion.pelvis)
    up = joints[ok, 15, 1] - joints[ok, 0, 1]  # head above the pelvis [m]
    if up.size and float(np.median(up)) < 0.0:
        print(
            f"warning: the body of {source} stands upside down (the head {-np.median(up):.2f} m "
            "below the pelvis at the median): the world is not y up; a camera trajectory "
            f"in the OpenCV frame (y down) needs its world turned{fix}",
            file=sys.stderr,
        )
    if motion.n_frames < 2:
        return
    speed = np.linalg.norm(np.diff(motion.pelvis, axis=0), axis=1) * motion.fps
    if not np.any(speed > MAX_PELVIS_SPEED):  # NaN (missing frames) compares False
        return
    t = int(np.nanargmax(speed))
    print(
        f"warning: the pelvis of {source} moves at {speed[t]:.3g} m/s between frames {t} and "
        f"{t + 1}, faster than a person ({MAX_PELVIS_SPEED:g} m/s): wrong units, a wrong --fps, "
        f"or a broken frame or camera pose there{depth}",
        file=sys.stderr,
    )


def _rate_unknown(path: str, fmt: str) -> bool:
    """Whether the reader's default frame rate was used (the input stores none).

    A PHALP pickle, or a MoviCam folder without a physdyn motion file.
    """
    if fmt == "phalp":
        return True
    if fmt == "movicam":
        from physdyn.formats.movicam import motion_source

        return motion_source(path)[0] != "npz"
    return False


def _scene_fixes(scene_spec: str, focal: Any = None, guessed: bool = False) -> str:
    """What to try when the scene is not where the motion is, for the warnings.

    ``guessed``: a 4D-Humans / PHALP track read at a guessed focal length, whose depths
    follow it (``focal``, the ``--focal`` given: None for the diagonal, or a convention;
    read only when ``guessed``).
    """
    fixes = []
    if guessed:
        assumed = (
            "the video's diagonal in pixels"
            if focal in (None, "diagonal")
            else f"the stored {focal} convention, a telephoto that puts people ~100 m away"
        )
        fixes.append(
            "pass the camera's focal length, --focal PX (the track's depths assume a focal "
            f"length of {assumed})"
        )
    if scene_spec not in ("floor", "auto"):
        fixes.append("--scene floor moves the motion onto y = 0")
    if scene_spec != "auto":
        fixes.append("--scene auto fits a floor and boxes to the feet")
    fixes.append("--scene MESH passes the scene the motion was recorded in")
    return "; ".join(fixes)


#: Depth [m] of the input's feet below the scene (median of the lowest sole point) beyond
#: which the scene is taken for another floor: the benchmark's estimates sink 39-43 mm per
#: frame on average (benchmarks/RESULTS.md, the input rows' "Penetration mm").
SUNK_DEPTH = 0.15


def _mesh_hint(scene: Any, feet: Any) -> str:
    """What a mesh scene's size or place suggests when the feet are not on it, or "".

    A millimetre file spans hundreds of metres, a z-up one stands taller than it is
    wide, and a mesh placed elsewhere lies beside the motion's path.
    """
    import numpy as np

    if not scene.meshes:
        return ""
    v = np.concatenate([np.asarray(m.mesh.vertices) for m in scene.meshes])
    lo, hi = v.min(axis=0), v.max(axis=0)
    size = hi - lo
    if size.max() > 500.0:
        return (
            f"The mesh spans {size.max():.0f} m: in millimetres or centimetres? "
            "(--scale 0.001 or 0.01). "
        )
    if size[1] > 2.0 and size[1] > 2.0 * min(size[0], size[2]):
        return (
            f"The mesh is {size[1]:.1f} m tall and {min(size[0], size[2]):.1f} m across: "
            "a z-up file? (--up z). "
        )
    x, z = np.nanmedian(feet[..., 0]), np.nanmedian(feet[..., 2])
    if not (lo[0] <= x <= hi[0] and lo[2] <= z <= hi[2]):
        return (
            f"The motion's feet (x {x:.1f}, z {z:.1f} m at the median) are outside the mesh "
            f"(x {lo[0]:.1f} to {hi[0]:.1f}, z {lo[2]:.1f} to {hi[2]:.1f} m). "
        )
    return ""


def _fix_sentences(scene: Any, feet: Any, fixes: str) -> str:
    """The scene warnings' closing sentences: what the mesh suggests, then the fixes."""
    return _mesh_hint(scene, feet) + fixes[0].upper() + fixes[1:]


def _warn_if_floating(
    motion: Any, body: Any, scene: Any, config: Any, source: str, fixes: str
) -> None:
    """A warning when the input's feet stand above the scene, or deep inside it.

    The median over frames of the lowest sole point's clearance: above
    ``config.gate_distance`` a foot may not push, and the root residual carries the
    body (AIST++'s dance in ``../shared/data`` stands 0.71 m above y = 0); below
    -:data:`SUNK_DEPTH` every frame is pushed out of the surface and reset (a track
    lifted by a camera at the floor's height).
    """
    import numpy as np

    gate = config.gate_distance
    if gate is None or not config.use_scene:
        return
    ok = ~motion.missing
    feet = body.point_positions(body.q_from_smpl(motion.poses[ok], motion.pelvis[ok]))[:, 24:]
    lowest = scene.clearance(feet).min(axis=1)
    if not np.isfinite(lowest).any():
        return
    height = float(np.nanmedian(lowest))
    where = f"({scene.name}; median over frames of the lowest sole point)"
    fixes = _fix_sentences(scene, feet, fixes)
    if height > gate:
        print(
            f"warning: the feet of {source} stand {1000 * height:.0f} mm above the scene "
            f"{where}, beyond the {1000 * gate:.0f} mm within which they may push: its floor "
            f"is not the scene's. {fixes}",
            file=sys.stderr,
        )
    elif height < -SUNK_DEPTH:
        print(
            f"warning: the feet of {source} stand {-1000 * height:.0f} mm below the scene's "
            f"surface {where}: the refinement will lift them out of it frame by frame "
            f"(an estimate's feet sink by centimetres, not this): its floor is not the "
            f"scene's. {fixes}",
            file=sys.stderr,
        )


def _print_support(result: Any, scene: Any, fixes: str) -> None:
    """One line of physics diagnostics; a warning when the feet do not carry the body."""
    d = result.physics(scene)
    weight = result.body.total_mass * 9.81
    air = ""
    if d["airborne_share"] > 0:  # a body in flight has only the residual to hold it up
        air = (
            f"; in the {d['airborne_share']:.0%} of frames where no foot pushes, the force "
            f"{d['root_force_airborne']:.0f} N ({d['root_force_airborne'] / weight:.2f})"
        )
    print(
        f"physics: the feet carry {d['weight_share_mean']:.0%} of the body weight on average, "
        f"the root residual force averages {d['root_force_mean']:.0f} N "
        f"({d['root_force_mean'] / weight:.2f} body weights) and its moment "
        f"{d['root_torque_mean']:.0f} N m{air}"
    )
    from physdyn.refinement import MIN_WEIGHT_SHARE

    if d["weight_share_mean"] < MIN_WEIGHT_SHARE:
        feet = result.body.point_positions(result.q)[:, 24:]
        print(
            f"warning: the root residual, not the feet, carries most of the body weight "
            f"(feet {d['weight_share_mean']:.0%}): the scene probably misses the support "
            f"under the feet (a floor at another height, stairs, furniture, a slope). "
            f"{_fix_sentences(scene, feet, fixes)}",
            file=sys.stderr,
        )


#: How far a sole point [m] and a joint's sphere [m] may end inside the scene before
#: ``refine`` warns. The QP's rows hold the soles to within a millimetre; the joints'
#: spheres are rough, and the rows of a joint beside a riser are the height map's
#: (but the foot joints', which take the mesh's there: a foot joint's 2 cm sphere
#: lifted over a riser's edge ends up to 4 mm inside, examples/refine_on_stairs.py).
INSIDE_SOLE, INSIDE_JOINT = 0.01, 0.05


def _warn_if_inside(result: Any, scene: Any, fixes: str) -> None:
    """A warning when the result's body ends inside the scene (a wall walked through)."""
    import numpy as np

    body = result.body
    points = body.point_positions(result.q)  # (T, 28, 3): the joints, then the soles
    radius = np.concatenate([body.joint_radius, np.zeros(4)])
    limit = np.where(np.arange(28) < 24, INSIDE_JOINT, INSIDE_SOLE)
    near = scene.clearance(points) - radius < -limit  # the height map: cheap, and a superset
    if not near.any():
        return
    t, k = np.nonzero(near)
    depth = radius[k] - scene.signed_distance(points[t, k])
    deep = depth > limit[k]
    if not deep.any():
        return
    worst = int(np.argmax(np.where(deep, depth, -np.inf)))
    print(
        f"warning: in {len(np.unique(t[deep]))} frames the body ends inside the scene, deepest "
        f"{depth[worst] * 1000:.0f} mm ({body.point_names[k[worst]]}, frame {t[worst]}): the "
        "motion passes through an object of the scene, or the scene is not where the motion "
        f"is: {fixes}",
        file=sys.stderr,
    )


# --------------------------------------------------------------------------- demo
def _add_demo(sub: argparse._SubParsersAction) -> None:
    from physdyn.demo import DEMO_N_STEPS

    p = sub.add_parser(
        "demo",
        help="run the embedded example end to end (walk up stairs; viewer, plots, report)",
        description="Refine a corrupted procedural walk up a few stairs with the 'paper' preset "
        "and the chosen one, score both against the ground truth, and write result.npz, "
        "viewer.html, plots/ and report.md. Needs no data files.",
    )
    p.add_argument("-o", "--out", default="physdyn-demo", metavar="DIR", help="output folder")
    p.add_argument(
        "--preset", default="default", help="preset compared with 'paper' (default: default)"
    )
    p.add_argument("--steps", type=int, default=DEMO_N_STEPS, help="heel strikes of the walk")
    p.add_argument("--no-viewer", action="store_true", help="do not write viewer.html")


def _run_demo(args: argparse.Namespace) -> int:
    from physdyn.demo import run_demo

    if args.steps < 1:
        raise InputError("--steps", "steps", "an integer >= 1", f"{args.steps}")
    run_demo(args.out, n_steps=args.steps, preset=args.preset, viewer=not args.no_viewer)
    return 0


# -------------------------------------------------------------------------- bench
def _add_bench(sub: argparse._SubParsersAction) -> None:
    from physdyn.config import PRESETS

    p = sub.add_parser(
        "bench",
        help="time refine on this machine (the demo's walk; no data files)",
        description="Refine the demo's corrupted walk up 3 stairs, played forward and back to "
        "--frames frames at 60 fps, --repeat times; print the frames per second of the "
        "fastest and the median run, the fastest run's time per frame by stage, its QP "
        "statuses and the machine. The study against the published QP formulation is "
        "benchmarks/optimizer.py in the source tree.",
    )
    p.add_argument("--frames", type=int, default=3000, help="frames per run")
    p.add_argument("--repeat", type=int, default=3, help="runs; the fastest counts")
    p.add_argument("--preset", default="default", choices=sorted(PRESETS), help="preset")
    p.add_argument("--json", action="store_true", help="print the measurements as JSON")


def _run_bench(args: argparse.Namespace) -> int:
    import json

    from physdyn.bench import run_bench

    result = run_bench(args.frames, args.repeat, args.preset, progress=None)
    print(json.dumps(result.as_dict(), indent=2) if args.json else result.table())
    return 0


# ----------------------------------------------------------------------- registry
_COMMANDS: list[tuple[Callable[[argparse._SubParsersAction], None], str, Runner]] = [
    (_add_refine, "refine", _run_refine),
    (_add_urdf, "urdf", _run_urdf),
    (_add_scene, "scene", _run_scene),
    (_add_eval, "eval", _run_eval),
    (_add_view, "view", _run_view),
    (_add_demo, "demo", _run_demo),
    (_add_bench, "bench", _run_bench),
]


class _HelpWithDefaults(argparse.HelpFormatter):
    """``--help`` that states each option's default where its own text does not."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        silent = action.default in (None, False, argparse.SUPPRESS) or not action.option_strings
        if silent or "default" in text:
            return action.help
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, as every other error is."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``physdyn`` command."""
    from functools import partial

    from physdyn import __version__

    parser = _Parser(
        prog="physdyn",
        description="Physically plausible, scene-aware human motion from monocular estimates.",
    )
    parser.add_argument("--version", action="version", version=f"physdyn {__version__}")
    command = partial(_Parser, formatter_class=_HelpWithDefaults)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=command)  # type: ignore[call-overload]
    for add, _, _ in _COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error argparse printed (2)
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return 0
    runner = {name: run for _, name, run in _COMMANDS}[args.command]
    import warnings

    # A reader's warning is for the user, not a developer: one line, no source line.
    developer_format = warnings.formatwarning
    warnings.formatwarning = lambda message, *_, **__: f"warning: {message}\n"
    try:
        _check_outputs(args)
        return runner(args)
    except InputError as exc:
        print(f"physdyn {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"physdyn {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a disk that fills up or goes away while writing
        print(f"physdyn {args.command}: error: {exc}", file=sys.stderr)
        return 1
    finally:
        warnings.formatwarning = developer_format


#: The options that name an output, and whether each is a file or a folder.
_OUTPUTS = {
    "out": "file",
    "heightmap": "file",
    "png": "file",
    "plots": "dir",
    "dump_failures": "dir",
}
#: The suffix each output file must have, by command (None: any command), and what it holds.
_SUFFIXES = {
    ("refine", "out"): (".npz", "a physdyn result"),
    ("scene", "heightmap"): (".npz", "a height map"),
    ("view", "out"): (".html", "the viewer page"),
    ("urdf", "out"): (".urdf", "the humanoid's URDF"),
    (None, "png"): (".png", "the PNG image"),
}


def _check_outputs(args: argparse.Namespace) -> None:
    """Fail before any work when an output cannot be written.

    A refinement that runs for minutes and then meets a read-only folder, or a
    folder where a file should go, has wasted them; the folders an output needs are
    created when it is written. A file must carry the suffix of what it holds
    (:data:`_SUFFIXES`): ``-o result.txt`` would hold an ``.npz`` that no reader
    takes for one.

    Raises:
        InputError: Naming the option, the path and why it cannot be written.
    """
    import tempfile
    from pathlib import Path

    from physdyn.io import nearest_existing

    for name, kind in _OUTPUTS.items():
        path = getattr(args, name, None)
        if path is None:
            continue
        kind = "dir" if args.command == "demo" and name == "out" else kind
        flag = "--" + name.replace("_", "-")
        p = Path(path)
        if not path.strip():
            raise InputError(flag, flag, f"a {'folder' if kind == 'dir' else 'file'} path", "''")
        if kind == "file" and p.is_dir():
            raise InputError(path, flag, "a file to write", "a folder")
        suffix = _SUFFIXES.get((args.command, name)) or _SUFFIXES.get((None, name))
        if suffix is not None and p.suffix.lower() != suffix[0]:
            found = f"'{p.suffix}'" if p.suffix else "no suffix"
            raise InputError(
                path, flag, f"a name ending in {suffix[0]} for {suffix[1]}", f"{found}"
            )
        if kind == "dir" and p.exists() and not p.is_dir():
            raise InputError(path, flag, "a folder to write into", "a file")
        base = nearest_existing(p if kind == "dir" else p.parent)
        if not base.is_dir():
            raise InputError(path, flag, "a path whose folders can be created", f"{base} is a file")
        try:
            tempfile.TemporaryFile(dir=base).close()
        except OSError as exc:
            raise InputError(path, flag, "a writable folder", f"{base}: {exc.strerror}") from exc
        given_input = getattr(args, "input", None)
        if args.command == "refine" and given_input and Path(given_input).is_dir():
            folder = Path(given_input).resolve()
            if folder in p.resolve().parents:  # it would be the folder's motion next time
                raise InputError(
                    path,
                    flag,
                    f"a file outside the input folder {given_input}",
                    "a file in it (the next refine of the folder would read it as its motion)",
                )
        if kind == "file" and p.exists():
            for given in _inputs(args):
                if Path(given).exists() and p.resolve() == Path(given).resolve():
                    raise InputError(
                        path, flag, "a file other than the inputs", "an input of the command"
                    )


#: The options that name an input file (a list for eval's PRED).
_INPUTS = ("input", "result", "mesh", "pred", "gt", "reference", "contacts", "camera", "config")


def _inputs(args: argparse.Namespace) -> list[str]:
    """The input paths the command was given (``_check_outputs`` will not overwrite one)."""
    found: list[str] = []
    for name in _INPUTS:
        value = getattr(args, name, None)
        found += [str(v) for v in value] if isinstance(value, list) else [str(value)] * bool(value)
    return found


if __name__ == "__main__":
    sys.exit(main())

"""DeepMimic motion clips (``humanoid3d_*.txt``), retargeted to the SMPL skeleton.

DeepMimic (Peng et al. 2018) stores the reference motions of its 13-joint humanoid
as JSON: ``{"Loop": "wrap" | "none", "Frames": [[dt, root position (3), root
rotation (4), chest (4), neck (4), right hip (4), right knee (1), right ankle (4),
right shoulder (4), right elbow (1), left hip (4), left knee (1), left ankle (4),
left shoulder (4), left elbow (1)], ...]}``: 44 numbers per frame, seconds, metres,
quaternions (w, x, y, z) local to the parent, knees and elbows one angle [rad]
about their z axis. World and body frames: y up, x the character's forward,
z its right. ``pybullet_data/data/motions`` ships such clips (walk, run, jump ...).

Method: forward kinematics with the humanoid's joint offsets (:data:`OFFSETS`,
pybullet's ``humanoid.urdf`` scaled by its 0.25), then the retargeter shared with
the BVH reader (:func:`physdyn.formats._smpl.retarget`): each SMPL joint sits at
a DeepMimic joint or at a fixed offset in one's frame (:data:`SMPL_PLACES`). The
humanoid has no spine, collar, wrist or toe joints, so those SMPL joints move
rigidly with the root, chest, elbow and ankle: a retargeted clip has a stiff
spine and wrists by construction.

Loops: ``cycles=n`` plays a ``"wrap"`` clip n times, each copy continuing from
where the previous one ended in position and heading (as DeepMimic plays its
loops): the root of copy c is the clip's root moved by c times the clip's
horizontal displacement and turned by c times its change of heading.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError
from physdyn.formats._smpl import JointMap, retarget
from physdyn.motion import Motion

__all__ = ["ANKLE_RISE", "JOINTS", "OFFSETS", "SMPL_PLACES", "read_deepmimic"]

#: The humanoid's joints, parents first, and the number of frame values of each.
JOINTS: tuple[tuple[str, str | None, int], ...] = (
    ("root", None, 4),
    ("chest", "root", 4),
    ("neck", "chest", 4),
    ("right_hip", "root", 4),
    ("right_knee", "right_hip", 1),
    ("right_ankle", "right_knee", 4),
    ("right_shoulder", "chest", 4),
    ("right_elbow", "right_shoulder", 1),
    ("left_hip", "root", 4),
    ("left_knee", "left_hip", 1),
    ("left_ankle", "left_knee", 4),
    ("left_shoulder", "chest", 4),
    ("left_elbow", "left_shoulder", 1),
    ("right_wrist", "right_elbow", 0),
    ("left_wrist", "left_elbow", 0),
)

#: Offset of each joint from its parent in the parent's frame [m] (x forward, y up,
#: z right): pybullet_data's ``humanoid/humanoid.urdf`` joint origins times 0.25.
OFFSETS: dict[str, tuple[float, float, float]] = {
    "root": (0.0, 0.0, 0.0),
    "chest": (0.0, 0.236151, 0.0),
    "neck": (0.0, 0.223894, 0.0),
    "right_hip": (0.0, 0.0, 0.084887),
    "right_knee": (0.0, -0.421546, 0.0),
    "right_ankle": (0.0, -0.40987, 0.0),
    "right_shoulder": (-0.02405, 0.2435, 0.18311),
    "right_elbow": (0.0, -0.274788, 0.0),
    "right_wrist": (0.0, -0.258947, 0.0),
    "left_hip": (0.0, 0.0, -0.084887),
    "left_knee": (0.0, -0.421546, 0.0),
    "left_ankle": (0.0, -0.40987, 0.0),
    "left_shoulder": (-0.02405, 0.2435, -0.18311),
    "left_elbow": (0.0, -0.274788, 0.0),
    "left_wrist": (0.0, -0.258947, 0.0),
}

#: Height [m] of the SMPL ankle above the humanoid's, in the humanoid's ankle frame.
ANKLE_RISE = 0.025

#: SMPL joint -> (DeepMimic joint it moves with, offset [m] in that joint's frame).
#: The offsets put the SMPL joints where SMPL has them relative to the humanoid's
#: bones: the pelvis 9 cm above the hips, the spine joints up the chest, the collars
#: between the spine and the shoulders, the hands 8.5 cm beyond the wrists, the toe
#: joints at the ball of the foot (12 cm forward, 2 cm above the sole of the
#: humanoid's foot box, which is 5 cm deep under its ankle). The SMPL ankles sit
#: :data:`ANKLE_RISE` above the humanoid's, in its ankle frame (up the shin when the
#: foot is flat; in the shin's frame the SMPL foot bone would stretch with the
#: ankle's pitch, 1.4 cm on the walk): SMPL's foot bone drops 0.46 m per metre forward
#: and its sole is 2 cm under the toe joint, so with the toe joint 3 cm under the
#: humanoid's ankle the SMPL heel lands on the humanoid's sole only if the SMPL ankle
#: is 7.5 cm above it.
SMPL_PLACES: dict[str, tuple[str, tuple[float, float, float]]] = {
    "pelvis": ("root", (0.0, 0.09, 0.0)),
    "left_hip": ("left_hip", (0.0, 0.0, 0.0)),
    "right_hip": ("right_hip", (0.0, 0.0, 0.0)),
    "spine1": ("root", (0.0, 0.20, 0.0)),
    "left_knee": ("left_knee", (0.0, 0.0, 0.0)),
    "right_knee": ("right_knee", (0.0, 0.0, 0.0)),
    "spine2": ("chest", (0.0, 0.08, 0.0)),
    "left_ankle": ("left_ankle", (0.0, ANKLE_RISE, 0.0)),
    "right_ankle": ("right_ankle", (0.0, ANKLE_RISE, 0.0)),
    "spine3": ("chest", (0.0, 0.15, 0.0)),
    "left_foot": ("left_ankle", (0.12, -0.03, 0.0)),
    "right_foot": ("right_ankle", (0.12, -0.03, 0.0)),
    "neck": ("neck", (0.0, 0.04, 0.0)),
    "left_collar": ("chest", (-0.015, 0.215, -0.09)),
    "right_collar": ("chest", (-0.015, 0.215, 0.09)),
    "head": ("neck", (0.0, 0.11, 0.0)),
    "left_shoulder": ("left_shoulder", (0.0, 0.0, 0.0)),
    "right_shoulder": ("right_shoulder", (0.0, 0.0, 0.0)),
    "left_elbow": ("left_elbow", (0.0, 0.0, 0.0)),
    "right_elbow": ("right_elbow", (0.0, 0.0, 0.0)),
    "left_wrist": ("left_wrist", (0.0, 0.0, 0.0)),
    "right_wrist": ("right_wrist", (0.0, 0.0, 0.0)),
    "left_hand": ("left_wrist", (0.0, -0.085, 0.0)),
    "right_hand": ("right_wrist", (0.0, -0.085, 0.0)),
}

_NAMES = tuple(n for n, _, _ in JOINTS)
_WIDTH = 1 + 3 + sum(k for _, _, k in JOINTS)  # 44
_MAP: JointMap = {s: (j, j, j, 0.0) for s, (j, _) in SMPL_PLACES.items()}
_LOCAL = {s: np.asarray(off) for s, (_, off) in SMPL_PLACES.items() if any(off)}


def is_deepmimic(head: bytes) -> bool:
    """Whether a file starting with ``head`` looks like a DeepMimic clip (JSON with Frames)."""
    text = head.lstrip()
    return text.startswith(b"{") and (b'"Frames"' in text or b'"Loop"' in text)


def _load(path: Path) -> tuple[str, np.ndarray]:
    src = str(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(src, "(file)", "a DeepMimic JSON motion", repr(exc)) from exc
    if not isinstance(doc, dict) or "Frames" not in doc:
        raise InputError(src, "Frames", "a list of frames", "no Frames key")
    try:
        frames = np.asarray(doc["Frames"], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(src, "Frames", "rows of numbers", repr(exc)) from exc
    if frames.ndim != 2 or frames.shape[1] != _WIDTH or frames.shape[0] < 2:
        raise InputError(
            src,
            "Frames",
            f"at least 2 rows of {_WIDTH} numbers (humanoid3d)",
            f"shape {frames.shape}",
        )
    if not np.all(np.isfinite(frames)):
        raise InputError(src, "Frames", "finite numbers", "NaN or inf")
    loop = str(doc.get("Loop", "none"))
    return loop, frames


def _rotations(frames: np.ndarray) -> dict[str, np.ndarray]:
    """Local rotation matrices (T, 3, 3) of each joint with values in the frames."""
    out: dict[str, np.ndarray] = {}
    col = 4
    for name, _, k in JOINTS:
        if k == 4:
            w, x, y, z = frames[:, col : col + 4].T
            out[name] = Rotation.from_quat(np.stack([x, y, z, w], axis=1)).as_matrix()
        elif k == 1:
            out[name] = Rotation.from_rotvec(frames[:, col, None] * [0.0, 0.0, 1.0]).as_matrix()
        col += k
    return out


def _loop(root_pos: np.ndarray, root_rot: np.ndarray, cycles: int) -> tuple[np.ndarray, ...]:
    """Root position and rotation over ``cycles`` copies of the clip.

    Each copy but the last drops its last frame: it is the next copy's first.
    """
    fwd0, fwd1 = root_rot[0] @ [1.0, 0.0, 0.0], root_rot[-1] @ [1.0, 0.0, 0.0]
    dyaw = np.arctan2(-fwd1[2], fwd1[0]) - np.arctan2(-fwd0[2], fwd0[0])
    step = root_pos[-1] - root_pos[0]
    step[1] = 0.0
    pos, rot = [], []
    origin = np.zeros(3)
    for c in range(cycles):
        turn = Rotation.from_rotvec([0.0, c * dyaw, 0.0]).as_matrix()
        keep = slice(None) if c == cycles - 1 else slice(0, -1)
        rel = root_pos[keep] - root_pos[0] * [1.0, 0.0, 1.0]
        pos.append(origin + rel @ turn.T)
        rot.append(turn @ root_rot[keep])
        origin = origin + turn @ step
    return np.concatenate(pos), np.concatenate(rot)


def read_deepmimic(path: str | os.PathLike[str], cycles: int = 1) -> Motion:
    """Read a DeepMimic humanoid3d clip as a SMPL-24 Motion (see the module docstring).

    Args:
        path: The clip (JSON text, e.g. ``humanoid3d_run.txt``).
        cycles: Times to play a ``"wrap"`` loop (1: the frames as stored).

    Returns:
        Motion with ``poses`` (T, 24, 3) axis-angle [rad], ``pelvis`` (T, 3) [m],
        ``joints`` (T, 24, 3) [m], ``fps`` = 1 / the frames' duration, y up.

    Raises:
        InputError: Not a humanoid3d clip, uneven frame durations, or ``cycles``
            > 1 on a clip that does not loop.
    """
    path = Path(path)
    src = str(path)
    loop, frames = _load(path)
    dt = frames[:-1, 0]  # the last frame's duration is unused (often 0)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-3 * dt.mean():
        raise InputError(
            src, "Frames[:, 0]", "one frame duration [s]", f"{dt.min():g} to {dt.max():g}"
        )
    if int(cycles) != cycles or cycles < 1:
        raise InputError(src, "cycles", "a whole number >= 1", repr(cycles))
    if cycles > 1 and loop != "wrap":
        raise InputError(src, "Loop", '"wrap" to play more than one cycle', repr(loop))
    local = _rotations(frames)
    root_pos, root_rot = frames[:, 1:4], local["root"]
    if cycles > 1:
        root_pos, root_rot = _loop(root_pos, root_rot, int(cycles))
        local = {n: np.concatenate([R[:-1]] * (int(cycles) - 1) + [R]) for n, R in local.items()}
    T = root_pos.shape[0]
    W = np.empty((T, len(_NAMES), 3, 3))
    P = np.empty((T, len(_NAMES), 3))
    W0 = np.broadcast_to(np.eye(3), (len(_NAMES), 3, 3)).copy()
    P0 = np.empty((len(_NAMES), 3))
    for j, (name, parent, _) in enumerate(JOINTS):
        rot = root_rot if name == "root" else local.get(name, np.eye(3))
        if parent is None:
            W[:, j], P[:, j], P0[j] = rot, root_pos, 0.0
            continue
        p = _NAMES.index(parent)
        W[:, j] = W[:, p] @ rot
        P[:, j] = P[:, p] + W[:, p] @ np.asarray(OFFSETS[name])
        P0[j] = P0[p] + np.asarray(OFFSETS[name])
    poses, joints = retarget(W, P, (W0, P0), _NAMES, _MAP, _LOCAL)
    return Motion(poses=poses, pelvis=joints[:, 0], fps=1.0 / dt.mean(), joints=joints, source=src)

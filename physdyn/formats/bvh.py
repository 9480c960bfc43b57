"""BVH motion capture files: CMU-style reader with SMPL retargeting, and an SMPL writer.

Reading, two cases:

* A BVH with the SMPL skeleton (all 24 SMPL joint names, as :func:`write_bvh`
  writes): the local rotations are read directly, and the joints from the
  file's offsets, so a written file reads back exactly (the writer takes the
  skeleton from the motion's joints).
* Any other skeleton (CMU 31 joints: Hips, LeftHip, LeftKnee ...): retargeted.
  First the BVH world joint rotations and positions are computed from the
  channels. Each SMPL joint is placed at a BVH joint (or between two, see
  :data:`CMU_MAP`) giving ``joints`` (T, 24, 3). The SMPL world rotation of a
  joint with one child is the BVH joint's world rotation times a constant
  rest alignment (which takes the SMPL rest bone onto the BVH rest bone),
  corrected by the smallest rotation that makes the rest bone point exactly
  along the observed bone: directions match exactly, the twist about the bone
  comes from the BVH. Joints with several children (pelvis, spine3) are a
  Kabsch fit of all child directions (the SMPL and CMU rest geometries differ,
  so those bones match to a few degrees). Leaves (feet, head, hands) take the
  BVH rotation times their parent's rest alignment. ``pelvis`` is the mapped
  pelvis position. Accuracy on ``cmu_131_01_walk.bvh``: see tests/test_formats.py.

Units: ``scale`` metres per BVH unit; by default guessed from the leg length
(hip -> knee -> ankle offsets) among metres, cm, mm, inches and CMU units
(0.056444 m, i.e. 1/0.45 inch * 0.0254).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError, check_positive
from physdyn.formats._smpl import (
    JOINT_NAMES,
    JointMap,
    children,
    local_from_global,
    offsets_from_joints,
    rest_offsets,
    retarget,
)
from physdyn.io import atomic_write_text, is_number
from physdyn.motion import Motion

__all__ = ["CMU_MAP", "CMU_SCALE", "Bvh", "parse_bvh", "read_bvh", "write_bvh"]

#: Metres per CMU BVH unit.
CMU_SCALE = 0.056444

#: SMPL joint -> (BVH joint giving the rotation, a, b, w): position = lerp(pos(a), pos(b), w)
#: plus :data:`CMU_LOCAL` (in the rotation joint's frame).
CMU_MAP: JointMap = {
    "pelvis": ("Hips", "Hips", "Hips", 0.0),
    "left_hip": ("LeftHip", "LeftHip", "LeftHip", 0.0),
    "right_hip": ("RightHip", "RightHip", "RightHip", 0.0),
    "spine1": ("Chest", "Chest", "Chest", 0.0),
    "left_knee": ("LeftKnee", "LeftKnee", "LeftKnee", 0.0),
    "right_knee": ("RightKnee", "RightKnee", "RightKnee", 0.0),
    "spine2": ("Chest", "Chest", "Chest2", 0.6),
    "left_ankle": ("LeftAnkle", "LeftAnkle", "LeftAnkle", 0.0),
    "right_ankle": ("RightAnkle", "RightAnkle", "RightAnkle", 0.0),
    "spine3": ("Chest2", "Chest2", "Chest2", 0.0),
    "left_foot": ("LeftToe", "LeftToe", "LeftToe", 0.0),
    "right_foot": ("RightToe", "RightToe", "RightToe", 0.0),
    "neck": ("Neck", "Neck", "Neck", 0.0),
    "left_collar": ("LeftCollar", "Chest2", "LeftShoulder", 0.5),
    "right_collar": ("RightCollar", "Chest2", "RightShoulder", 0.5),
    "head": ("Head", "Head", "Head", 0.0),
    "left_shoulder": ("LeftShoulder", "LeftShoulder", "LeftShoulder", 0.0),
    "right_shoulder": ("RightShoulder", "RightShoulder", "RightShoulder", 0.0),
    "left_elbow": ("LeftElbow", "LeftElbow", "LeftElbow", 0.0),
    "right_elbow": ("RightElbow", "RightElbow", "RightElbow", 0.0),
    "left_wrist": ("LeftWrist", "LeftWrist", "LeftWrist", 0.0),
    "right_wrist": ("RightWrist", "RightWrist", "RightWrist", 0.0),
    "left_hand": ("lhand", "LFingers", "LFingers", 0.0),
    "right_hand": ("rhand", "RFingers", "RFingers", 0.0),
}

#: Extra offsets [CMU units] in the rotation joint's frame, so that the SMPL rest
#: bone directions out of the pelvis and spine3 match CMU's: CMU's hips sit 4 cm in
#: front of its root, SMPL's straight below the pelvis; SMPL's collars sit higher.
CMU_LOCAL: dict[str, tuple[float, float, float]] = {
    "pelvis": (0.0, 0.0, 0.71711),
    "left_collar": (0.0, 1.6, -0.6),
    "right_collar": (0.0, 1.6, -0.6),
}

_UNITS = (1.0, 0.01, 0.001, 0.0254, CMU_SCALE)


@dataclass(frozen=True, eq=False)
class Bvh:
    """A parsed BVH file (raw units).

    Attributes:
        names: Joint names (End Sites excluded), parents first.
        parents: Parent index of each joint (-1 for the root).
        offsets: (J, 3) rest offsets [BVH units].
        channels: Channel names per joint.
        frame_time: Seconds per frame.
        data: (T, C) channel values (degrees for rotations).
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    frame_time: float
    data: np.ndarray

    def world(self, data: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (T, J, 3, 3) and positions (T, J, 3) [BVH units] of the joints."""
        D = self.data if data is None else data
        T, J = D.shape[0], len(self.names)
        W = np.empty((T, J, 3, 3))
        P = np.empty((T, J, 3))
        col = 0
        for j, (p, chans) in enumerate(zip(self.parents, self.channels, strict=False)):
            pos = np.broadcast_to(self.offsets[j], (T, 3)).copy()
            rot_axes, rot_cols = "", []
            for c in chans:
                axis = c[0].upper()
                if c.lower().endswith("position"):
                    pos[:, "XYZ".index(axis)] += D[:, col]
                else:
                    rot_axes += axis
                    rot_cols.append(col)
                col += 1
            L = (
                Rotation.from_euler(rot_axes, D[:, rot_cols], degrees=True).as_matrix()
                if rot_axes
                else np.broadcast_to(np.eye(3), (T, 3, 3))
            )
            if p < 0:
                W[:, j], P[:, j] = L, pos
            else:
                W[:, j] = W[:, p] @ L
                P[:, j] = P[:, p] + np.einsum("tab,tb->ta", W[:, p], pos)
        return W, P


#: The channel names a BVH file may use (any case).
_CHANNELS = {f"{a}{kind}" for a in "XYZ" for kind in ("POSITION", "ROTATION")}


def parse_bvh(path: str | os.PathLike[str]) -> Bvh:
    """Parse a BVH file.

    Raises:
        InputError: Missing file, no HIERARCHY, malformed hierarchy or motion block.
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise InputError(src, "(file)", "an existing .bvh file", "no such file")
    text = path.read_text(errors="replace")
    tok = text.split()
    if not tok or tok[0].upper() != "HIERARCHY":
        raise InputError(src, "HIERARCHY", "a BVH file starting with HIERARCHY", repr(text[:20]))
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    stack: list[int] = []
    i = 1
    last: int | None = None
    part = "(hierarchy)"
    try:
        while tok[i].upper() != "MOTION":
            t = tok[i].upper()
            if t in ("ROOT", "JOINT"):
                names.append(tok[i + 1])
                parents.append(stack[-1] if stack else -1)
                offsets.append([0.0, 0.0, 0.0])
                channels.append(())
                last = len(names) - 1
                i += 2
            elif t == "END":
                last = -2  # an End Site: its offset is skipped
                i += 2
            elif t == "{":
                stack.append(last if last is not None else -1)
                i += 1
            elif t == "}":
                if not stack:
                    raise ValueError("a '}' that closes no '{'")
                stack.pop()
                i += 1
            elif t == "OFFSET":
                offset = [float(v) for v in tok[i + 1 : i + 4]]
                if not np.isfinite(offset).all():
                    raise ValueError(f"OFFSET {' '.join(tok[i + 1 : i + 4])}")
                if stack and stack[-1] >= 0:
                    offsets[stack[-1]] = offset
                i += 4
            elif t == "CHANNELS":
                n = int(tok[i + 1])
                chans = tuple(tok[i + 2 : i + 2 + n])
                odd = [c for c in chans if c.upper() not in _CHANNELS]
                if odd:
                    raise ValueError(f"channel {odd[0]!r} of {names[stack[-1]]}")
                channels[stack[-1]] = chans
                i += 2 + n
            else:
                raise ValueError(f"unexpected token {tok[i]!r}")
        if stack:
            raise ValueError(f"MOTION with {len(stack)} '{{' of the hierarchy not closed")
        i += 1
        part = "MOTION"
        if tok[i].rstrip(":").upper() != "FRAMES":
            raise ValueError("no 'Frames:' line")
        T = int(tok[i + 1])
        i += 2
        if tok[i].upper() != "FRAME" or tok[i + 1].upper().rstrip(":") != "TIME":
            raise ValueError("no 'Frame Time:' line")
        ft = float(tok[i + 2])
        i += 3
    except IndexError as exc:
        where = "its hierarchy: no MOTION section" if part == "(hierarchy)" else "its MOTION header"
        raise InputError(src, part, "a complete BVH file", f"the file ends in {where}") from exc
    except ValueError as exc:
        raise InputError(src, part, "a well-formed BVH file", str(exc)) from exc
    C = sum(len(c) for c in channels)
    try:
        vals = np.asarray(tok[i:], dtype=np.float64)
    except ValueError:
        k = next(j for j, v in enumerate(tok[i:]) if not is_number(v))
        raise InputError(
            src,
            "MOTION",
            "numbers",
            f"{tok[i + k]!r} in frame {k // max(C, 1)}, channel {k % max(C, 1)}",
        ) from None
    if vals.size != T * C:
        raise InputError(
            src, "MOTION", f"{T} frames x {C} channels = {T * C} values", f"{vals.size} values"
        )
    if T < 1 or ft <= 0:
        raise InputError(
            src,
            "Frames / Frame Time",
            "at least 1 frame and a positive frame time",
            f"{T} frames, frame time {ft}",
        )
    return Bvh(
        tuple(names), tuple(parents), np.asarray(offsets), tuple(channels), ft, vals.reshape(T, C)
    )


def _guess_scale(b: Bvh) -> float:
    idx = {n.lower(): k for k, n in enumerate(b.names)}
    for hip, knee, ankle in (
        ("left_hip", "left_knee", "left_ankle"),
        ("lefthip", "leftknee", "leftankle"),
        ("leftupleg", "leftleg", "leftfoot"),
    ):
        if all(n in idx for n in (hip, knee, ankle)):
            leg = np.linalg.norm(b.offsets[idx[knee]]) + np.linalg.norm(b.offsets[idx[ankle]])
            break
    else:
        return 1.0
    # The unit that makes the leg closest (in ratio) to a typical 0.8 m.
    return min(_UNITS, key=lambda u: abs(np.log(max(leg * u, 1e-12) / 0.8)))


def read_bvh(path: str | os.PathLike[str], scale: float | None = None) -> Motion:
    """Read a BVH file as a SMPL-24 Motion (see the module docstring for the method).

    Args:
        path: The ``.bvh``.
        scale: Metres per file unit; default guessed (0.056444 for CMU).

    Returns:
        Motion with ``poses``, ``pelvis``, ``joints`` (T, 24, 3) [m], ``fps = 1 / frame
        time`` as the file writes it (CMU's 0.00833333 s is 120.00005 fps; physdyn
        writes the Frame Time to full precision, so its files read back at their rate).
        A MOTION frame with a NaN/inf value is a missing frame (all NaN; a warning
        says how many).

    Raises:
        InputError: A malformed file, a non-positive ``scale``, no finite frame.
    """
    src = str(path)
    if scale is not None:
        scale = check_positive(scale, "scale", src, "a positive scale [m per file unit]")
    b = parse_bvh(path)
    bad = ~np.isfinite(b.data).all(axis=1)
    if bad.all():
        raise InputError(src, "MOTION", "a frame of finite values", "NaN/inf in every frame")
    if bad.any():
        # A NaN channel is a dropout: the frame becomes a missing frame (NaN pose and
        # pelvis) that refine interpolates, not NaN fed to the retargeting SVDs.
        warnings.warn(
            f"{src}: NaN/inf in {int(bad.sum())} of {len(bad)} MOTION frames (first: frame "
            f"{int(np.flatnonzero(bad)[0])}); they are read as missing frames",
            stacklevel=2,
        )
        b = replace(b, data=np.where(bad[:, None], 0.0, b.data))
    s = _guess_scale(b) if scale is None else scale
    W, P = b.world()
    P = P * s
    idx = {n: k for k, n in enumerate(b.names)}
    fps = 1.0 / b.frame_time
    if all(n in idx for n in JOINT_NAMES):
        k = [idx[n] for n in JOINT_NAMES]
        G = W[:, k]
        joints = P[:, k]
        poses = local_from_global(G)
        poses[bad] = joints[bad] = np.nan
        return Motion(poses=poses, pelvis=joints[:, 0], fps=fps, joints=joints, source=src)
    missing = sorted({n for v in CMU_MAP.values() for n in v[:3]} - set(idx))
    if missing:
        raise InputError(
            src,
            "(joints)",
            "the SMPL joint names or the CMU skeleton (Hips, LeftHip, LeftKnee, ...)",
            f"missing {missing[:5]}",
        )

    W0, P0 = b.world(np.zeros((1, b.data.shape[1])))
    local = {n: s * np.asarray(v) for n, v in CMU_LOCAL.items()}
    poses, joints = retarget(W, P, (W0[0], P0[0] * s), b.names, CMU_MAP, local)
    poses[bad] = joints[bad] = np.nan
    return Motion(poses=poses, pelvis=joints[:, 0], fps=fps, joints=joints, source=src)


def write_bvh(
    path: str | os.PathLike[str],
    motion: Motion,
    offsets: np.ndarray | None = None,
    units_per_metre: float = 1.0,
    order: str = "ZYX",
) -> Path:
    """Write a Motion as a BVH file with the SMPL 24-joint skeleton.

    Args:
        path: Output ``.bvh``.
        motion: The motion (poses, pelvis).
        offsets: (24, 3) rest offsets [m]; default the skeleton of ``motion.joints``
            (:func:`~physdyn.formats._smpl.offsets_from_joints`: a refined result's
            body, so the file reads back with its joints), else the neutral SMPL.
        units_per_metre: File units per metre (1 = metres, 100 = centimetres).
        order: Rotation channel order, ``"ZYX"`` or ``"XYZ"`` (intrinsic, as BVH reads them).

    Returns:
        The written path. Root: 6 channels (position = pelvis, then rotation);
        other joints: 3 rotation channels, degrees.
    """
    if order not in ("ZYX", "XYZ", "ZXY", "YXZ", "YZX", "XZY"):
        raise InputError("write_bvh", "order", "a permutation of XYZ", repr(order))
    units_per_metre = check_positive(units_per_metre, "units_per_metre", "write_bvh")
    if offsets is not None:
        off = np.asarray(offsets, dtype=np.float64)
    elif motion.joints is not None and not np.isnan(motion.joints).all():
        off = offsets_from_joints(motion.poses, motion.joints)
    else:
        off = rest_offsets()
    off = off * units_per_metre
    rot_ch = " ".join(f"{a}rotation" for a in order)
    lines = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        ind = "\t" * depth
        o = np.zeros(3) if j == 0 else off[j]
        lines.append(f"{ind}{'ROOT' if j == 0 else 'JOINT'} {JOINT_NAMES[j]}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}\tOFFSET {o[0]:.8f} {o[1]:.8f} {o[2]:.8f}")
        if j == 0:
            lines.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition {rot_ch}")
        else:
            lines.append(f"{ind}\tCHANNELS 3 {rot_ch}")
        kids = children(j)
        for k in kids:
            emit(k, depth + 1)
        if not kids:
            e = 0.5 * off[j]
            lines.extend(
                [
                    f"{ind}\tEnd Site",
                    f"{ind}\t{{",
                    f"{ind}\t\tOFFSET {e[0]:.8f} {e[1]:.8f} {e[2]:.8f}",
                    f"{ind}\t}}",
                ]
            )
        lines.append(f"{ind}}}")

    emit(0, 0)
    # Depth-first order of the hierarchy = channel order in the MOTION block.
    dfs: list[int] = []

    def walk(j: int) -> None:
        dfs.append(j)
        for k in children(j):
            walk(k)

    walk(0)
    T = motion.n_frames
    R = Rotation.from_rotvec(motion.poses.reshape(-1, 3))
    eul = R.as_euler(order, degrees=True).reshape(T, 24, 3)
    lines += ["MOTION", f"Frames: {T}", f"Frame Time: {1.0 / motion.fps!r}"]
    pos = motion.pelvis * units_per_metre
    for t in range(T):
        row = [*pos[t], *np.concatenate([eul[t, j] for j in dfs])]
        lines.append(" ".join(f"{v:.10f}" for v in row))
    return atomic_write_text(path, "\n".join(lines) + "\n")

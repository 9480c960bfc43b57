"""SMPL's 24-joint tree: names, parents, rest offsets, and scaling to a subject.

The rest pose is SMPL's T-pose with betas = 0 (the "neutral" model), in the SMPL
canonical frame: y up, z forward (the subject faces +z), +x the subject's left.
In this rest pose every joint frame is aligned with the world, so an SMPL local
rotation is exactly the rotation of that joint's frame relative to its parent.

Numbers come from ``physdyn/data/smpl24_neutral.json`` (derived from the SMPL body
model as published in MIT/BSD repositories; the SMPL model itself is not shipped).

Height convention: the stature of a skeleton is its rest-pose "joint stature"
(head joint height above the foot joints) times :data:`STATURE_PER_JOINT_STATURE`,
a constant chosen so that the neutral skeleton is 1.70 m tall (the DESIGN.md
default subject).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cache
from importlib import resources

import numpy as np

from physdyn.errors import InputError, check_shape

__all__ = [
    "FOOT_POINT_NAMES",
    "JOINT_NAMES",
    "NEUTRAL_HEIGHT",
    "N_JOINTS",
    "PARENTS",
    "STATURE_PER_JOINT_STATURE",
    "TOE_DROP",
    "Skeleton",
]

N_JOINTS = 24

#: Contact points on the soles, in the (T, 4) contact-label order of DESIGN.md §2.
FOOT_POINT_NAMES: tuple[str, ...] = ("left_heel", "left_toe", "right_heel", "right_toe")

#: The SMPL foot joint sits about 2 cm above the sole (neutral size) [m].
TOE_DROP = 0.02

#: Stature of the neutral skeleton [m].
NEUTRAL_HEIGHT = 1.70


@cache
def _data() -> dict:
    text = resources.files("physdyn").joinpath("data/smpl24_neutral.json").read_text()
    return json.loads(text)


JOINT_NAMES: tuple[str, ...] = tuple(_data()["joint_names"])
PARENTS: tuple[int, ...] = tuple(int(p) for p in _data()["parents"])
_REST_NEUTRAL = np.asarray(_data()["rest_joints_neutral"], dtype=np.float64)

# Pairs (left, right) of joint indices whose bones are made symmetric.
_LEFT = [i for i, n in enumerate(JOINT_NAMES) if n.startswith("left_")]
_MIRROR = {i: JOINT_NAMES.index("right_" + JOINT_NAMES[i][5:]) for i in _LEFT}


def _joint_stature(rest_joints: np.ndarray) -> float:
    """Head joint height above the foot joints in the rest pose [m]."""
    head = rest_joints[JOINT_NAMES.index("head"), 1]
    feet = rest_joints[[JOINT_NAMES.index("left_foot"), JOINT_NAMES.index("right_foot")], 1]
    return float(head - feet.mean())


#: Stature / joint stature for the neutral skeleton (the head top lies above the head joint).
STATURE_PER_JOINT_STATURE = NEUTRAL_HEIGHT / _joint_stature(_REST_NEUTRAL)


@dataclass(frozen=True, eq=False)
class Skeleton:
    """An SMPL-topology skeleton in its rest (T-) pose.

    Attributes:
        rest_joints: (24, 3) absolute rest joint positions [m], SMPL frame.
        scale: Uniform size factor relative to the neutral skeleton (1.0 = neutral);
            for a skeleton fitted to joints it is the ratio of statures.
    """

    rest_joints: np.ndarray
    scale: float = 1.0
    names: tuple[str, ...] = field(default=JOINT_NAMES, repr=False)
    parents: tuple[int, ...] = field(default=PARENTS, repr=False)

    def __post_init__(self) -> None:
        rest = check_shape(self.rest_joints, (N_JOINTS, 3), "rest_joints", "Skeleton")
        bones = np.linalg.norm(_offsets(rest)[1:], axis=1)
        if bones.min() <= 1e-3:  # a degenerate segment has no inertia to build a body from
            bad = JOINT_NAMES[int(np.argmin(bones)) + 1]
            raise InputError(
                "Skeleton", "rest_joints", "bones longer than 1 mm", f"{bones.min():.2g} m to {bad}"
            )
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise InputError("Skeleton", "scale", "a positive size factor", f"{self.scale}")
        rest.setflags(write=False)
        object.__setattr__(self, "rest_joints", rest)

    # ------------------------------------------------------------------ builders
    @classmethod
    def neutral(cls) -> Skeleton:
        """SMPL's neutral skeleton (betas = 0) at its own size, 1.70 m."""
        return cls(_REST_NEUTRAL.copy(), 1.0)

    @classmethod
    def from_height(cls, height: float) -> Skeleton:
        """The neutral skeleton scaled uniformly to a stature ``height`` [m].

        Raises:
            InputError: If ``height`` is not a positive finite number.
        """
        h = _positive(height, "height")
        s = h / NEUTRAL_HEIGHT
        return cls(_REST_NEUTRAL * s, s)

    @classmethod
    def from_joints(cls, joints: np.ndarray, source: str = "joints") -> Skeleton:
        """Fit bone lengths to an estimator's 3D joints.

        Each bone keeps the direction of the neutral rest offset; its length is the
        median over frames of the measured parent-child distance, averaged between
        the left and right sides so the skeleton is symmetric. The rest pelvis
        position scales with the stature.

        Args:
            joints: (T, 24, 3) or (24, 3) joint positions [m], SMPL order, any frame.
            source: Name of the input for error messages.

        Raises:
            InputError: On a wrong shape, NaN, or a bone of zero length.
        """
        j = np.asarray(joints, dtype=np.float64)
        if j.ndim == 2:
            j = j[None]
        j = check_shape(j, (None, N_JOINTS, 3), "joints", source)
        par = np.asarray(PARENTS[1:])
        lengths = np.median(np.linalg.norm(j[:, 1:] - j[:, par], axis=-1), axis=0)  # (23,)
        lengths = np.concatenate([[0.0], lengths])
        for left, right in _MIRROR.items():
            lengths[left] = lengths[right] = 0.5 * (lengths[left] + lengths[right])
        if np.any(lengths[1:] <= 1e-6):
            bad = JOINT_NAMES[int(np.argmin(lengths[1:])) + 1]
            raise InputError(
                source, "joints", "bones of non-zero length", f"a zero-length bone to {bad}"
            )
        neutral_off = _offsets(_REST_NEUTRAL)
        unit = neutral_off / np.maximum(np.linalg.norm(neutral_off, axis=1, keepdims=True), 1e-12)
        off = unit * lengths[:, None]
        rest = _positions(off)
        scale = _joint_stature(rest) / _joint_stature(_REST_NEUTRAL)
        off[0] = _REST_NEUTRAL[0] * scale
        return cls(_positions(off), scale)

    # ---------------------------------------------------------------- properties
    @property
    def offsets(self) -> np.ndarray:
        """(24, 3) rest offset of each joint from its parent [m]; row 0 is the pelvis."""
        return _offsets(self.rest_joints)

    @property
    def height(self) -> float:
        """Stature of the subject [m] (see the module docstring for the convention)."""
        return _joint_stature(self.rest_joints) * STATURE_PER_JOINT_STATURE

    @property
    def toe_drop(self) -> float:
        """Height of the foot joints above the sole [m]."""
        return TOE_DROP * self.scale

    @property
    def sole_height(self) -> float:
        """Y of the sole in the rest pose [m] (SMPL frame)."""
        feet = [JOINT_NAMES.index("left_foot"), JOINT_NAMES.index("right_foot")]
        return float(self.rest_joints[feet, 1].mean() - self.toe_drop)

    def bone_lengths(self) -> np.ndarray:
        """(24,) length of the bone from each joint's parent [m]; 0 for the pelvis."""
        out = np.linalg.norm(self.offsets, axis=1)
        out[0] = 0.0
        return out

    def index(self, name: str) -> int:
        """Index of a joint by name.

        Raises:
            InputError: For an unknown name.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise InputError(
                "Skeleton", "joint name", f"one of {', '.join(self.names)}", repr(name)
            ) from None


def _offsets(rest: np.ndarray) -> np.ndarray:
    off = rest.copy()
    off[1:] -= rest[list(PARENTS[1:])]
    return off


def _positions(offsets: np.ndarray) -> np.ndarray:
    pos = offsets.copy()
    for i in range(1, N_JOINTS):  # parents precede children in SMPL order
        pos[i] += pos[PARENTS[i]]
    return pos


def _positive(value: float, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError("Humanoid", name, "a positive number", repr(value)) from None
    if not np.isfinite(v) or v <= 0:
        raise InputError("Humanoid", name, "a positive number", repr(value))
    return v

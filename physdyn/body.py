"""The humanoid: segment masses, inertias and capsules on SMPL's skeleton.

Mass distribution (de Leva 1996, "Adjustments to Zatsiorsky-Seluyanov's segment
inertia parameters", J. Biomech. 29(9)), percent of body mass:

============  =====  ======  =============================================
segment       male   female  SMPL links that carry it
============  =====  ======  =============================================
head + neck    6.94   6.68   neck 25 %, head 75 %
trunk         43.46  42.57   lower trunk -> pelvis; middle trunk -> spine1,
                             spine2 (half each); upper trunk -> spine3 60 %,
                             each collar 20 %
upper arm      2.71   2.55   shoulder
forearm        1.62   1.38   elbow
hand           0.61   0.56   wrist 50 % (palm), hand 50 % (fingers)
thigh         14.16  14.78   hip
shank          4.33   4.81   knee
foot           1.37   1.29   ankle 75 % (hind- and mid-foot), foot 25 % (toes)
============  =====  ======  =============================================

The trunk split uses de Leva's own sub-segments (lower / middle / upper trunk:
male 11.17 / 16.33 / 15.96 %, female 12.47 / 14.65 / 15.45 %). ``gender="neutral"``
averages the male and female tables. Fractions are normalised so the total mass
is exactly the subject's.

Each link is a solid of uniform density: a box for the four trunk links, a
capsule along the bone for every other link, sized by the skeleton (radii are
those of an average adult at 1.70 m and scale with the stature). Its inertia is
that solid's, for the link's mass.

Every SMPL joint is a Pinocchio frame of the same name; ``left_heel`` and
``right_heel`` lie on the sole straight under the ankle, ``left_toe`` and
``right_toe`` :data:`~physdyn.skeleton.TOE_DROP` (2 cm at neutral size) under the
foot joint, as DESIGN.md §5 asks.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError, check_finite, check_shape
from physdyn.motion import _rotvec_from_matrices, check_subject
from physdyn.skeleton import FOOT_POINT_NAMES, JOINT_NAMES, N_JOINTS, PARENTS, Skeleton, _positive

__all__ = ["GRAVITY", "PIN_ORDER", "Humanoid", "Segment"]

Gender = Literal["neutral", "male", "female"]

#: World gravity [m/s^2], y up.
GRAVITY = np.array([0.0, -9.81, 0.0])

# de Leva 1996, percent of body mass: (male, female).
_DE_LEVA = {
    "head": (6.94, 6.68),
    "lower_trunk": (11.17, 12.47),
    "middle_trunk": (16.33, 14.65),
    "upper_trunk": (15.96, 15.45),
    "upper_arm": (2.71, 2.55),
    "forearm": (1.62, 1.38),
    "hand": (0.61, 0.56),
    "thigh": (14.16, 14.78),
    "shank": (4.33, 4.81),
    "foot": (1.37, 1.29),
}

# SMPL link -> (de Leva segment, share of it).
_LINK_SHARE: dict[str, tuple[str, float]] = {
    "pelvis": ("lower_trunk", 1.0),
    "spine1": ("middle_trunk", 0.5),
    "spine2": ("middle_trunk", 0.5),
    "spine3": ("upper_trunk", 0.6),
    "left_collar": ("upper_trunk", 0.2),
    "right_collar": ("upper_trunk", 0.2),
    "neck": ("head", 0.25),
    "head": ("head", 0.75),
    "left_shoulder": ("upper_arm", 1.0),
    "right_shoulder": ("upper_arm", 1.0),
    "left_elbow": ("forearm", 1.0),
    "right_elbow": ("forearm", 1.0),
    "left_wrist": ("hand", 0.5),
    "right_wrist": ("hand", 0.5),
    "left_hand": ("hand", 0.5),
    "right_hand": ("hand", 0.5),
    "left_hip": ("thigh", 1.0),
    "right_hip": ("thigh", 1.0),
    "left_knee": ("shank", 1.0),
    "right_knee": ("shank", 1.0),
    "left_ankle": ("foot", 0.75),
    "right_ankle": ("foot", 0.75),
    "left_foot": ("foot", 0.25),
    "right_foot": ("foot", 0.25),
}

# Capsule radii at 1.70 m [m]; box (width x, depth z) for trunk links.
_RADIUS = {
    "collar": 0.05,
    "neck": 0.05,
    "head": 0.09,
    "shoulder": 0.045,
    "elbow": 0.037,
    "wrist": 0.03,
    "hand": 0.025,
    "hip": 0.07,
    "knee": 0.05,
    "ankle": 0.04,
    "foot": 0.025,
}
_TRUNK_BOX = {
    "pelvis": (0.28, 0.20),
    "spine1": (0.28, 0.20),
    "spine2": (0.30, 0.20),
    "spine3": (0.32, 0.20),
}
# Distance from a joint centre to the body surface [m] at 1.70 m (for collision rows).
_JOINT_RADIUS = {
    "pelvis": 0.10,
    "spine1": 0.10,
    "spine2": 0.10,
    "spine3": 0.10,
    "neck": 0.05,
    "head": 0.09,
    "collar": 0.05,
    "shoulder": 0.045,
    "elbow": 0.037,
    "wrist": 0.03,
    "hand": 0.025,
    "hip": 0.07,
    "knee": 0.05,
    "ankle": 0.05,
    "foot": 0.02,
}

# Human range of motion [deg] per URDF axis (x, y, z) for the left side; the right
# side mirrors y and z. Used only as URDF joint limits (the dynamics model has
# none). Broad on purpose: a ball joint split into three hinges cannot express a
# cone limit exactly.
_ROM = {
    "hip": ((-125, 30), (-45, 45), (-30, 60)),
    "knee": ((-5, 150), (-20, 20), (-20, 20)),
    "ankle": ((-50, 30), (-35, 35), (-30, 30)),
    "foot": ((-40, 40), (-10, 10), (-10, 10)),
    "spine": ((-40, 40), (-40, 40), (-35, 35)),
    "neck": ((-60, 60), (-70, 70), (-50, 50)),
    "head": ((-40, 40), (-40, 40), (-30, 30)),
    "collar": ((-20, 20), (-30, 30), (-30, 30)),
    "shoulder": ((-90, 90), (-120, 120), (-100, 100)),
    "elbow": ((-20, 20), (-150, 5), (-90, 90)),
    "wrist": ((-80, 80), (-70, 70), (-40, 40)),
    "hand": ((-30, 30), (-30, 30), (-30, 30)),
}


def _depth_first(root: int = 0) -> tuple[int, ...]:
    children = [[c for c in range(N_JOINTS) if PARENTS[c] == i] for i in range(N_JOINTS)]
    order, stack = [], [root]
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(children[i]))
    return tuple(order)


#: SMPL joint indices in the order they are added to the Pinocchio model (depth-first).
PIN_ORDER: tuple[int, ...] = _depth_first()


def _kind(name: str) -> str:
    """'left_knee' -> 'knee', 'spine2' -> 'spine2'."""
    return name.split("_", 1)[1] if name.startswith(("left_", "right_")) else name


@dataclass(frozen=True, eq=False)
class Segment:
    """One rigid link: the body part carried by an SMPL joint.

    Geometry and mass properties are expressed in the joint's frame (aligned with
    the world in the rest pose, origin at the joint).

    Attributes:
        name: The SMPL joint that carries the link.
        joint: Its index in SMPL order.
        shape: ``"capsule"`` (``p0``, ``p1``, ``radius``) or ``"box"`` (``center``, ``size``).
        p0: (3,) first end of the capsule axis [m].
        p1: (3,) second end [m].
        radius: Capsule radius [m] (half the smallest box side for a box).
        center: (3,) box centre [m] (capsule midpoint for a capsule).
        size: (3,) box side lengths [m] (zeros for a capsule).
        mass: [kg].
        inertia: (3, 3) inertia about the centre of mass [kg m^2].
    """

    name: str
    joint: int
    shape: str
    p0: np.ndarray
    p1: np.ndarray
    radius: float
    center: np.ndarray
    size: np.ndarray
    mass: float
    inertia: np.ndarray

    @property
    def com(self) -> np.ndarray:
        """(3,) centre of mass in the joint frame [m]."""
        return self.center


def capsule_inertia(mass: float, p0: np.ndarray, p1: np.ndarray, radius: float) -> np.ndarray:
    """Inertia (3, 3) about the centre of a solid capsule [kg m^2].

    With cylinder length L, radius r, cylinder mass m_c and hemispheres mass m_h
    (shares of the volumes pi r^2 L and 4/3 pi r^3):
    I_axis = m_c r^2/2 + m_h 2r^2/5,
    I_perp = m_c (r^2/4 + L^2/12) + m_h (2r^2/5 + L^2/4 + 3Lr/8).
    """
    axis = np.asarray(p1, float) - np.asarray(p0, float)
    L = float(np.linalg.norm(axis))
    u = axis / L if L > 1e-12 else np.array([0.0, 1.0, 0.0])
    r = float(radius)
    v_c, v_h = np.pi * r**2 * L, 4.0 / 3.0 * np.pi * r**3
    m_c, m_h = mass * v_c / (v_c + v_h), mass * v_h / (v_c + v_h)
    i_ax = m_c * r**2 / 2 + m_h * 2 * r**2 / 5
    i_pp = m_c * (r**2 / 4 + L**2 / 12) + m_h * (2 * r**2 / 5 + L**2 / 4 + 3 * L * r / 8)
    uu = np.outer(u, u)
    return i_pp * (np.eye(3) - uu) + i_ax * uu


def box_inertia(mass: float, size: np.ndarray) -> np.ndarray:
    """Inertia (3, 3) about the centre of a solid box with sides ``size`` [kg m^2]."""
    a, b, c = np.asarray(size, float)
    return mass / 12.0 * np.diag([b**2 + c**2, a**2 + c**2, a**2 + b**2])


def _mass_fractions(gender: Gender) -> np.ndarray:
    col = {"male": [0], "female": [1], "neutral": [0, 1]}[gender]
    frac = np.array(
        [
            np.mean([_DE_LEVA[_LINK_SHARE[n][0]][c] for c in col]) * _LINK_SHARE[n][1]
            for n in JOINT_NAMES
        ]
    )
    return frac / frac.sum()


class Humanoid:
    """A human body on SMPL's skeleton, with real masses and inertias.

    Args:
        skeleton: The subject's skeleton (stature in
            :data:`physdyn.motion.STATURE_RANGE`, 0.5-2.5 m).
        mass: Total body mass [kg], in :data:`physdyn.motion.MASS_RANGE` (5-400 kg).
        gender: Which de Leva table: ``"male"``, ``"female"`` or ``"neutral"`` (their mean).

    Raises:
        InputError: A gender not in the list, or a stature or mass out of its range.

    The dynamics model (:attr:`model`) has a free-flyer root at the pelvis
    (q = [x y z qx qy qz qw]) and one spherical joint (quaternion, 3 DoF) per
    other SMPL joint: nq = 99, nv = 75. Pinocchio needs every subtree's
    velocities to be contiguous, so joints are added depth-first
    (:data:`PIN_ORDER`), not in SMPL order: use :attr:`q_slices` and
    :attr:`v_slices` (or :meth:`q_from_smpl`) rather than hand-written offsets.
    """

    def __init__(self, skeleton: Skeleton, mass: float = 70.0, gender: Gender = "neutral") -> None:
        if gender not in ("neutral", "male", "female"):
            raise InputError("Humanoid", "gender", "'neutral', 'male' or 'female'", repr(gender))
        # A stature or mass outside the human range is almost surely in other units
        # (centimetres, grams): refused as Motion refuses it.
        check_subject("height", skeleton.height, "Humanoid")
        self.skeleton = skeleton
        self.mass = check_subject("mass", mass, "Humanoid")
        self.gender: Gender = gender

    # -------------------------------------------------------------- builders
    @classmethod
    def default(cls, mass: float = 70.0, gender: Gender = "neutral") -> Humanoid:
        """SMPL's neutral skeleton at its own size (1.70 m), 70 kg by default."""
        return cls(Skeleton.neutral(), mass, gender)

    @classmethod
    def from_height(
        cls, height: float = 1.70, mass: float = 70.0, gender: Gender = "neutral"
    ) -> Humanoid:
        """The neutral skeleton scaled to ``height`` [m], with ``mass`` [kg]."""
        return cls(Skeleton.from_height(height), mass, gender)

    @classmethod
    def from_joints(
        cls,
        joints: np.ndarray,
        mass: float = 70.0,
        gender: Gender = "neutral",
        source: str = "joints",
    ) -> Humanoid:
        """Bone lengths measured from an estimator's joints (T, 24, 3) [m] (median, symmetric)."""
        return cls(Skeleton.from_joints(joints, source=source), mass, gender)

    @classmethod
    def from_rest_joints(
        cls, rest_joints: np.ndarray, scale: float, mass: float, gender: Gender = "neutral"
    ) -> Humanoid:
        """Rebuild a body from its skeleton's rest joints (24, 3) [m] (as saved in a result)."""
        return cls(Skeleton(rest_joints, float(scale)), mass, gender)

    # ------------------------------------------------------------ properties
    @property
    def height(self) -> float:
        """Stature [m]."""
        return self.skeleton.height

    @property
    def total_mass(self) -> float:
        """Total mass of the dynamics model [kg] (equals the subject's mass)."""
        return float(sum(s.mass for s in self.segments))

    @property
    def point_names(self) -> tuple[str, ...]:
        """The 28 named points: the 24 SMPL joints, then the 4 foot contact points."""
        return JOINT_NAMES + FOOT_POINT_NAMES

    @cached_property
    def joint_radius(self) -> np.ndarray:
        """(24,) distance from each joint centre to the body surface [m]."""
        s = self.skeleton.scale
        return np.array([_JOINT_RADIUS[_kind(n)] * s for n in JOINT_NAMES])

    @cached_property
    def foot_point_offsets(self) -> dict[str, tuple[int, np.ndarray]]:
        """Foot point name -> (SMPL joint it is fixed to, (3,) offset in that joint's frame [m])."""
        sk = self.skeleton
        out: dict[str, tuple[int, np.ndarray]] = {}
        for side in ("left", "right"):
            ankle, foot = sk.index(f"{side}_ankle"), sk.index(f"{side}_foot")
            heel_drop = sk.rest_joints[ankle, 1] - sk.sole_height
            out[f"{side}_heel"] = (ankle, np.array([0.0, -heel_drop, 0.0]))
            out[f"{side}_toe"] = (foot, np.array([0.0, -sk.toe_drop, 0.0]))
        return {n: out[n] for n in FOOT_POINT_NAMES}

    @cached_property
    def segments(self) -> tuple[Segment, ...]:
        """The 24 links in SMPL order, geometry and inertia in each joint's frame."""
        sk = self.skeleton
        J, s = sk.rest_joints, sk.scale
        masses = _mass_fractions(self.gender) * self.mass
        children = {i: [c for c in range(N_JOINTS) if PARENTS[c] == i] for i in range(N_JOINTS)}
        sole = sk.sole_height
        segs = []
        for i, name in enumerate(JOINT_NAMES):
            kind = _kind(name)
            o = J[i]
            if name in _TRUNK_BOX:
                w, d = (x * s for x in _TRUNK_BOX[name])
                if name == "pelvis":
                    hips = J[[sk.index("left_hip"), sk.index("right_hip")], 1].mean()
                    y0, y1 = hips - _RADIUS["hip"] * s, J[sk.index("spine1"), 1]
                else:
                    y0, y1 = o[1], J[children[i][0], 1]  # spine -> next spine / neck
                center = np.array([o[0], 0.5 * (y0 + y1), o[2]]) - o
                size = np.array([w, y1 - y0, d])
                segs.append(
                    Segment(
                        name,
                        i,
                        "box",
                        center - [0, size[1] / 2, 0],
                        center + [0, size[1] / 2, 0],
                        min(w, d) / 2,
                        center,
                        size,
                        masses[i],
                        box_inertia(masses[i], size),
                    )
                )
                continue
            r = _RADIUS[kind] * s
            if kind == "head":
                p0, p1 = o + [0, 0, 0.01 * s], o + [0, 0.093 * s, 0.01 * s]
            elif kind == "ankle":
                foot = J[children[i][0]]
                p0 = np.array([o[0], sole + r, o[2] - 0.04 * s])
                p1 = np.array([foot[0], sole + r, foot[2]])
            elif kind == "foot":
                p0 = np.array([o[0], sole + r, o[2]])
                p1 = p0 + [0, 0, 0.05 * s]
            elif kind == "hand":
                d = o - J[PARENTS[i]]
                p0, p1 = o, o + 0.08 * s * d / np.linalg.norm(d)
            else:
                p0, p1 = o, J[children[i][0]]
            p0, p1 = np.asarray(p0, float) - o, np.asarray(p1, float) - o
            segs.append(
                Segment(
                    name,
                    i,
                    "capsule",
                    p0,
                    p1,
                    r,
                    0.5 * (p0 + p1),
                    np.zeros(3),
                    masses[i],
                    capsule_inertia(masses[i], p0, p1, r),
                )
            )
        return tuple(segs)

    # ------------------------------------------------------- dynamics model
    @cached_property
    def model(self) -> pin.Model:
        """Pinocchio model: free-flyer pelvis + 23 spherical joints (nq 99, nv 75), y-up gravity."""
        model = pin.Model()
        model.name = "physdyn_humanoid"
        model.gravity = pin.Motion(np.concatenate([GRAVITY, np.zeros(3)]))
        offsets = self.skeleton.offsets
        jids = [0] * N_JOINTS
        for i in PIN_ORDER:
            name = JOINT_NAMES[i]
            if i == 0:
                jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), name)
            else:
                jid = model.addJoint(
                    jids[PARENTS[i]],
                    pin.JointModelSpherical(),
                    pin.SE3(np.eye(3), offsets[i]),
                    name,
                )
            seg = self.segments[i]
            model.appendBodyToJoint(
                jid, pin.Inertia(seg.mass, seg.com, seg.inertia), pin.SE3.Identity()
            )
            jids[i] = jid
        for i, name in enumerate(JOINT_NAMES):  # frames in SMPL order
            model.addFrame(pin.Frame(name, jids[i], pin.SE3.Identity(), pin.FrameType.JOINT))
        for pname, (j, off) in self.foot_point_offsets.items():
            model.addFrame(
                pin.Frame(pname, jids[j], pin.SE3(np.eye(3), off), pin.FrameType.OP_FRAME)
            )
        return model

    @cached_property
    def q_slices(self) -> np.ndarray:
        """(24, 4) indices into q of each SMPL joint's quaternion (xyzw); row 0 is the root's."""
        return self._rotation_indices("idx_q", 4)

    @cached_property
    def v_slices(self) -> np.ndarray:
        """(24, 3) indices into v of each SMPL joint's local angular velocity; row 0: root."""
        return self._rotation_indices("idx_v", 3)

    def _rotation_indices(self, attr: str, size: int) -> np.ndarray:
        # The free-flyer's rotation follows its 3 translation coordinates.
        model = self.model
        start = [getattr(model.joints[model.getJointId(n)], attr) for n in JOINT_NAMES]
        start[0] += 3
        return np.array(start)[:, None] + np.arange(size)

    def dynamics(self) -> Dynamics:
        """A :class:`~physdyn.dynamics.Dynamics` on this body's 28 named points."""
        return Dynamics(self.model, self.point_names)

    # ------------------------------------------------------ pose conversion
    @property
    def pelvis_rest(self) -> np.ndarray:
        """(3,) rest pelvis position J0 [m]: ``pelvis = transl + J0`` (SMPL ``transl``)."""
        return self.skeleton.rest_joints[0].copy()

    def q_from_smpl(
        self,
        poses: np.ndarray,
        pelvis: np.ndarray | None = None,
        transl: np.ndarray | None = None,
    ) -> np.ndarray:
        """Configurations from SMPL poses.

        Args:
            poses: (T, 24, 3) axis-angle [rad] or (T, 24, 3, 3) rotation matrices,
                SMPL joint order, joint 0 global; a single frame (24, 3) or (24, 3, 3) too.
            pelvis: (T, 3) world pelvis joint position [m].
            transl: (T, 3) SMPL ``transl`` [m] instead of ``pelvis`` (pelvis = transl + J0).

        Returns:
            (T, 99) configurations (or (99,) for a single frame), quaternions xyzw.

        Raises:
            InputError: Wrong shapes, NaN, a matrix that is not a rotation (det <= 0),
                or not exactly one of ``pelvis`` and ``transl``.
        """
        poses = np.asarray(poses, dtype=np.float64)
        single = poses.ndim == 2 or (
            poses.ndim == 3 and poses.shape[-2:] == (3, 3) and poses.shape[0] == N_JOINTS
        )
        if single:
            poses = poses[None]
        if poses.ndim == 4 and poses.shape[1:] == (N_JOINTS, 3, 3):
            rotvec = _rotvec_from_matrices(
                check_shape(poses, (None, N_JOINTS, 3, 3), "poses"), "q_from_smpl"
            )
            check_finite(rotvec, "poses", "q_from_smpl")
            rot = Rotation.from_rotvec(rotvec.reshape(-1, 3))
        else:
            rot = Rotation.from_rotvec(
                check_shape(poses, (None, N_JOINTS, 3), "poses").reshape(-1, 3)
            )
        T = poses.shape[0]
        if (pelvis is None) == (transl is None):
            raise InputError(
                "q_from_smpl",
                "pelvis/transl",
                "exactly one of pelvis or transl",
                "both" if pelvis is not None else "neither",
            )
        root = pelvis if pelvis is not None else np.asarray(transl, float) + self.pelvis_rest
        root = check_shape(
            np.reshape(np.asarray(root, float), (T, 3)) if np.size(root) == 3 * T else root,
            (T, 3),
            "pelvis" if pelvis is not None else "transl",
        )
        quat = rot.as_quat(canonical=True).reshape(T, N_JOINTS, 4)  # xyzw, w >= 0
        q = np.empty((T, self.model.nq))
        q[:, :3] = root
        q[:, self.q_slices] = quat
        return q[0] if single else q

    def smpl_from_q(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """SMPL poses from configurations.

        Args:
            q: (T, 99) or (99,) configurations.

        Returns:
            ``(poses, pelvis)``: (T, 24, 3) axis-angle [rad] (angles in [0, pi]) and
            (T, 3) pelvis position [m]; without the T axis for a single q.

        Raises:
            InputError: A wrong shape, or a zero quaternion (no rotation to read).
        """
        q = np.asarray(q, dtype=np.float64)
        single = q.ndim == 1
        q = check_shape(q[None] if single else q, (None, self.model.nq), "q")
        quat = q[:, self.q_slices].reshape(-1, 4)
        norm = np.linalg.norm(quat, axis=1)
        if (norm < 1e-9).any():
            t, j = divmod(int(np.argmax(norm < 1e-9)), N_JOINTS)
            raise InputError(
                "smpl_from_q", "q", "unit quaternions", f"a zero quaternion at frame {t}, joint {j}"
            )
        poses = Rotation.from_quat(quat).as_rotvec().reshape(q.shape[0], N_JOINTS, 3)
        pelvis = q[:, :3].copy()
        return (poses[0], pelvis[0]) if single else (poses, pelvis)

    def rest_q(self, floor: float = 0.0) -> np.ndarray:
        """(99,) the T-pose standing with its soles on a floor at height ``floor`` [m]."""
        q = pin.neutral(self.model)
        q[:3] = self.pelvis_rest + [0.0, floor - self.skeleton.sole_height, 0.0]
        return q

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions (T, 24, 3) [m] of the SMPL joints for q (T, 99); (24, 3) for one q."""
        return self.point_positions(q)[..., :N_JOINTS, :]

    def point_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions (T, 28, 3) [m] of :attr:`point_names` for q (T, 99) or (99,).

        Forward kinematics on all frames at once: joint j's world pose is
        ``R_j = R_parent Rp_j R(q_j)``, ``o_j = o_parent + R_parent t_j`` with
        (Rp_j, t_j) its placement in the parent (Pinocchio's ``jointPlacements``;
        the root is the free-flyer's pose), and a point is
        ``o_j + R_j t_frame``. The tests hold it to Pinocchio's
        ``forwardKinematics`` to 1e-12; it is about 3x faster than a Pinocchio
        call per frame (5.9 against 17.0 µs a frame on 775 frames).
        """
        return self._positions(q, self._point_frames, None)

    def foot_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions (T, 4, 3) [m] of the sole points for q (T, 99) or (99,).

        ``point_positions(q)[:, 24:]`` (left_heel, left_toe, right_heel,
        right_toe), with the forward kinematics of the legs' chains only.
        """
        return self._positions(q, self._point_frames[24:], self._foot_chain)

    def _positions(
        self,
        q: np.ndarray,
        frames: Sequence[tuple[int, np.ndarray]],
        joints: Sequence[int] | None,
    ) -> np.ndarray:
        """World positions (T, len(frames), 3) of points given as (parent joint, offset)."""
        q = np.asarray(q, dtype=np.float64)
        single = q.ndim == 1
        qs = check_shape(q[None] if single else q, (None, self.model.nq), "q")
        origin, rot = self._joint_poses(qs, joints)
        out = np.stack([origin[:, j] + rot[:, j] @ t for j, t in frames], axis=1)
        return out[0] if single else out

    @cached_property
    def _foot_chain(self) -> tuple[int, ...]:
        """Pinocchio ids of the sole points' joints and all their ancestors, in order."""
        ids: set[int] = set()
        for j, _ in self._point_frames[24:]:
            while j > 0:
                ids.add(j)
                j = int(self.model.parents[j])
        return tuple(sorted(ids))

    @cached_property
    def _point_frames(self) -> tuple[tuple[int, np.ndarray], ...]:
        """(parent joint id, translation in it) of each point's frame."""
        model = self.model
        out = []
        for name in self.point_names:
            f = model.frames[model.getFrameId(name)]
            out.append((int(f.parentJoint), f.placement.translation.copy()))
        return tuple(out)

    @cached_property
    def _joint_chain(self) -> tuple[tuple[int, np.ndarray, np.ndarray | None, int, bool], ...]:
        """The kinematic tree, joints 1.. in Pinocchio's order (parents first).

        Each: (parent, placement translation, placement rotation or None for the
        identity, first q index, free-flyer?).
        """
        model = self.model
        out = []
        for j in range(1, model.njoints):
            place = model.jointPlacements[j]
            R = place.rotation.copy()
            identity = np.allclose(R, np.eye(3), rtol=0.0, atol=1e-15)
            joint = model.joints[j]
            out.append(
                (
                    int(model.parents[j]),
                    place.translation.copy(),
                    None if identity else R,
                    int(joint.idx_q),
                    joint.nq == 7,
                )
            )
        return tuple(out)

    def _joint_poses(
        self, q: np.ndarray, joints: Sequence[int] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(T, njoints, 3) origins and (T, njoints, 3, 3) rotations of joints in world.

        Args:
            q: (T, nq) configurations.
            joints: Pinocchio joint ids to compute, in increasing order and with
                every ancestor included (e.g. a leg's chain from the root); None =
                all. The other entries are left zero.
        """
        T, n = len(q), self.model.njoints
        origin = np.zeros((T, n, 3))
        rot = np.zeros((T, n, 3, 3))
        rot[:, 0] = np.eye(3)
        for j in range(1, n) if joints is None else joints:
            parent, t, Rp, iq, free = self._joint_chain[j - 1]
            o = origin[:, parent] + rot[:, parent] @ t
            R = rot[:, parent] if Rp is None else rot[:, parent] @ Rp
            if free:  # free-flyer: position, then quaternion xyzw
                o = o + np.einsum("tij,tj->ti", R, q[:, iq : iq + 3])
                iq += 3
            origin[:, j] = o
            np.matmul(R, _quat_matrix(q[:, iq : iq + 4]), out=rot[:, j])
        return origin, rot

    def velocities(self, q: np.ndarray, fps: float) -> np.ndarray:
        """Generalised velocities (T, 75) of a configuration sequence (T, 99).

        Backward Lie-group differences, consistent with the semi-implicit Euler
        step ``q[t] = integrate(q[t-1], dt v[t])``: ``v[t] = difference(q[t-1], q[t]) fps``
        for t >= 1 and ``v[0] = v[1]``. The free-flyer part is in the base frame.
        """
        return lie_velocities(self.model, q, fps)

    # ------------------------------------------------------------------- URDF
    def write_urdf(self, path: str | os.PathLike[str]) -> Path:
        """Write the body as a standard URDF (atomically).

        Each spherical joint becomes three co-located revolute joints about x, y
        then z (R = Rx Ry Rz) with two massless links between them; the root link
        is ``pelvis`` (load it with a floating base); each capsule is a cylinder
        and two spheres, the foot points are massless links on fixed joints.
        """
        from physdyn.io import atomic_write_text
        from physdyn.urdf import humanoid_urdf

        return atomic_write_text(path, humanoid_urdf(self))


def _quat_matrix(quat: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotation matrices of unit quaternions (T, 4) xyzw (Pinocchio's order)."""
    x, y, z, w = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    out = np.empty((len(quat), 3, 3))
    out[:, 0, 0] = 1 - 2 * (y * y + z * z)
    out[:, 0, 1] = 2 * (x * y - z * w)
    out[:, 0, 2] = 2 * (x * z + y * w)
    out[:, 1, 0] = 2 * (x * y + z * w)
    out[:, 1, 1] = 1 - 2 * (x * x + z * z)
    out[:, 1, 2] = 2 * (y * z - x * w)
    out[:, 2, 0] = 2 * (x * z - y * w)
    out[:, 2, 1] = 2 * (y * z + x * w)
    out[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def lie_velocities(model: pin.Model, q: np.ndarray, fps: float) -> np.ndarray:
    """``v[t] = difference(q[t-1], q[t]) fps`` for t >= 1, ``v[0] = v[1]`` (shape (T, nv)).

    Raises:
        InputError: On a wrong shape, NaN or a non-positive fps.
    """
    q = check_shape(q, (None, model.nq), "q")
    fps = _positive(fps, "fps")
    T = q.shape[0]
    v = np.zeros((T, model.nv))
    for t in range(1, T):
        v[t] = pin.difference(model, q[t - 1], q[t]) * fps
    if T > 1:
        v[0] = v[1]
    return v


from physdyn.dynamics import Dynamics  # noqa: E402  (Dynamics imports nothing from body)

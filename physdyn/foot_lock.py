"""Foot locking: a reference whose labelled feet stay where they are planted.

A monocular estimate's planted feet slide (its errors swing the legs), so while
the QP's no-sliding rows hold a labelled foot, its PD terms keep pulling the
leg towards the sliding reference; the gap grows over the stance and closes in a
jump when the label ends. :func:`lock_feet` takes that conflict out of the
reference before the QP sees it, the way foot-skate clean-up does in motion
capture. Each contact run of a foot (its heel or its toe labelled) gets one
plant position, the median over the run of the foot's horizontal centre (the
mean of its heel and toe points), and the foot is translated there, heel and
toe together, by bending the leg. The offset fades in before the run and out
after it with a raised cosine over at least ``blend`` seconds, longer for a
larger offset (its steepest step is at most ``max_speed`` / fps), so the
correction is made while the foot swings. Only the horizontal position is
moved: height is the touchdown, non-penetration and grounding terms' business.
The leg's least squares still holds the heel's and toe's heights, at weight
``hold`` (0.1) against the horizontal targets: bending a knee to move a foot
forward also lifts or sinks it, off the floor it was planted on or into it.
The hold is soft: at weight 0.1 against the damping (1e-3), the two
Gauss-Newton steps take a height only part of the way to the fully held one
(within 20 mm of it on the demo's walk, where the horizontal targets are met to
0.9 mm). On the accuracy benchmark (flat floor, 3 seeds pooled) this hold took
foot sliding from 6.38 to 6.17 mm and W-MPJPE from 151.6 to 148.5 mm (PA-MPJPE
52.1 -> 52.2). Holding harder traded pose for sliding (measured once): 10 steps,
or weight 0.3, gave 5.94-5.96 mm but PA-MPJPE 52.5 and RTE level with the
input's; full weight at damping 1e-4, PA-MPJPE 52.87, past the +5 % the
benchmark allows.

``share`` < 1 removes that fraction of the drift: part of a stance's drift is
the root's error rather than the legs', and bending the legs for all of it
raised PA-MPJPE on the accuracy benchmark (``Config.foot_lock``).

The inverse kinematics is damped least squares on the leg's own joints (hip,
knee, ankle, foot: 12 of the body's 75 velocity coordinates per leg), started
from the reference pose, so the pelvis and the upper body keep the reference's
configuration and the smallest leg motion that holds the foot is taken (on the
accuracy benchmark's flat estimates, share 0.75, on ``refine``'s 60 Hz reference: each
leg joint turned by 0.9 deg at the median, 16 deg at the 99th percentile, 32 deg at
most). It runs
on all frames at once: the leg chain's poses come from the body's vectorised
forward kinematics, its Jacobian and integration are written out in numpy
(``_Leg``; the tests hold them to Pinocchio's points, Jacobians and
``integrate`` to 1e-12), about 5 times faster than a Pinocchio call per frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError, check_shape
from physdyn.skeleton import JOINT_NAMES

if TYPE_CHECKING:
    from physdyn.body import Humanoid

__all__ = ["BLEND", "DAMPING", "HOLD", "LEG_JOINTS", "MAX_SPEED", "lock_feet", "lock_offsets"]

#: SMPL joints (hip, knee, ankle, foot) of the left and the right leg.
LEG_JOINTS = ((1, 4, 7, 10), (2, 5, 8, 11))
#: Shortest fade of a plant offset [s], and the fastest it moves a foot [m/s].
BLEND, MAX_SPEED = 0.15, 1.0
#: Damping of the leg's least squares [m^2], and the weight of the feet's heights in it.
DAMPING, HOLD = 1e-3, 0.1


def lock_offsets(
    points: Any, contact: Any, blend_frames: int, max_step: float = np.inf
) -> np.ndarray:
    """Horizontal offsets that hold each contact run of each point at its median.

    For a run [a, b) of ``contact[:, k]`` with plant position
    ``m = median(points[a:b, k])`` the offset is ``m - points[t, k]`` inside the
    run; before it, the run's first offset times ``w(a - t)``, after it its last
    offset times ``w(t - b + 1)``, with ``w(d) = (1 + cos(pi d / n)) / 2`` for
    ``d < n``, the fade's length (``blend_frames``, or more, see ``max_step``).
    Where the fades of two runs overlap, their sum is divided by the sum of their
    weights when that exceeds 1.

    Args:
        points: (T, K, 2) horizontal positions [m] (x, z).
        contact: (T, K) bool, in contact.
        blend_frames: Shortest fade length B [frames] (0: no fade).
        max_step: Largest step of a fade [m per frame]: an offset of size s fades
            over max(B, ceil(pi s / (2 max_step))) frames (the raised cosine's
            steepest step is pi s / (2 n)).

    Returns:
        (T, K, 2) offsets [m]; zero away from every run.

    Raises:
        InputError: Shapes that do not match, or a negative fade.
    """
    p = check_shape(points, (None, None, 2), "points", "lock_offsets")
    on = np.asarray(contact, dtype=bool)
    if on.shape != p.shape[:2]:
        raise InputError("lock_offsets", "contact", f"an array {p.shape[:2]}", f"{on.shape}")
    B = int(blend_frames)
    if B < 0:
        raise InputError("lock_offsets", "blend_frames", "0 or more", repr(blend_frames))
    T, K = on.shape
    out = np.zeros_like(p)
    fade = np.zeros((T, K, 2))
    weight = np.zeros((T, K))

    def ramp(size: float) -> tuple[np.ndarray, np.ndarray]:
        # A longer fade for a larger offset: its steepest step is at most max_step.
        n = max(B, int(np.ceil(0.5 * np.pi * size / max_step)) if np.isfinite(max_step) else B)
        d = np.arange(1, n + 1)
        return d, 0.5 * (1.0 + np.cos(np.pi * d / n)) if n else d * 0.0

    for k in range(K):
        edges = np.diff(np.concatenate([[0], on[:, k].astype(np.int8), [0]]))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            offset = np.median(p[a:b, k], axis=0) - p[a:b, k]
            out[a:b, k] = offset
            for edge, sign, value in ((a, -1, offset[0]), (b - 1, 1, offset[-1])):
                d, w = ramp(float(np.linalg.norm(value)))
                at = edge + sign * d
                keep = (at >= 0) & (at < T)
                fade[at[keep], k] += w[keep, None] * value
                weight[at[keep], k] += w[keep]
    outside = ~on
    fade /= np.maximum(weight, 1.0)[..., None]
    out[outside] = fade[outside]
    return out


def lock_feet(
    q: Any,
    contact: Any,
    body: Humanoid,
    fps: float,
    share: float = 1.0,
    blend: float = BLEND,
    max_speed: float = MAX_SPEED,
    iterations: int = 2,
    damping: float = DAMPING,
    hold: float = HOLD,
) -> np.ndarray:
    """The configurations with each planted foot held at its plant position.

    Args:
        q: (T, 99) configurations (pelvis position [m], quaternions xyzw).
        contact: (T, 4) bool, the foot points (left_heel, left_toe, right_heel,
            right_toe) in contact; a foot is planted while either point is.
        body: The humanoid of ``q``.
        fps: Frame rate [1/s].
        share: Fraction of the offset to the plant position applied (1: the
            foot does not move during a run).
        blend: Shortest fade of the offsets before and after each run [s].
        max_speed: Fastest a fade moves a foot [m/s].
        iterations: Gauss-Newton steps of the inverse kinematics (2 put the
            feet within 0.9 mm horizontally of the converged solution on the
            demo's walk, 1 within 3.7 mm; the held heights converge more slowly,
            see above).
        damping: Damping of the least squares [m^2] (keeps an unreachable
            target from straightening the knee into a singular pose).
        hold: Weight of the foot points' heights against their horizontal
            targets in the least squares (0: the height is free, and the leg
            bent to move a foot also raises or lowers it).

    Returns:
        (T, 99) configurations; frames with no offset are copied unchanged.

    Raises:
        InputError: Shapes that do not match, or a share outside [0, 1].
    """
    if not 0.0 <= float(share) <= 1.0:
        raise InputError("lock_feet", "share", "a number in [0, 1]", repr(share))
    qs = check_shape(q, (None, body.model.nq), "q", "lock_feet")
    on = check_shape(np.asarray(contact, dtype=np.float64), (qs.shape[0], 4), "contact")
    legs = [_Leg(body, side) for side in range(2)]
    out = qs.copy()
    for leg in legs:
        feet, _, _ = leg.kinematics(qs)  # (T, 2, 3): heel, toe
        # One translation per foot (heel and toe together, so the foot stays rigid),
        # planted while either of its points is in contact.
        centre = 0.5 * (feet[:, 0, [0, 2]] + feet[:, 1, [0, 2]])[:, None]
        planted = (on[:, 2 * leg.side] > 0.5) | (on[:, 2 * leg.side + 1] > 0.5)
        shift = lock_offsets(centre, planted[:, None], round(blend * fps), max_speed / fps)
        shift = share * shift[:, 0]  # (T, 2)
        moved = np.flatnonzero(np.abs(shift).max(axis=1) > 1e-9)
        if len(moved) == 0:
            continue
        target = feet[moved].copy()  # (M, 2, 3): heel, toe; their heights are held
        target[..., [0, 2]] += shift[moved, None]
        rows = np.tile([1.0, hold, 1.0], 2)  # heel x, y, z, toe x, y, z
        qm = qs[moved].copy()
        leg.reach(qm, target, rows, iterations, damping)
        out[moved[:, None], leg.q_cols] = qm[:, leg.q_cols]
    return out


class _Leg:
    """Forward kinematics, Jacobian and integration of one leg, vectorised over frames.

    The leg's joints (hip, knee, ankle, foot) are spherical. Their world poses
    (R_j, o_j) come from :meth:`physdyn.Humanoid._joint_poses` on the chain from the
    root; their velocity coordinates are the local angular velocity, so a point p
    moves by ``(R_j w) x (p - o_j)``, and ``q_j <- q_j exp(w)`` integrates them (as
    ``pin.integrate``). The heel hangs from the ankle, the toe from the foot joint.
    """

    def __init__(self, body: Humanoid, side: int) -> None:
        model = body.model
        self.body, self.side = body, side
        joints = LEG_JOINTS[side]
        self.ids = [model.getJointId(JOINT_NAMES[j]) for j in joints]
        self.chain = [model.getJointId(JOINT_NAMES[0]), *self.ids]  # root first
        self.q_idx = body.q_slices[list(joints)]  # (4, 4) quaternion columns xyzw
        self.q_cols = self.q_idx.ravel()
        # (chain index of the parent joint, translation in it) of the heel and the toe
        frames = body._point_frames[24 + 2 * side : 26 + 2 * side]
        self.points = [(self.ids.index(parent), t) for parent, t in frames]

    def kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, 2, 3) heel and toe, (T, 4, 3) joint origins, (T, 4, 3, 3) joint rotations."""
        origin, rot = self.body._joint_poses(q, self.chain)
        origins, rots = origin[:, self.ids], rot[:, self.ids]
        pts = np.stack([origins[:, k] + rots[:, k] @ t for k, t in self.points], axis=1)
        return pts, origins, rots

    def jacobian(self, pts: np.ndarray, origins: np.ndarray, rots: np.ndarray) -> np.ndarray:
        """(T, 6, 12) d(heel x, y, z, toe x, y, z) / d(local angular velocities of the 4 joints)."""
        T = len(pts)
        A = np.zeros((T, 2, 3, 12))
        for n, (k, _) in enumerate(self.points):
            for j in range(k + 1):  # the joints the point hangs from
                lever = pts[:, n] - origins[:, j]  # (T, 3)
                # column c: (R_j e_c) x lever
                A[:, n, :, 3 * j : 3 * j + 3] = np.cross(
                    rots[:, j].transpose(0, 2, 1), lever[:, None]
                ).transpose(0, 2, 1)
        return A.reshape(T, 6, 12)

    def reach(
        self,
        q: np.ndarray,
        target: np.ndarray,
        weights: np.ndarray,
        iterations: int,
        damping: float,
    ) -> None:
        """Damped Gauss-Newton steps of the leg towards heel and toe targets, in place.

        Each step solves ``min ||W (target - p - A w)||^2 + damping ||w||^2`` for the
        leg's joint rotations w (:meth:`jacobian`, :meth:`integrate`).

        Args:
            q: (M, 99) configurations, changed in place.
            target: (M, 2, 3) heel and toe targets [m].
            weights: (6,) weights W of heel x, y, z, toe x, y, z.
            iterations: Gauss-Newton steps.
            damping: Damping of the least squares [m^2].
        """
        for _ in range(iterations):
            pts, origins, rots = self.kinematics(q)
            A = weights[:, None] * self.jacobian(pts, origins, rots)  # (M, 6, 12)
            r = weights * (target - pts).reshape(len(q), 6)
            y = np.linalg.solve(A @ A.transpose(0, 2, 1) + damping * np.eye(6), r[..., None])
            self.integrate(q, (A.transpose(0, 2, 1) @ y)[..., 0])

    def integrate(self, q: np.ndarray, w: np.ndarray) -> None:
        """q_j <- q_j exp(w_j) for the 4 joints, in place; w (T, 12) [rad]."""
        for j in range(4):
            cols = self.q_idx[j]
            rot = Rotation.from_quat(q[:, cols]) * Rotation.from_rotvec(w[:, 3 * j : 3 * j + 3])
            q[:, cols] = rot.as_quat()

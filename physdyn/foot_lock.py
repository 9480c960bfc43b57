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
locked: height is the touchdown, non-penetration and grounding terms' business.

``share`` < 1 removes that fraction of the drift: part of a stance's drift is
the root's error rather than the legs', and bending the legs for all of it
raised PA-MPJPE on the accuracy benchmark (``Config.foot_lock``).

The inverse kinematics is damped least squares on the leg's own joints (hip,
knee, ankle, foot: 12 of the body's 75 velocity coordinates per leg), started
from the reference pose, so the pelvis and the upper body keep the reference's
configuration and the smallest leg motion that holds the foot is taken.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from physdyn.contacts import CONTACT_NAMES
from physdyn.errors import InputError, check_shape

if TYPE_CHECKING:
    from physdyn.body import Humanoid

__all__ = ["BLEND", "LEG_JOINTS", "MAX_SPEED", "lock_feet", "lock_offsets"]

#: SMPL joints (hip, knee, ankle, foot) of the left and the right leg.
LEG_JOINTS = ((1, 4, 7, 10), (2, 5, 8, 11))
#: Shortest fade of a plant offset [s], and the fastest it moves a foot [m/s].
BLEND, MAX_SPEED = 0.15, 1.0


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
    damping: float = 1e-4,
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
        iterations: Gauss-Newton steps of the inverse kinematics per frame (2 hold
            the feet to 0.5 mm of the converged solution on the demo's walk, 1
            to 8 mm).
        damping: Damping of the least squares [m^2] (keeps an unreachable
            target from straightening the knee into a singular pose).

    Returns:
        (T, 99) configurations; frames with no offset are copied unchanged.

    Raises:
        InputError: Shapes that do not match, or a share outside [0, 1].
    """
    if not 0.0 <= float(share) <= 1.0:
        raise InputError("lock_feet", "share", "a number in [0, 1]", repr(share))
    model = body.model
    qs = check_shape(q, (None, model.nq), "q", "lock_feet")
    on = check_shape(np.asarray(contact, dtype=np.float64), (qs.shape[0], 4), "contact")
    data = model.createData()
    frames = [model.getFrameId(n) for n in CONTACT_NAMES]
    flat = np.empty((len(qs), 4, 2))
    for t, qt in enumerate(qs):
        pin.forwardKinematics(model, data, qt)
        for k, f in enumerate(frames):
            flat[t, k] = pin.updateFramePlacement(model, data, f).translation[[0, 2]]
    # One translation per foot (heel and toe together, so the foot stays rigid),
    # planted while either of its points is in contact.
    centre = 0.5 * (flat[:, 0::2] + flat[:, 1::2])  # (T, 2, 2): left, right
    planted = (on[:, 0::2] > 0.5) | (on[:, 1::2] > 0.5)
    shift = lock_offsets(centre, planted, round(blend * fps), max_speed / fps)
    target = flat + share * np.repeat(shift, 2, axis=1)
    moved = np.abs(target - flat).max(axis=-1) > 1e-9  # (T, 4)
    legs = [body.v_slices[list(j)].ravel() for j in LEG_JOINTS]
    out = qs.copy()
    for t in np.flatnonzero(moved.any(axis=1)):
        qt = qs[t].copy()
        for _ in range(iterations):
            pin.computeJointJacobians(model, data, qt)  # one kinematics pass for all points
            step = np.zeros(model.nv)
            for side, dofs in enumerate(legs):
                ks = [k for k in (2 * side, 2 * side + 1) if moved[t, k]]
                if not ks:
                    continue
                rows, err = [], []
                for k in ks:
                    pin.updateFramePlacement(model, data, frames[k])
                    J = pin.getFrameJacobian(model, data, frames[k], pin.LOCAL_WORLD_ALIGNED)
                    rows.append(J[[0, 2]][:, dofs])
                    err.append(target[t, k] - data.oMf[frames[k]].translation[[0, 2]])
                A, r = np.vstack(rows), np.concatenate(err)
                step[dofs] = A.T @ np.linalg.solve(A @ A.T + damping * np.eye(len(r)), r)
            qt = pin.integrate(model, qt, step)
        out[t] = qt
    return out

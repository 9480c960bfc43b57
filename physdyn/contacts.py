"""Foot contact points and contact labels (ground truth or estimated from motion).

Contact points are always ordered (left_heel, left_toe, right_heel, right_toe)
and given as (T, 4, 3) world positions [m] (y up); labels are (T, 4) in [0, 1]
in the same order (DESIGN.md §2, §4, §5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from physdyn.errors import InputError, check_at_least, check_positive, check_shape
from physdyn.skeleton import Skeleton

__all__ = [
    "CONTACT_NAMES",
    "HEEL_DROP",
    "TOE_DROP",
    "ContactEstimator",
    "estimate_contacts",
    "foot_points_from_joints",
    "labels_from_ground_truth",
    "leg_scale",
]

CONTACT_NAMES = ("left_heel", "left_toe", "right_heel", "right_toe")

_KNEES = (4, 5)  # left_knee, right_knee
_ANKLES = (7, 8)  # left_ankle, right_ankle
_FEET = (10, 11)  # left_foot, right_foot


def _neutral_drops() -> tuple[np.ndarray, float]:
    """Heel drops (left, right) and toe drop [m] of the neutral skeleton (Humanoid's points)."""
    sk = Skeleton.neutral()
    heel = sk.rest_joints[list(_ANKLES), 1] - sk.sole_height
    return heel, sk.toe_drop


#: Ankle joint -> heel point on the sole, (left, right) [m], SMPL neutral size. The
#: neutral right ankle sits 7 mm lower than the left; the sole is level.
HEEL_DROP, TOE_DROP = _neutral_drops()


def foot_points_from_joints(joints: Any, scale: float = 1.0) -> np.ndarray:
    """Approximate heel and toe sole points from SMPL joints.

    The rotation R of each foot is estimated from two bones, the foot bone
    a = foot - ankle and the shank b = ankle - knee: with the orthonormal frame
    F(a, b) = [a/|a|, e3 x a/|a|, e3], e3 = (a x b)/|a x b|, and F0 its value on the
    neutral rest skeleton, R = F F0^T. Then

        heel = ankle + R (0, -HEEL_DROP[side] scale, 0),
        toe  = foot  + R (0, -TOE_DROP scale, 0),

    which are :class:`physdyn.Humanoid`'s heel and toe points exactly whenever
    the ankle and foot joints are not rotated against the shank: in the rest pose
    and under any rotation of the whole lower leg (heading, hip and knee),
    where dropping straight down would put the sole centimetres off. An ankle
    rotation is recovered up to the foot's twist about the foot bone, which
    joints cannot show (measured on the neutral body, rotating the ankle alone by
    0.4 rad: 7.6 mm at most for a pitch, 2.7 for a yaw, 25 for a roll; on the
    real motions of ../shared/data, against the body's own points: 1.6 mm at most
    on the AIST++ dance, 16 on the CMU walk, 19 on a PHALP track). The smallest
    rotation taking the rest foot bone onto the observed one, used before
    2026-12-24, put a sole 12 cm off for a body facing -z.

    Args:
        joints: (T, 24, 3) world joint positions [m], SMPL order.
        scale: Subject size relative to the SMPL neutral skeleton
            (``Humanoid.skeleton.scale``; the metrics of :mod:`physdyn.metrics`,
            given joints, take each motion's own :func:`leg_scale`).

    Returns:
        (T, 4, 3) world points [m]: left_heel, left_toe, right_heel, right_toe.

    Raises:
        InputError: Wrong shape, NaN, or a non-positive scale.
    """
    j = check_shape(joints, (None, 24, 3), "joints")
    s = check_positive(scale, "scale")
    rest = Skeleton.neutral().rest_joints
    pts = np.empty((j.shape[0], 4, 3))
    for side, (knee, ankle, foot) in enumerate(zip(_KNEES, _ANKLES, _FEET, strict=True)):
        F0 = _bone_frame(rest[foot] - rest[ankle], rest[ankle] - rest[knee])
        R = _bone_frame(j[:, foot] - j[:, ankle], j[:, ankle] - j[:, knee], F0) @ F0.T
        for k, (origin, drop) in enumerate(((ankle, HEEL_DROP[side]), (foot, TOE_DROP))):
            pts[:, 2 * side + k] = j[:, origin] - drop * s * R[..., 1]
    return pts


def leg_scale(joints: Any) -> float:
    """The size of the legs the joints show, relative to the SMPL neutral skeleton.

    s = median_t (sum over both legs of |knee - ankle| + |ankle - foot|) / the same
    on the neutral rest skeleton: the ``scale`` of :func:`foot_points_from_joints`,
    measured on the bones that carry the sole points.

    Args:
        joints: (T, 24, 3) world joint positions [m], SMPL order.

    Returns:
        The scale (1.0 for the neutral skeleton); 1.0 when the legs have no length
        (hand-made points), where there is nothing to measure.

    Raises:
        InputError: Wrong shape or NaN.
    """
    j = check_shape(joints, (None, 24, 3), "joints")

    def legs(p: np.ndarray) -> np.ndarray:
        shank = np.linalg.norm(p[..., _KNEES, :] - p[..., _ANKLES, :], axis=-1)
        foot = np.linalg.norm(p[..., _ANKLES, :] - p[..., _FEET, :], axis=-1)
        return (shank + foot).sum(axis=-1)

    measured = float(np.median(legs(j))) if len(j) else 0.0
    return measured / float(legs(Skeleton.neutral().rest_joints)) if measured > 1e-6 else 1.0


def _bone_frame(a: np.ndarray, b: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    """(..., 3, 3) frame [a/|a|, e3 x a/|a|, e3], e3 = a x b / |a x b|, in columns.

    Where the bones are degenerate (zero length, or parallel: no foot is) the
    ``fallback`` frame is used (the rest frame: the points drop straight down).
    """
    n = np.cross(a, b)
    la = np.linalg.norm(a, axis=-1, keepdims=True)
    ln = np.linalg.norm(n, axis=-1, keepdims=True)
    ok = (ln > 1e-12) & (la > 1e-12)
    e1 = a / np.where(ok, la, 1.0)
    e3 = n / np.where(ok, ln, 1.0)
    F = np.stack([e1, np.cross(e3, e1), e3], axis=-1)
    if fallback is not None and not ok.all():
        F = np.where(ok[..., None], F, fallback)
    return F


def _check_points(points: Any) -> np.ndarray:
    p = check_shape(points, (None, 4, 3), "points")
    if p.shape[0] < 1:
        raise InputError("argument", "points", "at least 1 frame", "0 frames")
    return p


def labels_from_ground_truth(points: Any, scene: Any, threshold: float = 0.05) -> np.ndarray:
    """Ground-truth contact labels by the MoviCam rule.

    A point is in contact when its vertical clearance above the scene,
    ``c = y - h(x, z)`` (:meth:`physdyn.scene.Scene.clearance`: under an overhang,
    above what the point stands on), is below ``threshold`` (5 cm). Points below the surface
    (c < 0) count as in contact: a ground-truth foot under the surface is on it,
    the error is in the scene. The vertical clearance is used (not the 3-D
    distance) because it is what the metrics use and it does not call a foot
    hovering beside a wall "in contact".

    Args:
        points: (T, 4, 3) world contact points [m].
        scene: A :class:`physdyn.scene.Scene`.
        threshold: Clearance below which a point is in contact [m].

    Returns:
        (T, 4) float labels, 0.0 or 1.0.

    Raises:
        InputError: Wrong shape, NaN, or a non-positive threshold.
    """
    p = _check_points(points)
    thr = float(threshold)
    if not np.isfinite(thr) or thr <= 0:
        raise InputError("argument", "threshold", "a positive distance [m]", f"{threshold!r}")
    clearance = scene.clearance(p)
    return (clearance < thr).astype(np.float64)


@dataclass(frozen=True)
class ContactEstimator:
    """Contact detection from the motion itself: low and slow, with hysteresis.

    Defaults are set on the simulated 4D-Humans + SLAM estimates of the CMU walk
    and the AIST++ dance against their ground-truth (5 cm) labels: a monocular
    estimate's planted feet are never still (its smooth orientation error swings
    them at 0.3-0.5 m/s) and sit centimetres inside the floor. On the accuracy
    benchmark's estimates (30 fps, seeds 0-2), 0.3/0.6 m/s and 4/7 cm over 0.05 s
    windows give recall 0.51 (walk) and 0.47 (dance); these values without
    ``landing_lead`` and ``stance_ratio`` give 0.77 and 0.82 at precision 0.85
    and 0.93, and with them 0.83 and 0.89 at precision 0.85 and 0.92 (0.98 and
    0.99 recall on the clean motions). Raising the height thresholds to 10/14 cm lifts the walk's
    recall to 0.89 but left the refined motion's foot sliding unchanged (seed 0:
    11.3 -> 11.0 mm): the frames those thresholds add are not the missed ones.

    A point enters contact when it is lower than ``enter_height`` above the
    surface and slower than ``enter_speed`` horizontally; it leaves contact
    when it rises above ``exit_height`` or moves faster than ``exit_speed``.
    The gap between enter and exit thresholds is what stops the label from
    flickering on a noisy signal. A low point of the foot that is
    ``stance_ratio`` times slower than the other is in contact too (the stance
    foot of a gait, whatever error swings both feet), and so is a point held
    slow and level for ``still_time`` at any height below ``still_height`` (a
    planted foot that the estimate floats). Then non-contact gaps shorter than
    ``min_gap`` are filled (a stance is not interrupted by one noisy frame)
    and contacts shorter than ``min_contact`` are dropped (a swing foot
    grazing the floor is not a stance). Runs touching the first or last frame
    are kept whatever their length: their true duration is unknown.

    Attributes:
        enter_height: Clearance to enter contact [m].
        exit_height: Clearance to leave contact [m] (>= enter_height).
        enter_speed: Horizontal speed to enter contact [m/s].
        exit_speed: Horizontal speed to leave contact [m/s] (>= enter_speed).
        min_contact: Shortest contact kept [s].
        min_gap: Shortest non-contact gap kept [s].
        speed_window: Time span of the central difference used for speed [s]
            (longer is less noisy).
        height_window: Time span of the centred moving average applied to the
            clearance before thresholding [s] (0 disables it).
        height_scale: Softness of the height term of the confidence [m].
        speed_scale: Softness of the speed term of the confidence [m/s].
        landing_lead: Each contact is extended back by up to this time [s] over
            the frames just before it in which the point is already below
            ``exit_height``: a landing foot is low before it is slow, and a
            monocular estimate's foot decelerates late (its temporal smoothing
            spreads the stop), so the speed rule starts the contact late. On the
            accuracy benchmark's walk chained to 16 s (as it was chained then, one
            foot 3.2 cm above the floor in stance), toe steps in the 0.2 s
            before a label turned on made the largest part (5.3 of 15.5 mm) of
            ``default``'s remaining foot sliding. 0.07 s against 0 took, with
            ``stance_ratio`` and ``Config.foot_lock`` off (3 seeds pooled, flat
            floor), ``default``'s foot
            sliding from 9.7 to 8.6 mm on the clips and from 15.5 to 14.2 mm on
            the chained walk, MPJPE from 114.7 to 112.9 (105.1 -> 102.5), with
            PA-MPJPE 52.1 -> 52.4 and W-MPJPE 162.8 -> 166.9 on the clips
            (479.5 -> 461.1 chained). On the real PHALP walk's hand annotation
            precision went from 1.00 to 0.97 and recall from 0.72 to 0.79.
            ``paper``, which gates contact by the label alone, got worse with
            it (W-MPJPE 190 -> 227 on the clips): a label that starts before
            the foot is down freezes that foot in the air.
        stance_ratio: The points of a foot that is low (below ``exit_height``),
            slower than ``stance_speed`` and this many times slower than the
            other foot are in contact whatever their own speed (a foot's speed
            is that of its slower point); ``None`` turns the rule off. A
            monocular estimate's error in the body's global orientation swings
            both feet about the pelvis together, so a planted foot can move
            faster than the absolute thresholds allow while the swinging foot
            still moves several times faster; the comparison cancels the common
            swing. On the accuracy benchmark's estimates, when exactly one foot
            was in ground-truth contact and one foot was twice as slow as the
            other, the slower one was the planted one in every such frame of the
            walks and in 90-96 % of the dance's. 2 against off took the
            estimates' recall from 0.81 to 0.83 (walk), 0.87 to 0.89 (dance) and
            0.75 to 0.82 (the walk chained to 16 s) at the same precision, and
            ``default``'s foot sliding on the chained walk from 14.2 to 12.7 mm
            (clips: 8.58 -> 8.56; ``Config.foot_lock`` off); the PHALP walk's
            labels did not change.
        stance_speed: Speed cap of that rule [m/s].
        still_time: A point whose foot stays slower than ``enter_speed``
            horizontally and ``still_vertical`` vertically, lower than
            ``still_height`` above the surface, for at least this long [s] is
            in contact however high it is; ``None`` turns the rule off. A
            monocular estimate's planted foot can float 10-30 cm above the
            floor for a whole stance (a depth error after a jump, a tilt that
            lifts one foot of a double stance) and the height rules then miss
            it; a swing foot is rarely that slow for that long, a foot held up
            in the air (a dance pose) is, and gets labelled. On the accuracy
            benchmark's estimates (flat floor, 3 seeds, labels as ``refine``
            estimates them after its tilt rounds) 0.3 s took recall from 0.923
            to 0.962 at precision 0.877 -> 0.872, and the ground-truth contacts
            missed entirely from 13 to 6 of 234. Over 10 seeds (a scratch run,
            flat floor) ``default``'s foot sliding went from 6.32 to 5.47 mm,
            MPJPE from 97.0 to 91.3 and W-MPJPE from 161 to 155, for PA-MPJPE
            55.2 -> 55.6; 0.5 s gave 5.64 mm, a vertical cap of 0.3 m/s 5.79
            and one of 0.8 m/s 5.33 with PA-MPJPE 55.7. The real PHALP tracks'
            labels did not change.
        still_vertical: Vertical speed cap of that rule [m/s].
        still_height: Clearance cap of that rule [m].
    """

    enter_height: float = 0.06
    exit_height: float = 0.09
    enter_speed: float = 0.80
    exit_speed: float = 1.20
    min_contact: float = 0.05
    min_gap: float = 0.05
    speed_window: float = 0.20
    height_window: float = 0.10
    height_scale: float = 0.01
    speed_scale: float = 0.10
    landing_lead: float = 0.07
    stance_ratio: float | None = 2.0
    stance_speed: float = 1.5
    still_time: float | None = 0.3
    still_vertical: float = 0.5
    still_height: float = 0.35

    def __post_init__(self) -> None:
        for name in (
            "enter_height",
            "exit_height",
            "enter_speed",
            "exit_speed",
            "speed_window",
            "stance_speed",
            "still_vertical",
            "still_height",
            "height_scale",
            "speed_scale",
        ):
            check_positive(getattr(self, name), name, "ContactEstimator")
        src = "ContactEstimator"
        if self.stance_ratio is not None:
            check_at_least(self.stance_ratio, 1.0, "stance_ratio", src, "None or a number >= 1")
        if self.still_time is not None:
            check_at_least(self.still_time, 0.0, "still_time", src, "None or a duration >= 0 [s]")
        for name in ("min_contact", "min_gap", "height_window", "landing_lead"):
            check_at_least(getattr(self, name), 0.0, name, src, "a non-negative duration [s]")
        if self.exit_height < self.enter_height:
            raise InputError(
                "ContactEstimator",
                "exit_height",
                f">= enter_height ({self.enter_height})",
                f"{self.exit_height}",
            )
        if self.exit_speed < self.enter_speed:
            raise InputError(
                "ContactEstimator",
                "exit_speed",
                f">= enter_speed ({self.enter_speed})",
                f"{self.exit_speed}",
            )

    def __call__(
        self, points: Any, fps: float, scene: Any, beside_depth: float | None = None
    ) -> np.ndarray:
        """See :func:`estimate_contacts`."""
        p = _check_points(points)
        f = float(fps)
        if not np.isfinite(f) or f <= 0:
            raise InputError("argument", "fps", "a positive frame rate [1/s]", f"{fps!r}")
        T = p.shape[0]
        clearance = _clearance(scene, p, beside_depth)  # (T, 4)
        clearance = _moving_average(clearance, _frames(self.height_window, f))
        speed = _horizontal_speed(p, f, self.speed_window)  # (T, 4)
        state = np.zeros((T, 4), dtype=bool)
        stance = self._stance_foot(speed) & (clearance < self.exit_height)
        stance |= self._still(clearance, speed, f)
        for k in range(4):
            state[:, k] = _hysteresis(
                clearance[:, k],
                speed[:, k],
                self.enter_height,
                self.exit_height,
                self.enter_speed,
                self.exit_speed,
            )
            state[:, k] |= stance[:, k]
            # Fill short gaps first (flicker inside a stance), then drop short touches.
            state[:, k] = _drop_short_runs(state[:, k], False, _frames(self.min_gap, f), True)
            state[:, k] = _drop_short_runs(state[:, k], True, _frames(self.min_contact, f), True)
            state[:, k] = _extend_back(
                state[:, k], clearance[:, k] < self.exit_height, _frames(self.landing_lead, f)
            )
        # Graded confidence; the decision (>= 0.5) is the hysteresis state.
        h_mid = 0.5 * (self.enter_height + self.exit_height)
        v_mid = 0.5 * (self.enter_speed + self.exit_speed)
        soft = _sigmoid((h_mid - clearance) / self.height_scale) * _sigmoid(
            (v_mid - speed) / self.speed_scale
        )
        return np.where(state, np.maximum(soft, 0.5), np.minimum(soft, 0.499))

    def _still(self, clearance: np.ndarray, speed: np.ndarray, fps: float) -> np.ndarray:
        """(T, 4) points of a foot held still for ``still_time``, however high."""
        out = np.zeros(speed.shape, dtype=bool)
        if self.still_time is None:
            return out
        foot = np.repeat(np.minimum(speed[:, 0::2], speed[:, 1::2]), 2, axis=1)
        rise = np.abs(_central_rate(clearance, fps, self.speed_window))
        still = (foot < self.enter_speed) & (rise < self.still_vertical)
        still &= clearance < self.still_height
        n = max(1, _frames(self.still_time, fps))
        for k in range(4):
            out[:, k] = _drop_short_runs(still[:, k], True, n, False)
        return out

    def _stance_foot(self, speed: np.ndarray) -> np.ndarray:
        """(T, 4) points of the foot ``stance_ratio`` times slower than the other."""
        out = np.zeros(speed.shape, dtype=bool)
        if self.stance_ratio is None:
            return out
        foot = np.minimum(speed[:, 0::2], speed[:, 1::2])  # (T, 2): left, right
        for side in range(2):
            slow, other = foot[:, side], foot[:, 1 - side]
            on = (slow < self.stance_speed) & (other > self.stance_ratio * slow)
            out[:, 2 * side] = out[:, 2 * side + 1] = on
        return out


def estimate_contacts(
    points: Any,
    fps: float,
    scene: Any,
    estimator: ContactEstimator | None = None,
    beside_depth: float | None = None,
) -> np.ndarray:
    """Contact probabilities from clearance above the scene and horizontal speed.

    Args:
        points: (T, 4, 3) world contact points [m] (left_heel, left_toe,
            right_heel, right_toe).
        fps: Frame rate [1/s].
        scene: A :class:`physdyn.scene.Scene`.
        estimator: Thresholds and durations (:class:`ContactEstimator`);
            default values when None.
        beside_depth: A point this far below a top [m], nearer a side of the solid,
            is beside it: its clearance is measured out through that side
            (:meth:`physdyn.scene.Scene.clearance`); None: below the top.

    Returns:
        (T, 4) probabilities in [0, 1]; a value >= 0.5 means "in contact" by
        the hysteresis rule, the value itself grades how low and slow the
        point is.

    Raises:
        InputError: Wrong shape, NaN, or a non-positive fps.
    """
    return (estimator or ContactEstimator())(points, fps, scene, beside_depth)


def _clearance(scene: Any, points: np.ndarray, beside_depth: float | None) -> np.ndarray:
    """``scene.clearance`` as the reference stage reads it (``exact=False``).

    A duck-typed scene (``physdyn.frontend._SpeedOnly``) takes the points alone.
    """
    from physdyn.scene import Scene

    if not isinstance(scene, Scene):
        return scene.clearance(points)
    return scene.clearance(points, beside_depth=beside_depth, exact=False)


def _frames(seconds: float, fps: float) -> int:
    return round(seconds * fps)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))


def _moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average along axis 0 over ``width`` frames (edges: shorter windows)."""
    if width <= 1 or len(x) < 2:
        return x
    half = width // 2
    c = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
    idx = np.arange(len(x))
    lo = np.clip(idx - half, 0, len(x))
    hi = np.clip(idx + half + 1, 0, len(x))
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


def _central_rate(x: np.ndarray, fps: float, window: float) -> np.ndarray:
    """Rate of change of ``x`` along axis 0 [1/s]: a central difference over ~``window`` s."""
    T = x.shape[0]
    if T < 2:
        return np.zeros_like(x)
    half = max(1, _frames(0.5 * window, fps))
    idx = np.arange(T)
    lo = np.clip(idx - half, 0, T - 1)
    hi = np.clip(idx + half, 0, T - 1)
    dt = ((hi - lo) / fps).reshape(-1, *([1] * (x.ndim - 1)))
    return (x[hi] - x[lo]) / dt


def _horizontal_speed(p: np.ndarray, fps: float, window: float) -> np.ndarray:
    """(T, 4) horizontal (x, z) speed [m/s] by a central difference over ~``window`` seconds."""
    return np.linalg.norm(_central_rate(p[..., [0, 2]], fps, window), axis=-1)


def _hysteresis(
    clearance: np.ndarray,
    speed: np.ndarray,
    enter_h: float,
    exit_h: float,
    enter_v: float,
    exit_v: float,
) -> np.ndarray:
    """(T,) bool contact state of one point by the two-threshold rule."""
    enter = (clearance < enter_h) & (speed < enter_v)
    leave = (clearance > exit_h) | (speed > exit_v)
    out = np.zeros(len(clearance), dtype=bool)
    on = bool(enter[0])
    for t in range(len(clearance)):
        if on and leave[t]:
            on = False
        elif not on and enter[t]:
            on = True
        out[t] = on
    return out


def _extend_back(state: np.ndarray, low: np.ndarray, frames: int) -> np.ndarray:
    """Start each run of ``state`` up to ``frames`` earlier, over frames where ``low`` holds."""
    if frames <= 0:
        return state
    s = state.copy()
    for start in (np.flatnonzero(state[1:] & ~state[:-1]) + 1).tolist():
        for t in range(start - 1, max(start - 1 - frames, -1), -1):
            if s[t] or not low[t]:
                break
            s[t] = True
    return s


def _drop_short_runs(
    state: np.ndarray, value: bool, min_len: int, interior_only: bool
) -> np.ndarray:
    """Flip runs of ``value`` shorter than ``min_len`` frames.

    With ``interior_only`` runs touching the first or last frame are kept (a
    gap at the start of a clip is real, its length is unknown).
    """
    if min_len <= 1:
        return state
    s = state.copy()
    x = s.astype(np.int8)
    edges = np.flatnonzero(np.diff(x)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(s)]])
    for a, b in zip(starts, ends, strict=True):
        if s[a] == value and b - a < min_len:
            if interior_only and (a == 0 or b == len(s)):
                continue
            s[a:b] = not value
    return s

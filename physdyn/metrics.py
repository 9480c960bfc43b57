"""The benchmark metrics of DESIGN.md §8 (``physdyn eval``).

Conventions: joints are the 24 SMPL joints in the physdyn world frame (y up),
in **metres**; distances are reported in **millimetres**. Every metric is a
mean of per-frame (or per-sample) values, so that several sequences can be
pooled frame-weighted with :func:`evaluate_many`.

Definitions (pinned by ``tests/test_metrics.py`` on hand-computed cases):

==================  =================================================================
``MPJPE``           mean joint error after centring each frame on the hip midpoint
``PA-MPJPE``        per-frame similarity Procrustes (scale, no reflection)
``W-MPJPE``         similarity fitted on the first 2 frames of each 100-frame window
``WA-MPJPE``        similarity fitted on all frames of each 100-frame window
``RTE``             rigid fit of the whole root trajectory; error / gt path length, %
``jitter``          third finite difference * fps^3, in 10 m/s^3 (WHAM)
``smoothness``      mean |pred joint speed - gt joint speed|, mm/s (PhysCap)
``foot_sliding``    toe displacement per frame while in contact, mm
``penetration_*``   foot clearance c = y - h(x, z) below the scene, % of frames / mm
``above_mm``        foot clearance above the scene, mm
==================  =================================================================

Undefined values are ``nan`` (never an exception): jitter with fewer than
4 frames, smoothness with fewer than 2, RTE when the ground-truth root does not
move, foot sliding when no toe is in contact. Bad input (wrong shape, NaN,
mismatched lengths) raises :class:`physdyn.errors.InputError`.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from physdyn.errors import (
    InputError,
    check_at_least,
    check_finite,
    check_positive,
    check_shape,
    check_unit_range,
)
from physdyn.transforms import apply_similarity, umeyama

__all__ = [
    "AIRBORNE_SHARE",
    "COLUMNS",
    "METRIC_KEYS",
    "PHYSICS_COLUMNS",
    "above_mm",
    "airborne_frames",
    "evaluate",
    "evaluate_many",
    "foot_clearance",
    "foot_sliding",
    "foot_sliding_steps",
    "format_table",
    "jitter",
    "mpjpe",
    "pa_mpjpe",
    "penetration_mm",
    "penetration_pct",
    "physics_diagnostics",
    "rte",
    "rte_errors",
    "scene_metrics",
    "smoothness_error",
    "w_mpjpe",
    "wa_mpjpe",
]

#: Keys of the dict returned by :func:`evaluate`, in order.
METRIC_KEYS: tuple[str, ...] = (
    "MPJPE",
    "PA-MPJPE",
    "W-MPJPE",
    "WA-MPJPE",
    "RTE",
    "jitter",
    "smoothness",
    "foot_sliding",
    "penetration_pct",
    "penetration_mm",
    "above_mm",
)

#: Columns of :func:`format_table` (header, metric key, decimals), as in the
#: paper's Tables 1 and 2.
COLUMNS: tuple[tuple[str, str, int], ...] = (
    ("MPJPE", "MPJPE", 1),
    ("PA-MPJPE", "PA-MPJPE", 1),
    ("W-MPJPE", "W-MPJPE", 1),
    ("WA-MPJPE", "WA-MPJPE", 1),
    ("RTE", "RTE", 2),
    ("Jitter", "jitter", 2),
    ("Foot sliding", "foot_sliding", 1),
    ("Penetration %", "penetration_pct", 1),
    ("Penetration mm", "penetration_mm", 1),
    ("Above mm", "above_mm", 1),
)
#: The physics table of ``physdyn eval --physics`` (:func:`physics_diagnostics`' keys):
#: (header, key, decimals).
PHYSICS_COLUMNS: tuple[tuple[str, str, int], ...] = (
    ("Root force N", "root_force_mean", 0),
    ("Root torque N m", "root_torque_mean", 0),
    ("Weight share", "weight_share_mean", 2),
    ("Force above 1 cm", "force_above_1cm", 2),
    ("Airborne", "airborne_share", 3),
    ("Root force airborne N", "root_force_airborne", 0),
    ("Friction violations", "friction_violation", 3),
)

_MM = 1000.0
_G = 9.81
_HIPS = (1, 2)
# (joint, downward offset [m]) per foot point: left_heel, left_toe, right_heel, right_toe.
_TOES = (1, 3)
_CONTACT_THRESHOLD = 0.5
_STATIC_TOE_STEP = 0.01  # [m per frame]: gt toe slower than this = in contact


# ------------------------------------------------------------------- validation
def _joints(value: Any, field: str, n_frames: int | None = None) -> np.ndarray:
    """(T, 24, 3) finite float array with T >= 1 (and T == n_frames when given)."""
    arr = check_shape(value, (n_frames, 24, 3), "joints", field)
    if arr.shape[0] < 1:
        raise InputError(field, "joints", "at least 1 frame", "0 frames")
    return arr


def _pair(pred: Any, gt: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate a (pred, gt) pair of joint sequences of equal length."""
    p = _joints(pred, "pred")
    g = check_shape(gt, (None, 24, 3), "joints", "gt")
    if g.shape[0] != p.shape[0]:
        raise InputError(
            "gt", "joints", f"({p.shape[0]}, 24, 3) (as many frames as pred)", f"{g.shape}"
        )
    return p, g


def _fps(fps: Any) -> float:
    try:
        val = float(fps)
    except (TypeError, ValueError) as exc:
        raise InputError("fps", "fps", "a positive frame rate [1/s]", repr(fps)) from exc
    if not np.isfinite(val) or val <= 0:
        raise InputError("fps", "fps", "a positive frame rate [1/s]", repr(fps))
    return val


def _positive_int(value: Any, name: str) -> int:
    try:
        ok = not isinstance(value, bool) and float(value).is_integer() and int(value) >= 1
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InputError(name, name, "a positive integer", repr(value))
    return int(value)


def _mean(x: np.ndarray) -> float:
    """Mean of a 1-D array; nan (without a warning) when it is empty."""
    x = np.asarray(x, dtype=np.float64).ravel()
    return float(x.mean()) if x.size else float("nan")


def _frame_errors(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """(T,) mean over joints of ||pred - gt|| [mm]."""
    return np.linalg.norm(pred - gt, axis=-1).mean(axis=-1) * _MM


# ------------------------------------------------------------------- pose error
def _mpjpe_frames(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    hp = pred[:, _HIPS, :].mean(axis=1, keepdims=True)
    hg = gt[:, _HIPS, :].mean(axis=1, keepdims=True)
    return _frame_errors(pred - hp, gt - hg)


def mpjpe(pred: Any, gt: Any) -> float:
    """Mean per-joint position error after hip-midpoint centring.

    MPJPE = mean_t mean_j || (p_tj - h^p_t) - (g_tj - h^g_t) ||, with
    h_t = (x_t,left_hip + x_t,right_hip) / 2 (joints 1 and 2) in each sequence.

    Args:
        pred: (T, 24, 3) predicted joints in world [m].
        gt: (T, 24, 3) ground-truth joints in world [m].

    Returns:
        MPJPE [mm].

    Raises:
        InputError: Wrong shapes, different lengths or non-finite values.
    """
    return _mean(_mpjpe_frames(*_pair(pred, gt)))


def _pa_frames(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    aligned = np.empty_like(pred)
    for t in range(pred.shape[0]):
        aligned[t] = apply_similarity(umeyama(pred[t], gt[t], with_scale=True), pred[t])
    return _frame_errors(aligned, gt)


def pa_mpjpe(pred: Any, gt: Any) -> float:
    """Procrustes-aligned MPJPE: a similarity fitted per frame.

    PA-MPJPE = mean_t mean_j || s_t R_t p_tj + t_t - g_tj ||, where (s_t, R_t, t_t)
    is the least-squares similarity (Umeyama, scale s_t > 0, R_t in SO(3): no
    reflection) from the 24 predicted joints of frame t onto the ground truth.

    Args:
        pred: (T, 24, 3) predicted joints [m].
        gt: (T, 24, 3) ground-truth joints [m].

    Returns:
        PA-MPJPE [mm].

    Raises:
        InputError: Wrong shapes, different lengths or non-finite values.
    """
    return _mean(_pa_frames(*_pair(pred, gt)))


def _windowed_frames(
    pred: np.ndarray, gt: np.ndarray, window: int, n_fit: int | None
) -> np.ndarray:
    T = pred.shape[0]
    out = np.empty(T)
    for start in range(0, T, window):
        stop = min(start + window, T)
        fit_stop = stop if n_fit is None else min(start + n_fit, stop)
        sim = umeyama(
            pred[start:fit_stop].reshape(-1, 3), gt[start:fit_stop].reshape(-1, 3), with_scale=True
        )
        out[start:stop] = _frame_errors(apply_similarity(sim, pred[start:stop]), gt[start:stop])
    return out


def w_mpjpe(pred: Any, gt: Any, window: int = 100, n_fit: int = 2) -> float:
    """World MPJPE: a similarity fitted on the first frames of each window.

    The sequence is cut into windows of ``window`` frames ([0, w), [w, 2w), ...,
    the last one possibly shorter; a sequence shorter than one window is one
    window). In each window the similarity (s, R, t) (Umeyama with scale) is
    fitted on the joints of its first ``n_fit`` frames (all its frames if it has
    fewer) and applied to every frame of the window:
    W-MPJPE = mean_t mean_j || s R p_tj + t - g_tj ||. No hip centring.

    Args:
        pred: (T, 24, 3) predicted joints in world [m].
        gt: (T, 24, 3) ground-truth joints in world [m].
        window: Window length [frames] (paper: 100).
        n_fit: Frames at the start of each window used for the fit (paper: 2).

    Returns:
        W-MPJPE [mm].

    Raises:
        InputError: Wrong shapes, lengths, window or n_fit, or non-finite values.
    """
    p, g = _pair(pred, gt)
    return _mean(
        _windowed_frames(p, g, _positive_int(window, "window"), _positive_int(n_fit, "n_fit"))
    )


def wa_mpjpe(pred: Any, gt: Any, window: int = 100) -> float:
    """World-aligned MPJPE: a similarity fitted on all frames of each window.

    Like :func:`w_mpjpe`, but the similarity of each window is fitted on the
    joints of all its frames: WA-MPJPE = mean_t mean_j || s R p_tj + t - g_tj ||.

    Args:
        pred: (T, 24, 3) predicted joints in world [m].
        gt: (T, 24, 3) ground-truth joints in world [m].
        window: Window length [frames] (paper: 100).

    Returns:
        WA-MPJPE [mm].

    Raises:
        InputError: Wrong shapes, lengths or window, or non-finite values.
    """
    p, g = _pair(pred, gt)
    return _mean(_windowed_frames(p, g, _positive_int(window, "window"), None))


# ------------------------------------------------------------------- trajectory
def _root(value: Any, field: str, n_frames: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 3 and arr.shape[1:] == (24, 3):
        arr = arr[:, 0, :]
    arr = check_shape(arr, (n_frames, 3), "root", field)
    if arr.shape[0] < 1:
        raise InputError(field, "root", "at least 1 frame", "0 frames")
    return arr


def rte_errors(pred_root: Any, gt_root: Any) -> tuple[np.ndarray, float]:
    """The per-frame root errors behind :func:`rte`, as vectors.

    Args:
        pred_root: (T, 3) predicted root positions [m], or (T, 24, 3) joints.
        gt_root: (T, 3) ground-truth root positions [m], or (T, 24, 3) joints.

    Returns:
        ``(e, L)``: e (T, 3) = R r^p_t + t - r^g_t after the rigid (Umeyama, no
        scale) fit of the whole trajectory [m], and the ground-truth path length
        L [m]; RTE = mean_t ||e_t|| / L * 100. e is NaN when L = 0.

    Raises:
        InputError: Wrong shapes, different lengths or non-finite values.
    """
    p = _root(pred_root, "pred")
    g = _root(gt_root, "gt", p.shape[0])
    return _rte_vectors(p, g)


def _rte_vectors(pred_root: np.ndarray, gt_root: np.ndarray) -> tuple[np.ndarray, float]:
    length = float(np.linalg.norm(np.diff(gt_root, axis=0), axis=-1).sum())
    if not length > 0:
        return np.full(gt_root.shape, np.nan), length
    sim = umeyama(pred_root, gt_root, with_scale=False)
    return apply_similarity(sim, pred_root) - gt_root, length


def _rte_frames(pred_root: np.ndarray, gt_root: np.ndarray) -> np.ndarray:
    err, length = _rte_vectors(pred_root, gt_root)
    return np.linalg.norm(err, axis=-1) / length * 100.0


def rte(pred_root: Any, gt_root: Any) -> float:
    """Root translation error, % of the ground-truth path length (WHAM).

    A rigid transform (R, t) (Umeyama, no scale) is fitted from the whole
    predicted root trajectory onto the ground truth, then
    RTE = mean_t || R r^p_t + t - r^g_t || / L * 100, with the path length
    L = sum_t || r^g_{t+1} - r^g_t ||.

    Args:
        pred_root: (T, 3) predicted root (pelvis) positions [m], or (T, 24, 3)
            joints (joint 0, the pelvis, is used).
        gt_root: (T, 3) ground-truth root positions [m], or (T, 24, 3) joints.

    Returns:
        RTE [%]; ``nan`` when the ground-truth root does not move (L = 0, which
        includes T = 1), since the error cannot be normalised.

    Raises:
        InputError: Wrong shapes, different lengths or non-finite values.
    """
    p = _root(pred_root, "pred")
    g = _root(gt_root, "gt", p.shape[0])
    return _mean(_rte_frames(p, g))


# ------------------------------------------------------------------- smoothness
def _jitter_frames(pred: np.ndarray, fps: float) -> np.ndarray:
    if pred.shape[0] < 4:
        return np.empty(0)
    d3 = pred[3:] - 3.0 * pred[2:-1] + 3.0 * pred[1:-2] - pred[:-3]
    return np.linalg.norm(d3, axis=-1).mean(axis=-1) * fps**3 / 10.0


def jitter(pred: Any, fps: float = 60.0) -> float:
    """Jitter: mean norm of the third finite difference (WHAM convention).

    jitter = mean_t mean_j || p_{t+3,j} - 3 p_{t+2,j} + 3 p_{t+1,j} - p_{t,j} || fps^3 / 10,
    over t = 0 .. T-4, i.e. the jerk [m/s^3] expressed in units of 10 m/s^3.
    Joints are taken in world as given (no centring).

    Args:
        pred: (T, 24, 3) predicted joints [m].
        fps: Frame rate [1/s].

    Returns:
        Jitter [10 m/s^3]; ``nan`` when T < 4 (no third difference exists).

    Raises:
        InputError: Wrong shape, non-finite values or a bad fps.
    """
    return _mean(_jitter_frames(_joints(pred, "pred"), _fps(fps)))


def _speeds(x: np.ndarray, fps: float) -> np.ndarray:
    return np.linalg.norm(np.diff(x, axis=0), axis=-1) * fps


def _smooth_frames(pred: np.ndarray, gt: np.ndarray, fps: float) -> np.ndarray:
    if pred.shape[0] < 2:
        return np.empty(0)
    return np.abs(_speeds(pred, fps) - _speeds(gt, fps)).mean(axis=-1) * _MM


def smoothness_error(pred: Any, gt: Any, fps: float = 60.0) -> float:
    """PhysCap-style smoothness error: difference of joint speeds.

    e_smooth = mean_t mean_j | ||p_{t+1,j} - p_{t,j}|| - ||g_{t+1,j} - g_{t,j}|| | fps,
    over t = 0 .. T-2 (world joints, no centring).

    Args:
        pred: (T, 24, 3) predicted joints [m].
        gt: (T, 24, 3) ground-truth joints [m].
        fps: Frame rate [1/s].

    Returns:
        Smoothness error [mm/s]; ``nan`` when T < 2.

    Raises:
        InputError: Wrong shapes, different lengths, non-finite values or a bad fps.
    """
    p, g = _pair(pred, gt)
    return _mean(_smooth_frames(p, g, _fps(fps)))


# ------------------------------------------------------------------------- feet
def _foot_points(joints: np.ndarray) -> np.ndarray:
    """(T, 4, 3) sole points left_heel, left_toe, right_heel, right_toe [m].

    :func:`physdyn.contacts.foot_points_from_joints` at the size of the legs the
    joints themselves show (:func:`physdyn.contacts.leg_scale`).
    """
    from physdyn.contacts import foot_points_from_joints, leg_scale

    return foot_points_from_joints(joints, scale=leg_scale(joints))


def _feet(value: Any, field: str, n_frames: int | None = None) -> np.ndarray:
    """Foot points (T, 4, 3) from joints (T, 24, 3) or given foot points (T, 4, 3)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 3 and arr.shape[1:] == (24, 3):
        return _foot_points(_joints(arr, field, n_frames))
    arr = check_shape(arr, (n_frames, 4, 3), "joints (T, 24, 3) or foot points", field)
    if arr.shape[0] < 1:
        raise InputError(field, "joints", "at least 1 frame", "0 frames")
    return arr


def _toes(value: Any, field: str, n_frames: int | None = None) -> np.ndarray:
    """Toe points (T, 2, 3) [left, right] from joints, foot points or toe points."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 3 and arr.shape[1:] == (2, 3):
        arr = check_shape(arr, (n_frames, 2, 3), "toes", field)
        if arr.shape[0] < 1:
            raise InputError(field, "toes", "at least 1 frame", "0 frames")
        return arr
    if not (arr.ndim == 3 and arr.shape[1:] in ((24, 3), (4, 3))):
        raise InputError(
            field,
            "joints",
            "joints (T, 24, 3), foot points (T, 4, 3) or toe points (T, 2, 3)",
            f"{arr.shape}",
        )
    return _feet(arr, field, n_frames)[:, _TOES, :]


def _contacts(value: Any, n_frames: int) -> np.ndarray:
    """(T, 4) labels in [0, 1], order left_heel, left_toe, right_heel, right_toe."""
    c = check_shape(value, (n_frames, 4), "contacts", "contacts")
    check_unit_range(c, "contacts", "contacts")
    return c


def _sliding_steps(
    toes: np.ndarray, contacts: np.ndarray | None, gt_toes: np.ndarray | None
) -> np.ndarray:
    """(T-1, 2) toe displacement of each step [mm]; NaN where the toe is not in contact."""
    step = np.linalg.norm(np.diff(toes, axis=0), axis=-1)  # (T-1, 2) [m]
    if contacts is not None:
        on = contacts[:, _TOES] >= _CONTACT_THRESHOLD
        mask = on[:-1] & on[1:]
    else:
        assert gt_toes is not None
        mask = np.linalg.norm(np.diff(gt_toes, axis=0), axis=-1) < _STATIC_TOE_STEP
    return np.where(mask, step * _MM, np.nan)


def _sliding_samples(
    toes: np.ndarray, contacts: np.ndarray | None, gt_toes: np.ndarray | None
) -> np.ndarray:
    steps = _sliding_steps(toes, contacts, gt_toes)
    return steps[np.isfinite(steps)]


def _sliding_inputs(
    pred: Any, contacts: Any, gt: Any
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    toes = _toes(pred, "pred")
    T = toes.shape[0]
    c = None if contacts is None else _contacts(contacts, T)
    g = None if gt is None else _toes(gt, "gt", T)
    if c is None and g is None:
        raise InputError(
            "foot_sliding", "contacts", "ground-truth contact labels or gt joints", "neither"
        )
    return toes, c, g


def foot_sliding(pred: Any, contacts: Any = None, gt: Any = None) -> float:
    """Foot sliding: displacement per frame of the toe points while in contact.

    sliding = mean over {(t, k) : toe k in contact over t -> t+1} of
    || toe_k(t+1) - toe_k(t) ||, with k in {left toe, right toe}.
    Contact over a step t -> t+1 comes from the ground-truth labels when
    ``contacts`` is given (toe columns 1 and 3 >= 0.5 at both t and t+1), else
    from the ground-truth toe moving less than 1 cm over that step.

    Args:
        pred: Predicted joints (T, 24, 3) [m] (toe = foot joint 10/11 moved 2 cm
            down the foot, :func:`physdyn.contacts.foot_points_from_joints`),
            foot points (T, 4, 3) in the order left_heel, left_toe, right_heel,
            right_toe, or toe points (T, 2, 3) [left, right].
        contacts: Optional (T, 4) ground-truth labels in [0, 1], order
            left_heel, left_toe, right_heel, right_toe.
        gt: Ground-truth joints / foot points / toe points (same forms as
            ``pred``); required when ``contacts`` is None.

    Returns:
        Foot sliding [mm per frame]; ``nan`` when no toe is ever in contact
        (or T < 2).

    Raises:
        InputError: Wrong shapes, non-finite values, or neither contacts nor gt.
    """
    return _mean(_sliding_samples(*_sliding_inputs(pred, contacts, gt)))


def foot_sliding_steps(pred: Any, contacts: Any = None, gt: Any = None) -> np.ndarray:
    """The samples of :func:`foot_sliding`, step by step.

    Args:
        pred: Predicted joints, foot points or toe points, as for :func:`foot_sliding`.
        contacts: Optional (T, 4) ground-truth labels, as for :func:`foot_sliding`.
        gt: Ground-truth joints / foot / toe points; required without ``contacts``.

    Returns:
        (T-1, 2) displacement ``|| toe_k(t+1) - toe_k(t) ||`` [mm] of the left and
        right toe over step t -> t+1 where that toe is in contact, ``nan`` where it
        is not; ``nanmean`` of it is :func:`foot_sliding`, its ``nansum`` over
        time the distance the planted toes travelled.

    Raises:
        InputError: As :func:`foot_sliding`.
    """
    return _sliding_steps(*_sliding_inputs(pred, contacts, gt))


def _heights(scene: Any, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    if scene is None:
        return np.zeros_like(x)
    h = scene.height(x, z)
    if isinstance(h, tuple):  # (heights, outside-grid flag)
        h = h[0]
    h = np.asarray(h, dtype=np.float64)
    if h.shape != x.shape:
        h = np.broadcast_to(h, x.shape)
    check_finite(h, "height", "scene")
    return h


def foot_clearance(pred: Any, scene: Any = None) -> np.ndarray:
    """Per-frame signed clearance of the lowest foot point above the scene.

    c_t = min_k ( y_tk - h(x_tk, z_tk) ) over the 4 sole points (heels and toes);
    with a :class:`physdyn.scene.Scene`, its :meth:`~physdyn.scene.Scene.clearance`
    (under an overhang, the distance to what the point stands on).

    Args:
        pred: Joints (T, 24, 3) [m] or foot points (T, 4, 3).
        scene: A :class:`physdyn.scene.Scene`, or any object with a vectorised
            ``height(x, z)``; ``None`` = flat floor at y = 0.

    Returns:
        (T,) clearance [m]; negative = penetrating.
    """
    feet = _feet(pred, "pred")
    if hasattr(scene, "clearance"):
        c = np.asarray(scene.clearance(feet), dtype=np.float64)
        check_finite(c, "clearance", "scene")
        return c.min(axis=-1)
    h = _heights(scene, feet[..., 0], feet[..., 2])
    return (feet[..., 1] - h).min(axis=-1)


def _scene_frames(pred: Any, scene: Any) -> dict[str, np.ndarray]:
    c = foot_clearance(pred, scene)
    return {
        "penetration_pct": (c < 0).astype(np.float64) * 100.0,
        "penetration_mm": np.maximum(0.0, -c) * _MM,
        "above_mm": np.maximum(0.0, c) * _MM,
    }


def scene_metrics(pred: Any, scene: Any = None) -> dict[str, float]:
    """Penetration and floating of the feet against the scene.

    With the per-frame clearance c_t of :func:`foot_clearance`:
    penetration_pct = 100 * mean_t [c_t < 0];
    penetration_mm = 1000 * mean_t max(0, -c_t);
    above_mm = 1000 * mean_t max(0, c_t).

    Args:
        pred: Joints (T, 24, 3) [m] or foot points (T, 4, 3).
        scene: Object with ``height(x, z)``; ``None`` = flat floor at y = 0.

    Returns:
        ``{"penetration_pct": %, "penetration_mm": mm, "above_mm": mm}``.
    """
    return {k: _mean(v) for k, v in _scene_frames(pred, scene).items()}


def penetration_pct(pred: Any, scene: Any = None) -> float:
    """Percentage of frames whose lowest foot point is below the scene (c_t < 0), [%]."""
    return scene_metrics(pred, scene)["penetration_pct"]


def penetration_mm(pred: Any, scene: Any = None) -> float:
    """Mean over all frames of max(0, -c_t), the depth of the lowest foot point [mm]."""
    return scene_metrics(pred, scene)["penetration_mm"]


def above_mm(pred: Any, scene: Any = None) -> float:
    """Mean over all frames of max(0, c_t), the height of the lowest foot point [mm]."""
    return scene_metrics(pred, scene)["above_mm"]


# --------------------------------------------------------------------- evaluate
def _samples(
    pred: Any,
    gt: Any,
    fps: float,
    scene: Any,
    contacts: Any,
    window: int,
    n_fit: int = 2,
    pred_feet: Any = None,
    gt_feet: Any = None,
) -> dict[str, np.ndarray]:
    """Per-frame (per-sample) values of every metric, keyed as in METRIC_KEYS."""
    p, g = _pair(pred, gt)
    pf = p if pred_feet is None else _feet(pred_feet, "pred_feet", p.shape[0])
    gf = g if gt_feet is None else _feet(gt_feet, "gt_feet", g.shape[0])
    fps = _fps(fps)
    window = _positive_int(window, "window")
    T = p.shape[0]
    c = None if contacts is None else _contacts(contacts, T)
    out = {
        "MPJPE": _mpjpe_frames(p, g),
        "PA-MPJPE": _pa_frames(p, g),
        "W-MPJPE": _windowed_frames(p, g, window, n_fit),
        "WA-MPJPE": _windowed_frames(p, g, window, None),
        "RTE": _rte_frames(p[:, 0], g[:, 0]),
        "jitter": _jitter_frames(p, fps),
        "smoothness": _smooth_frames(p, g, fps),
        "foot_sliding": _sliding_samples(_toes(pf, "pred"), c, _toes(gf, "gt")),
    }
    if isinstance(scene, str | os.PathLike):  # "flat", "stairs" or a mesh file, as refine takes
        from physdyn.scene import Scene

        scene = Scene.from_spec(str(scene))
    out.update(_scene_frames(pf, scene))
    return out


def evaluate(
    pred_joints: Any,
    gt_joints: Any,
    fps: float = 60.0,
    scene: Any = None,
    contacts: Any = None,
    window: int = 100,
    pred_feet: Any = None,
    gt_feet: Any = None,
) -> dict[str, float]:
    """All benchmark metrics of one sequence.

    Args:
        pred_joints: (T, 24, 3) predicted joints in world [m].
        gt_joints: (T, 24, 3) ground-truth joints in world [m].
        fps: Frame rate [1/s] of both.
        scene: Object with ``height(x, z)`` (:class:`physdyn.scene.Scene`), or a
            :meth:`~physdyn.scene.Scene.from_spec` word or mesh path (``"flat"``);
            ``None`` = flat floor at y = 0.
        contacts: Optional (T, 4) ground-truth contact labels (left_heel,
            left_toe, right_heel, right_toe) for foot sliding; without them,
            contact = ground-truth toe moving < 1 cm per frame.
        window: Window length [frames] of W-MPJPE / WA-MPJPE.
        pred_feet: Optional (T, 4, 3) sole points of the prediction (left_heel,
            left_toe, right_heel, right_toe) [m], e.g. ``body.point_positions(q)[:, 24:]``;
            default approximated from the joints
            (:func:`physdyn.contacts.foot_points_from_joints`). Used by foot
            sliding and the scene metrics.
        gt_feet: The same for the ground truth (foot sliding without labels).

    Returns:
        Floats keyed ``MPJPE``, ``PA-MPJPE``, ``W-MPJPE``, ``WA-MPJPE`` [mm],
        ``RTE`` [%], ``jitter`` [10 m/s^3], ``smoothness`` [mm/s],
        ``foot_sliding`` [mm], ``penetration_pct`` [%], ``penetration_mm``,
        ``above_mm`` [mm]; ``nan`` where undefined (see the module docstring).

    Raises:
        InputError: Wrong shapes, different lengths, NaN, bad fps or window.
    """
    return {
        k: _mean(v)
        for k, v in _samples(
            pred_joints,
            gt_joints,
            fps,
            scene,
            contacts,
            window,
            pred_feet=pred_feet,
            gt_feet=gt_feet,
        ).items()
    }


def evaluate_many(
    sequences: Iterable[Sequence[Any] | Mapping[str, Any]],
    fps: float = 60.0,
    scene: Any = None,
    window: int = 100,
) -> dict[str, float]:
    """The metrics pooled over several sequences, weighted by frames.

    Each metric is the mean of its per-frame values over all frames of all
    sequences (not the mean of per-sequence means), so long sequences weigh more.
    Foot sliding pools its (step, toe) contact samples the same way.

    Args:
        sequences: Items ``(pred, gt)``, ``(pred, gt, contacts)``, or mappings
            with keys ``pred``, ``gt`` and optionally ``fps``, ``scene``,
            ``contacts``, ``pred_feet``, ``gt_feet`` overriding the shared
            arguments. Shapes as in :func:`evaluate`.
        fps: Frame rate [1/s] shared by the sequences (unless overridden).
        scene: Scene shared by the sequences (unless overridden).
        window: Window length [frames] of W-MPJPE / WA-MPJPE.

    Returns:
        The dict of :func:`evaluate`.

    Raises:
        InputError: On any bad sequence (the message names its index) or none.
    """
    pooled: dict[str, list[np.ndarray]] = {k: [] for k in METRIC_KEYS}
    n = 0
    for i, item in enumerate(sequences):
        if isinstance(item, Mapping):
            if "pred" not in item or "gt" not in item:
                raise InputError(
                    f"sequences[{i}]", "pred/gt", "keys 'pred' and 'gt'", f"keys {sorted(item)}"
                )
            kw = {
                "fps": item.get("fps", fps),
                "scene": item.get("scene", scene),
                "contacts": item.get("contacts"),
                "pred_feet": item.get("pred_feet"),
                "gt_feet": item.get("gt_feet"),
            }
            pred, gt = item["pred"], item["gt"]
        else:
            item = tuple(item)
            if len(item) not in (2, 3):
                raise InputError(
                    f"sequences[{i}]",
                    "(item)",
                    "(pred, gt) or (pred, gt, contacts)",
                    f"a sequence of {len(item)} items",
                )
            pred, gt = item[0], item[1]
            kw = {"fps": fps, "scene": scene, "contacts": item[2] if len(item) == 3 else None}
        try:
            s = _samples(pred, gt, window=window, **kw)
        except InputError as exc:
            raise InputError(
                f"sequences[{i}] {exc.source}", exc.field, exc.expected, exc.found, exc.hint
            ) from exc
        for k in METRIC_KEYS:
            pooled[k].append(s[k])
        n += 1
    if n == 0:
        raise InputError("sequences", "(list)", "at least one (pred, gt) sequence", "none")
    return {k: _mean(np.concatenate(v)) for k, v in pooled.items()}


# ------------------------------------------------------------------ diagnostics
def physics_diagnostics(
    contact_forces: Any,
    tau: Any,
    normals: Any = None,
    mass: float = 70.0,
    mu: float = 0.6,
    clearance: Any = None,
) -> dict[str, float]:
    """Physical plausibility of a refined motion (a :class:`RefinedMotion`'s forces).

    With f_tk the contact force of point k at frame t, n_tk its unit surface
    normal, f_n = f . n, f_t = f - f_n n:

    - root residual force  F_t = || tau_t[0:3] || [N], torque M_t = || tau_t[3:6] || [N m]
      (the unactuated "virtual" root wrench; 0 for a perfectly physical motion);
    - friction-cone violation: fraction of (t, k) with ||f_t|| > mu f_n + 1e-6
      or f_n < -1e-6 (pulling);
    - weight share W_t = sum_k f_tk,y / (m g), g = 9.81 m/s^2 (1 = the feet carry
      the body weight, as in quiet standing);
    - with ``clearance`` c_tk (the point's height above the surface at frame t):
      the share of the normal impulse applied at points more than 1 cm above
      the surface, sum_{c > 0.01} f_n / sum f_n (a force at a distance: the QP's
      gate lets a point within ``Config.gate_distance`` push);
    - airborne frames: those whose total normal force sum_k f_n is below 1 % of
      m g. Nothing but the root residual can hold the body up or turn it there
      (in true flight it is 0 and the centre of mass falls at g): their share of
      the frames and their mean root residual force and torque.

    Args:
        contact_forces: (T, 4, 3) contact forces in world [N].
        tau: (T, 75) generalised forces; tau[:, :6] is the root residual
            (linear [N], angular [N m]).
        normals: (T, 4, 3) surface normals under the points, or None for +y.
        mass: Body mass m [kg].
        mu: Friction coefficient.
        clearance: Optional (T, 4) heights of the points above the surface [m].

    Returns:
        ``root_force_mean``, ``root_force_max`` [N], ``root_torque_mean``,
        ``root_torque_max`` [N m], ``friction_violation`` [fraction in 0..1],
        ``weight_share_mean``, ``weight_share_max`` [body weights],
        ``airborne_share`` [fraction in 0..1], ``root_force_airborne`` [N] and
        ``root_torque_airborne`` [N m] (nan without airborne frames), and with
        ``clearance`` ``force_above_1cm`` [fraction in 0..1; nan without force].

    Raises:
        InputError: Wrong shapes, NaN, zero normals, mass <= 0 or mu < 0.
    """
    f = check_shape(contact_forces, (None, 4, 3), "contact_forces", "physics_diagnostics")
    T = f.shape[0]
    if T < 1:
        raise InputError("physics_diagnostics", "contact_forces", "at least 1 frame", "0 frames")
    tau = check_shape(tau, (T, None), "tau", "physics_diagnostics")
    if tau.shape[1] < 6:
        raise InputError("physics_diagnostics", "tau", f"({T}, 75)", f"{tau.shape}")
    n = _unit_normals(normals, f.shape, "physics_diagnostics")
    mass = check_positive(mass, "mass", "physics_diagnostics", "a positive mass [kg]")
    mu = check_at_least(mu, 0.0, "mu", "physics_diagnostics", "a friction coefficient >= 0")
    fn = (f * n).sum(axis=-1)
    ft = np.linalg.norm(f - fn[..., None] * n, axis=-1)
    bad = (ft > mu * fn + 1e-6) | (fn < -1e-6)
    rf = np.linalg.norm(tau[:, 0:3], axis=-1)
    rm = np.linalg.norm(tau[:, 3:6], axis=-1)
    share = f[..., 1].sum(axis=-1) / (mass * _G)
    air = _airborne(fn, mass)
    return {
        "root_force_mean": float(rf.mean()),
        "root_force_max": float(rf.max()),
        "root_torque_mean": float(rm.mean()),
        "root_torque_max": float(rm.max()),
        "friction_violation": float(bad.mean()),
        "weight_share_mean": float(share.mean()),
        "weight_share_max": float(share.max()),
        "airborne_share": float(air.mean()),
        "root_force_airborne": float(rf[air].mean()) if air.any() else float("nan"),
        "root_torque_airborne": float(rm[air].mean()) if air.any() else float("nan"),
        **_force_above(fn, clearance, T),
    }


#: A frame is airborne when its feet push with less than this share of the body weight.
AIRBORNE_SHARE = 0.01


def _airborne(fn: np.ndarray, mass: float) -> np.ndarray:
    return fn.sum(axis=-1) < AIRBORNE_SHARE * mass * _G


def _unit_normals(normals: Any, shape: tuple[int, ...], source: str) -> np.ndarray:
    """(T, 4, 3) unit normals under the foot points: ``normals`` normalised, or +y."""
    if normals is None:
        n = np.zeros(shape)
        n[..., 1] = 1.0
        return n
    n = check_shape(normals, shape, "normals", source)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise InputError(source, "normals", "non-zero vectors", "a zero normal")
    return n / norm


def airborne_frames(contact_forces: Any, mass: float, normals: Any = None) -> np.ndarray:
    """(T,) bool: the frames in which the feet do not push.

    Those whose total normal contact force is below :data:`AIRBORNE_SHARE` of the
    body weight m g (as in :func:`physics_diagnostics`).

    Args:
        contact_forces: (T, 4, 3) contact forces in world [N].
        mass: Body mass [kg].
        normals: (T, 4, 3) unit surface normals under the points, or None for +y.

    Returns:
        (T,) True where the feet push with less than 1 % of m g.

    Raises:
        InputError: Wrong shapes, NaN, a zero normal, or a mass that is not a
            positive number.
    """
    f = check_shape(contact_forces, (None, 4, 3), "contact_forces", "airborne_frames")
    n = _unit_normals(normals, f.shape, "airborne_frames")
    m = check_positive(mass, "mass", "airborne_frames", "a positive mass [kg]")
    return _airborne((f * n).sum(axis=-1), m)


def _force_above(fn: np.ndarray, clearance: Any, T: int) -> dict[str, float]:
    if clearance is None:
        return {}
    c = check_shape(clearance, (T, 4), "clearance", "physics_diagnostics")
    push = np.maximum(fn, 0.0)
    total = float(push.sum())
    share = float(push[c > 0.01].sum() / total) if total > 0 else float("nan")
    return {"force_above_1cm": share}


# ------------------------------------------------------------------------ table
def _cell(value: Any, decimals: int) -> str:
    if value is None:
        return "-"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    return "n/a" if not np.isfinite(v) else f"{v:.{decimals}f}"


def format_table(
    rows: Mapping[str, Mapping[str, Any]],
    markdown: bool = False,
    columns: Sequence[tuple[str, str, int]] = COLUMNS,
) -> str:
    """A table shaped like the paper's Tables 1 and 2.

    Rows are methods (in the order of ``rows``), columns MPJPE, PA-MPJPE,
    W-MPJPE, WA-MPJPE [mm], RTE [%], Jitter [10 m/s^3], Foot sliding [mm],
    Penetration % [%], Penetration mm, Above mm [mm] (see :data:`COLUMNS`).
    A missing metric prints as ``-``, an undefined (nan) one as ``n/a``.

    Args:
        rows: Method name -> metrics dict (as returned by :func:`evaluate`).
        markdown: A Markdown (GitHub) table instead of aligned plain text.
        columns: (header, key, decimals) per column; :data:`PHYSICS_COLUMNS`
            for :func:`physics_diagnostics` dicts.

    Returns:
        The table, lines joined by newlines (no trailing newline).
    """
    header = ["Method", *(h for h, _, _ in columns)]
    body = [
        [str(name), *(_cell(m.get(key), d) for _, key, d in columns)] for name, m in rows.items()
    ]
    if markdown:
        lines = [
            "| " + " | ".join(header) + " |",
            "|" + "|".join([":---", *["---:"] * len(columns)]) + "|",
        ]
        lines += ["| " + " | ".join(r) + " |" for r in body]
        return "\n".join(lines)
    widths = [max(len(r[i]) for r in [header, *body]) for i in range(len(header))]

    def fmt(r: list[str]) -> str:
        return "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        ).rstrip()

    lines = [fmt(header), "  ".join("-" * w for w in widths)]
    lines += [fmt(r) for r in body]
    return "\n".join(lines)

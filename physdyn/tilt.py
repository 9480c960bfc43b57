"""Tilt correction: a reference whose labelled foot points lie on the scene.

The body's global orientation is among a monocular estimate's largest errors,
and a moving camera's rotation error adds to it in the world (on the accuracy
benchmark's simulated 4D-Humans + SLAM estimates the trunk's up axis is 12-15
deg off at the mean, 20-28 deg at the 90th percentile). Its roll and pitch tilt
the whole body about the pelvis: one planted foot is lifted out of contact while
the other sinks, and a planted foot slides as the tilt changes. The heights of
the points labelled in contact measure that tilt directly (they should all lie on
the surface), whatever the error in the body's height, which the grounding lift
handles (:func:`physdyn.reference.ground_reference`).

Per frame t, with the labelled foot points k, their lever ``r_k = p_k - pelvis``
and clearance ``c_k = y_k - h(x_k, z_k)`` [m], a small world-frame tilt
``w = (w_x, 0, w_z)`` [rad] about the pelvis moves point k up by
``(w x r_k)_y = w_z r_kx - w_x r_kz``, so

    min_{w_x, w_z, b}  sum_k (c_k + w_z r_kx - w_x r_kz + b)^2 + lambda (w_x^2 + w_z^2)

with a free vertical offset b (the body's height is not this step's business) and
the damping lambda [m^2]. One labelled point leaves the tilt to the damping (b
takes its clearance); the heel and the toe of one foot give its pitch, and two
feet both axes. The per-frame tilts are smoothed in time by a Gaussian of
``smoothing`` seconds, normalised over the frames with labels and faded out
where fewer than half the frames around have any (the estimate's orientation
error is slow; a per-frame fit follows the leg-pose noise as well), and applied
as ``R_root <- exp(w) R_root``: the pelvis stays where it is and the body keeps its
pose. ``iterations`` passes re-linearise on the corrected body.

Yaw does not change any height, so it is left alone; roll shows only while both
feet are down. On the accuracy benchmark (``Config.tilt_correction``,
benchmarks/RESULTS.md) the correction, with the labels re-estimated on the
corrected body, took ``default``'s MPJPE from 112 to 92.3 mm against the input's
123.2; the numbers of each choice, and why the gain depends on how much the
estimate leans, are in the docstring of :class:`physdyn.Config`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError, check_shape

if TYPE_CHECKING:
    from physdyn.body import Humanoid
    from physdyn.scene import Scene

__all__ = ["DAMPING", "SMOOTHING", "correct_tilt", "tilt_angles"]

#: Damping lambda of the per-frame fit [m^2], and the Gaussian smoothing of the tilt [s].
DAMPING, SMOOTHING = 0.02, 0.3


def tilt_angles(
    points: Any, pelvis: Any, contact: Any, clearance: Any, damping: float = DAMPING
) -> np.ndarray:
    """Per-frame least-squares tilt that puts the labelled points on the surface.

    Args:
        points: (T, K, 3) foot points [m], world frame (y up).
        pelvis: (T, 3) pelvis positions [m], the centre of the tilt.
        contact: (T, K) bool, the points labelled in contact.
        clearance: (T, K) clearance c = y - h(x, z) of the points [m].
        damping: lambda [m^2] (> 0).

    Returns:
        (T, 3) world-frame rotation vectors (w_x, 0, w_z) [rad], the minimiser of
        the module's cost for each frame; zero on frames without a labelled point.

    Raises:
        InputError: Shapes that do not match, or damping <= 0.
    """
    p = check_shape(points, (None, None, 3), "points", "tilt_angles")
    T, K = p.shape[:2]
    root = check_shape(pelvis, (T, 3), "pelvis", "tilt_angles")
    c = check_shape(clearance, (T, K), "clearance", "tilt_angles")
    on = np.asarray(contact, dtype=bool)
    if on.shape != (T, K):
        raise InputError("tilt_angles", "contact", f"an array {(T, K)}", f"{on.shape}")
    if not np.isfinite(damping) or damping <= 0:
        raise InputError("tilt_angles", "damping", "a positive number [m^2]", repr(damping))
    r = p - root[:, None]
    # Row of point k: d(height)/d(w_x, w_z, b) = (-r_z, r_x, 1); target -c_k.
    J = np.stack([-r[..., 2], r[..., 0], np.ones((T, K))], axis=-1)  # (T, K, 3)
    w = on.astype(np.float64)
    H = np.einsum("tki,tk,tkj->tij", J, w, J) + np.diag([damping, damping, 1e-9])
    g = np.einsum("tki,tk,tk->ti", J, w, -np.where(on, c, 0.0))
    x = np.linalg.solve(H, g[..., None])[..., 0]
    out = np.zeros((T, 3))
    out[:, 0], out[:, 2] = x[:, 0], x[:, 1]
    return out


def correct_tilt(
    q: Any,
    contact: Any,
    body: Humanoid,
    scene: Scene,
    fps: float,
    smoothing: float = SMOOTHING,
    damping: float = DAMPING,
    iterations: int = 2,
    beside_depth: float | None = None,
) -> np.ndarray:
    """The configurations with the body tilted about its pelvis onto its contacts.

    Args:
        q: (T, 99) configurations (pelvis position [m], quaternions xyzw).
        contact: (T, 4) bool, the foot points (left_heel, left_toe, right_heel,
            right_toe) in contact.
        body: The humanoid of ``q``.
        scene: The scene whose height map h(x, z) the points should lie on.
        fps: Frame rate [1/s].
        smoothing: Gaussian standard deviation of the tilt over time [s] (0: none).
        damping: lambda of the per-frame fit [m^2] (see :func:`tilt_angles`).
        iterations: Passes, each fitted on the body the previous one corrected.
        beside_depth: A point this far below a top [m], nearer a side of the solid,
            is beside it (:meth:`physdyn.scene.Scene.clearance`): it is tilted onto
            the surface out through that side; None: onto the top.

    Returns:
        (T, 99) configurations: only the root orientation (columns 3:7) changes.

    Raises:
        InputError: Shapes that do not match, or a negative smoothing, a
            non-positive damping or fewer than 1 iteration.
    """
    qs = check_shape(q, (None, body.model.nq), "q", "correct_tilt").copy()
    T = qs.shape[0]
    on = check_shape(np.asarray(contact, dtype=np.float64), (T, 4), "contact") > 0.5
    if not np.isfinite(smoothing) or smoothing < 0:
        raise InputError(
            "correct_tilt", "smoothing", "a non-negative duration [s]", repr(smoothing)
        )
    if int(iterations) < 1:
        raise InputError("correct_tilt", "iterations", "1 or more", repr(iterations))
    labelled = on.any(axis=1).astype(np.float64)
    sigma = smoothing * float(fps)
    for _ in range(int(iterations)):
        feet = body.foot_positions(qs)
        clearance = scene.clearance(feet, beside_depth=beside_depth, exact=False)
        tilt = tilt_angles(feet, qs[:, :3], on, clearance, damping)
        if sigma > 0 and T > 1:
            weight = gaussian_filter1d(labelled, sigma, mode="nearest")
            tilt = gaussian_filter1d(tilt * labelled[:, None], sigma, axis=0, mode="nearest")
            # Normalised over the labelled frames, faded where they are sparse.
            tilt *= (np.minimum(weight / 0.5, 1.0) / np.maximum(weight, 1e-6))[:, None]
        rot = Rotation.from_rotvec(tilt) * Rotation.from_quat(qs[:, 3:7])
        qs[:, 3:7] = rot.as_quat()
    return qs

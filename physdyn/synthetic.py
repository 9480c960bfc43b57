"""Procedural motion on the SMPL skeleton: a walk whose planted feet do not slide.

The package ships no recorded motion, so the demo, the examples and the tests
use :func:`walk` as ground truth and :func:`corrupt` as a stand-in for a
monocular estimate of it.

How :func:`walk` builds the motion (world frame: y up, metres, the subject
walks along +z, +x is its left):

1. **Footholds.** Heel positions alternate left / right every ``step_length``
   along +z. With a scene, each foothold is moved back (never forward) until
   the whole sole rests on one level surface and the rise from the previous
   foothold is at most ``max_rise``: on a staircase the walk goes step over
   step, one tread per step, and slows down because the timing is fixed.
2. **Feet.** Each foothold is a stance phase: heel strike (toes up, the foot
   rolls about the fixed heel point), foot flat, heel off (the foot rolls about
   the fixed toe point). Between two footholds of a foot the swing moves the
   ankle on a minimum-jerk path lifted by a bump sized so that the sole clears
   the surface under it (risers included) by ``clearance``.
3. **Pelvis.** Forward progression through the midpoints of the two ankles at
   every heel strike (a cubic spline), lateral sway towards the stance foot,
   a vertical bob, pelvic rotation, list and tilt. Its height is the nominal
   walking height capped by what both legs can reach, then smoothed by an
   erosion + truncated Gaussian so the cap still holds exactly.
4. **Legs.** Analytic two-link IK per frame: the knee is a hinge about its
   local x axis, its angle set by the hip-ankle distance; the hip is a ball
   joint whose twist keeps the knee axis along the foot's lateral axis; the
   ankle rotation makes the foot take its planned world orientation (sole
   parallel to the local ground while flat).
5. **Upper body.** The spine counter-rotates the pelvis, the arms hang and
   swing in antiphase with the legs, the elbows bend slightly.

Planted foot points are exactly fixed (the foot is a rigid body rotating about
its fixed point), so sliding is at floating-point level; see the tests.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d, minimum_filter1d
from scipy.spatial.transform import Rotation

from physdyn.body import Humanoid
from physdyn.errors import InputError
from physdyn.motion import Motion
from physdyn.scene import Scene
from physdyn.skeleton import JOINT_NAMES

__all__ = ["WalkPlan", "corrupt", "plan_footholds", "walk"]

_J = {n: i for i, n in enumerate(JOINT_NAMES)}
_SIDES = ("left", "right")

# Gait timing as fractions of the step period T_s (one step = half a stride).
_DOUBLE_SUPPORT = 0.2  # stance = (1 + 0.2) T_s, i.e. 60 % of the stride
_FLAT_AT = 0.15  # heel strike -> foot flat, fraction of stance
_HEEL_OFF_AT = 0.6  # heel off starts, fraction of stance
_HEEL_STRIKE_PITCH = np.radians(15.0)  # toes up at heel strike
_TOE_OFF_PITCH = np.radians(30.0)  # heel up at toe off
_REACH = 0.985  # legs never fully straight (the knee angle is singular there)


@dataclass(frozen=True)
class WalkPlan:
    """The footholds of a walk.

    Attributes:
        heel: (M, 3) world heel point of each foothold [m] (on the surface).
        side: (M,) 0 = left foot, 1 = right foot.
        strike: (M,) heel-strike time of each foothold [s]; the motion starts at 0.
        step_period: Time between two heel strikes T_s [s].
    """

    heel: np.ndarray
    side: np.ndarray
    strike: np.ndarray
    step_period: float


# ---------------------------------------------------------------- small helpers
def _minjerk(u: np.ndarray | float) -> np.ndarray:
    """Minimum-jerk blend 10u^3 - 15u^4 + 6u^5 of u clipped to [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def _rx(a: np.ndarray | float) -> np.ndarray:
    """(..., 3, 3) rotations about x by angles a [rad]."""
    return Rotation.from_rotvec(np.multiply.outer(np.atleast_1d(a), [1.0, 0.0, 0.0])).as_matrix()


def _surface_height(scene: Scene | None, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    if scene is None:
        return np.zeros(np.broadcast(x, z).shape)
    h = scene.height(x, z)
    return np.asarray(h[0] if isinstance(h, tuple) else h, dtype=np.float64)


@dataclass(frozen=True)
class _Leg:
    """Rest geometry of one leg of a body (all in the SMPL rest frame) [m]."""

    hip: np.ndarray  # hip offset from the pelvis
    thigh: np.ndarray  # knee offset from the hip
    shank: np.ndarray  # ankle offset from the knee
    heel: np.ndarray  # heel point offset from the ankle
    toe: np.ndarray  # toe point offset from the ankle (foot joint + toe drop)
    reach: float  # largest hip-ankle distance

    @classmethod
    def of(cls, body: Humanoid, side: str) -> _Leg:
        off = body.skeleton.offsets
        fp = body.foot_point_offsets
        t0, s0 = off[_J[f"{side}_knee"]], off[_J[f"{side}_ankle"]]
        A, B = _knee_coeffs(t0, s0)
        reach = np.sqrt(t0 @ t0 + s0 @ s0 + 2.0 * (t0[0] * s0[0] + np.hypot(A, B)))
        return cls(
            hip=off[_J[f"{side}_hip"]],
            thigh=t0,
            shank=s0,
            heel=fp[f"{side}_heel"][1],
            toe=off[_J[f"{side}_foot"]] + fp[f"{side}_toe"][1],
            reach=float(reach),
        )


def _knee_coeffs(t0: np.ndarray, s0: np.ndarray) -> tuple[float, float]:
    """A, B with t0 . Rx(theta) s0 = t0x s0x + A cos(theta) + B sin(theta)."""
    return (
        float(t0[1] * s0[1] + t0[2] * s0[2]),
        float(t0[2] * s0[1] - t0[1] * s0[2]),
    )


# ---------------------------------------------------------------------- planning
def plan_footholds(
    body: Humanoid,
    n_steps: int,
    step_length: float,
    step_period: float,
    scene: Scene | None = None,
    step_width: float | None = None,
    max_rise: float = 0.2,
) -> WalkPlan:
    """Footholds along +z, alternating left / right, fitted to the scene.

    Footholds 0 and 1 (left, right) are planted before the motion starts;
    foothold k strikes at ``(k - 2) * step_period``, so ``n_steps`` footholds
    strike during the motion.

    Args:
        body: The walker.
        n_steps: Footholds struck during the motion (>= 1).
        step_length: Nominal heel-to-heel distance along z between consecutive
            footholds [m].
        step_period: Time between heel strikes [s].
        scene: Surface to walk on (``None``: flat floor at y = 0).
        step_width: Lateral distance between the left and right heels [m];
            default 0.75 of the rest-pose ankle distance.
        max_rise: Largest height difference between consecutive footholds [m].

    Returns:
        The :class:`WalkPlan`.
    """
    sk = body.skeleton
    ankles = sk.rest_joints[[_J["left_ankle"], _J["right_ankle"]]]
    width = 0.75 * float(ankles[0, 0] - ankles[1, 0]) if step_width is None else step_width
    x_mid = float(ankles[:, 0].mean())
    legs = [_Leg.of(body, s) for s in _SIDES]
    M = n_steps + 2
    side = np.arange(M) % 2
    heel = np.zeros((M, 3))
    # Sole footprint relative to the heel: heel - 3 cm .. toe + 3 cm, +-3 cm wide.
    fz = np.linspace(-0.03, legs[0].toe[2] - legs[0].heel[2] + 0.03, 9)
    fx = np.array([-0.03, 0.0, 0.03])
    prev_z, prev_h = -1.5 * step_length - step_length, None
    for k in range(M):
        x = x_mid + (0.5 if side[k] == 0 else -0.5) * width
        nominal = prev_z + step_length
        chosen = None
        for back in np.arange(0.0, 0.8 * step_length, 0.01):
            z = nominal - back
            hs = _surface_height(scene, x + fx[:, None], z + fz[None, :])
            flat = float(hs.max() - hs.min()) < 2e-3
            h = float(_surface_height(scene, np.array(x), np.array(z)))  # under the heel
            if flat and (prev_h is None or abs(h - prev_h) <= max_rise):
                chosen = (z, h)
                break
        if chosen is None:  # no level spot within reach: keep the nominal one
            z = nominal
            chosen = (z, float(_surface_height(scene, np.array(x), np.array(z))))
        heel[k] = (x, chosen[1], chosen[0])
        prev_z, prev_h = chosen
    strike = (np.arange(M) - 2.0) * step_period
    return WalkPlan(heel=heel, side=side, strike=strike, step_period=float(step_period))


# --------------------------------------------------------------------------- feet
def _stance_pose(leg: _Leg, heel: np.ndarray, tau: float, stance: float) -> np.ndarray:
    """Ankle (3,) position and pitch of a planted foot ``tau`` s after heel strike.

    Returns:
        (4,) ``[x, y, z, pitch]``; pitch > 0 = toes up, the foot rotates about
        its lateral axis (world x).
    """
    toe_fixed = heel + (leg.toe - leg.heel)  # the toe point while the foot is flat
    u = tau / stance
    if u < _FLAT_AT:  # rolling down about the fixed heel
        p = _HEEL_STRIKE_PITCH * (1.0 - _minjerk(u / _FLAT_AT))
        R = _rx(-p)[0]
        return np.append(heel - R @ leg.heel, p)
    if u <= _HEEL_OFF_AT:
        return np.append(heel - leg.heel, 0.0)
    p = -_TOE_OFF_PITCH * _minjerk((u - _HEEL_OFF_AT) / (1.0 - _HEEL_OFF_AT))
    R = _rx(-p)[0]  # about the fixed toe
    return np.append(toe_fixed - R @ leg.toe, p)


def _foot_samples(leg: _Leg, ankle: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(N, 7, 3) points along the sole, heel to toe, for N foot poses."""
    R = _rx(-pitch)
    s = np.linspace(0.0, 1.0, 7)
    local = leg.heel + s[:, None] * (leg.toe - leg.heel)  # (7, 3)
    return ankle[:, None, :] + np.einsum("nij,kj->nki", R, local)


def _foot_track(
    leg: _Leg,
    plan: WalkPlan,
    which: int,
    t: np.ndarray,
    scene: Scene | None,
    clearance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ankle positions (T, 3), pitch (T,) and labels (T, 2) [heel, toe] of one foot."""
    Ts = plan.step_period
    stance = (1.0 + _DOUBLE_SUPPORT) * Ts
    ks = np.flatnonzero(plan.side == which)
    out = np.zeros((len(t), 4))
    labels = np.zeros((len(t), 2))
    for i, ti in enumerate(t):
        past = ks[plan.strike[ks] <= ti + 1e-12]
        k = int(past[-1]) if len(past) else int(ks[0])
        tau = ti - plan.strike[k]
        if tau <= stance or k == ks[-1]:
            out[i] = _stance_pose(leg, plan.heel[k], min(tau, stance), stance)
            u = tau / stance
            labels[i] = (u <= _HEEL_OFF_AT, u >= _FLAT_AT)
    # Swings, one segment at a time: toe-off pose of k -> heel-strike pose of k + 2.
    for a, b in itertools.pairwise(ks):
        t0, t1 = plan.strike[a] + stance, plan.strike[b]
        sel = np.flatnonzero((t > t0) & (t < t1))
        if not len(sel):
            continue
        p0 = _stance_pose(leg, plan.heel[a], stance, stance)
        p1 = _stance_pose(leg, plan.heel[b], 0.0, stance)
        u = (t[sel] - t0) / (t1 - t0)
        pose = p0 + _minjerk(u)[:, None] * (p1 - p0)
        # Up a step: rise first, then move over the tread; down: move first, then drop.
        dy = p1[1] - p0[1]
        rise = plan.heel[b, 1] - plan.heel[a, 1]
        if abs(rise) > 0.02:
            up = rise > 0
            sh = _minjerk((u - 0.25) / 0.75) if up else _minjerk(u / 0.75)
            sy = _minjerk(u / 0.6) if up else _minjerk((u - 0.4) / 0.6)
            pose[:, [0, 2]] = p0[[0, 2]] + sh[:, None] * (p1 - p0)[[0, 2]]
            pose[:, 1] = p0[1] + sy * dy
        bump = 16.0 * u**2 * (1.0 - u) ** 2
        # Lift so the whole sole clears the surface under it by `clearance` mid-swing.
        pts = _foot_samples(leg, pose[:, :3], pose[:, 3])
        surf = _surface_height(scene, pts[..., 0], pts[..., 2])
        deficit = (surf - pts[..., 1]).max(axis=1)
        mask = bump > 0.05
        need = (deficit[mask] + clearance * bump[mask]) / bump[mask] if mask.any() else [0.0]
        amp = max(clearance, float(np.max(need)))
        pose[:, 1] += amp * bump
        out[sel] = pose
    return out[:, :3], out[:, 3], labels


# ------------------------------------------------------------------------- pelvis
def _smooth_below(y: np.ndarray, radius: int) -> np.ndarray:
    """A smooth curve that never exceeds ``y``: erosion, then a truncated Gaussian.

    The Gaussian's kernel is no wider than the erosion window, so every
    smoothed sample averages values that are each <= y at that sample.
    """
    if radius < 1 or len(y) < 3:
        return y.copy()
    e = minimum_filter1d(y, size=2 * radius + 1, mode="nearest")
    return gaussian_filter1d(e, sigma=radius / 3.0, mode="nearest", truncate=3.0)


# ----------------------------------------------------------------------------- IK
def _leg_ik(
    leg: _Leg,
    R_pelvis: np.ndarray,
    hip: np.ndarray,
    ankle: np.ndarray,
    R_foot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local hip, knee, ankle rotations (T, 3, 3) placing the ankle and orienting the foot.

    Args:
        leg: Rest leg geometry.
        R_pelvis: (T, 3, 3) pelvis world rotation.
        hip: (T, 3) hip joint world position [m].
        ankle: (T, 3) ankle target world position [m].
        R_foot: (T, 3, 3) target world rotation of the ankle link.
    """
    t0, s0 = leg.thigh, leg.shank
    w = np.einsum("nji,nj->ni", R_pelvis, ankle - hip)  # target in the pelvis frame
    d = np.linalg.norm(w, axis=1)
    A, B = _knee_coeffs(t0, s0)
    C = 0.5 * (d**2 - t0 @ t0 - s0 @ s0) - t0[0] * s0[0]
    ratio = np.clip(C / np.hypot(A, B), -1.0, 1.0)
    theta = np.arctan2(B, A) + np.arccos(ratio)  # positive = shank swings backwards
    R_knee = _rx(theta)
    v = t0 + np.einsum("nij,j->ni", R_knee, s0)  # hip -> ankle in the hip's rest frame

    def frame(a: np.ndarray, lateral: np.ndarray) -> np.ndarray:
        a = a / np.linalg.norm(a, axis=1, keepdims=True)
        b = lateral - np.sum(lateral * a, axis=1, keepdims=True) * a
        b /= np.linalg.norm(b, axis=1, keepdims=True)
        return np.stack([a, b, np.cross(a, b)], axis=2)  # columns a, b, a x b

    lat_foot = np.einsum("nji,nj->ni", R_pelvis, R_foot[:, :, 0])  # foot x axis, pelvis frame
    src = frame(v, np.broadcast_to([1.0, 0.0, 0.0], v.shape))
    dst = frame(w, lat_foot)
    R_hip = dst @ np.transpose(src, (0, 2, 1))
    R_ankle = np.transpose(R_pelvis @ R_hip @ R_knee, (0, 2, 1)) @ R_foot
    return R_hip, R_knee, R_ankle


# ------------------------------------------------------------------------- walk
def walk(
    body: Humanoid | None = None,
    n_steps: int = 6,
    speed: float = 1.2,
    step_length: float | None = None,
    fps: float = 60.0,
    scene: Scene | None = None,
    *,
    clearance: float = 0.04,
    arm_swing_deg: float = 15.0,
    max_rise: float = 0.2,
) -> Motion:
    """A procedural walk along +z whose planted feet do not slide.

    The motion starts mid-gait (left heel strike at frame 0, the right foot
    behind in heel-off) and ends just after the last heel strike. The step
    timing is fixed by ``step_length / speed``; on stairs the steps are
    shorter (one tread each) so the walk slows down.

    Args:
        body: The walker (default :meth:`Humanoid.default`).
        n_steps: Heel strikes during the motion (>= 1); the duration is about
            ``(n_steps - 0.85) * step_length / speed``.
        speed: Walking speed on the level [m/s].
        step_length: Heel-to-heel distance of one step [m]; default 0.38 x
            the stature (0.65 m at 1.70 m).
        fps: Frame rate [1/s].
        scene: Surface to walk on; footholds are placed on level parts of it
            (``scene.height``) so the walk climbs stairs. ``None``: floor y = 0.
        clearance: Least swing-foot clearance above the surface mid-swing [m].
        arm_swing_deg: Amplitude of the shoulder swing [deg].
        max_rise: Largest rise between consecutive footholds [m].

    Returns:
        :class:`~physdyn.Motion` with ``poses`` (T, 24, 3) axis-angle [rad],
        ``pelvis`` (T, 3) [m], ``fps``, ``contacts`` (T, 4) ground-truth labels
        (left_heel, left_toe, right_heel, right_toe; 1 while that point is
        planted), ``joints`` (T, 24, 3) = ``body.joint_positions`` [m],
        ``height`` and ``mass`` of the body.

    Raises:
        InputError: Non-positive speed, step length, fps or n_steps < 1.
    """
    body = Humanoid.default() if body is None else body
    if int(n_steps) != n_steps or n_steps < 1:
        raise InputError("walk", "n_steps", "an integer >= 1", repr(n_steps))
    L = 0.38 * body.height if step_length is None else float(step_length)
    for name, val in (("speed", speed), ("step_length", L), ("fps", fps)):
        if not np.isfinite(val) or val <= 0:
            raise InputError("walk", name, "a positive number", repr(val))
    Ts = L / float(speed)
    plan = plan_footholds(body, int(n_steps), L, Ts, scene, max_rise=max_rise)
    t_end = plan.strike[-1] + 0.15 * Ts
    T = int(np.floor(t_end * fps)) + 1
    t = np.arange(T) / fps
    legs = [_Leg.of(body, s) for s in _SIDES]

    ankle, pitch, labels = [], [], []
    for i, leg in enumerate(legs):
        a, p, lab = _foot_track(leg, plan, i, t, scene, clearance)
        ankle.append(a)
        pitch.append(p)
        labels.append(lab)
    contacts = np.concatenate(labels, axis=1).astype(np.float64)  # lh, lt, rh, rt

    # --- pelvis orientation: rotation (yaw), list (roll) and a constant tilt.
    t2 = 0.0  # left heel strike (foothold 2)
    ph = np.pi * (t - t2) / Ts
    yaw = -np.radians(4.0) * np.cos(ph)  # left hip forward while the left foot leads
    roll = np.radians(2.5) * np.sin(ph)  # swing side drops
    tilt = np.radians(4.0)
    R_p = (
        Rotation.from_rotvec(np.outer(yaw, [0, 1, 0]))
        * Rotation.from_rotvec(np.outer(roll, [0, 0, 1]))
        * Rotation.from_rotvec([tilt, 0, 0])
    ).as_matrix()

    # --- pelvis position: forward through the ankle midpoints at heel strikes.
    strikes = plan.strike
    keys_t, keys_z, keys_g = [], [], []
    for k in range(1, len(strikes)):
        ti = strikes[k]
        poses = [
            _stance_pose(
                legs[plan.side[j]], plan.heel[j], ti - strikes[j], (1 + _DOUBLE_SUPPORT) * Ts
            )
            for j in (k - 1, k)
        ]
        keys_t.append(ti)
        keys_z.append(0.5 * (poses[0][2] + poses[1][2]))
        keys_g.append(0.5 * (plan.heel[k - 1, 1] + plan.heel[k, 1]))
    key_times = np.asarray(keys_t)
    z = CubicSpline(key_times, keys_z, bc_type="natural")(t)
    ground = np.interp(t, key_times, keys_g)
    ground = gaussian_filter1d(ground, sigma=0.25 * Ts * fps, mode="nearest") if T > 3 else ground
    x = plan.heel[:2, 0].mean() + 0.02 * body.skeleton.scale * np.sin(ph)
    sk = body.skeleton
    stand = float(sk.rest_joints[0, 1] - sk.sole_height)  # pelvis height standing [m]
    bob = -0.012 * sk.scale * np.cos(2.0 * np.pi * (t - 0.1 * Ts) / Ts)
    y_nominal = ground + stand - 0.03 * sk.scale + bob
    y_cap = np.full(T, np.inf)
    for i, leg in enumerate(legs):
        hip_off = R_p @ leg.hip  # (T, 3)
        dxz = np.hypot(x + hip_off[:, 0] - ankle[i][:, 0], z + hip_off[:, 2] - ankle[i][:, 2])
        reach = _REACH * leg.reach
        dy = np.sqrt(np.maximum(reach**2 - dxz**2, 0.0))
        y_cap = np.minimum(y_cap, ankle[i][:, 1] + dy - hip_off[:, 1])
    y = _smooth_below(np.minimum(y_nominal, y_cap), max(1, round(0.15 * fps)))
    pelvis = np.stack([x, y, z], axis=1)

    # --- local rotations.
    R = np.tile(np.eye(3), (T, 24, 1, 1))
    R[:, 0] = R_p
    for i, (side, leg) in enumerate(zip(_SIDES, legs, strict=True)):
        hip = pelvis + R_p @ leg.hip
        R_foot = _rx(-pitch[i])  # heading +z, pitch about the lateral axis
        Rh, Rk, Ra = _leg_ik(leg, R_p, hip, ankle[i], R_foot)
        R[:, _J[f"{side}_hip"]] = Rh
        R[:, _J[f"{side}_knee"]] = Rk
        R[:, _J[f"{side}_ankle"]] = Ra
    # Spine: undo the pelvic rotation and list over three joints, lean slightly.
    counter = (
        Rotation.from_rotvec(np.outer(-yaw / 3, [0, 1, 0]))
        * Rotation.from_rotvec(np.outer(-roll / 3, [0, 0, 1]))
        * Rotation.from_rotvec([-tilt / 3 + np.radians(1.0), 0, 0])
    ).as_matrix()
    for name in ("spine1", "spine2", "spine3"):
        R[:, _J[name]] = counter
    # Arms: lowered from the T-pose, swinging opposite to the leg on their side.
    swing = np.radians(arm_swing_deg) * np.cos(ph)  # + = left arm back
    for side, sgn, beta in (("left", -1.0, swing), ("right", 1.0, -swing)):
        lower = Rotation.from_rotvec([0, 0, sgn * np.radians(75.0)])
        R[:, _J[f"{side}_shoulder"]] = (
            Rotation.from_rotvec(np.outer(beta, [1, 0, 0])) * lower
        ).as_matrix()
        bend = np.radians(15.0) + 0.5 * np.maximum(-beta, 0.0)  # bends more when forward
        R[:, _J[f"{side}_elbow"]] = Rotation.from_rotvec(
            np.outer(sgn * bend, [0, 1, 0])
        ).as_matrix()
    poses = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(T, 24, 3)
    q = body.q_from_smpl(poses, pelvis)
    return Motion(
        poses=poses,
        pelvis=pelvis,
        fps=float(fps),
        contacts=contacts,
        joints=body.joint_positions(q),
        height=body.height,
        mass=body.mass,
        source="physdyn.synthetic.walk",
    )


# ----------------------------------------------------------------------- corrupt
def _correlated(
    rng: np.random.Generator, shape: tuple[int, ...], sigma_frames: float
) -> np.ndarray:
    """Unit-variance Gaussian noise low-passed along axis 0 (correlation ~ sigma_frames)."""
    n = rng.standard_normal(shape)
    if sigma_frames <= 0 or shape[0] < 2:
        return n
    s = gaussian_filter1d(n, sigma=sigma_frames, axis=0, mode="reflect")
    return s / max(float(s.std()), 1e-12)


def corrupt(
    motion: Motion,
    seed: int = 0,
    sink: float = 0.03,
    pose_noise_deg: float = 3.0,
    jitter_m: float = 0.01,
    drift: float = 0.02,
    body: Humanoid | None = None,
    *,
    white_fraction: float = 0.1,
    correlation_s: float = 0.25,
) -> Motion:
    """A seeded "monocular estimate" of a motion: sunk, noisy, jittery, drifting.

    Errors (all in the world frame, y up):

    - the whole body lowered by ``sink`` [m] (a monocular depth / floor error
      that puts the feet into the floor);
    - per-joint rotation noise on all 24 joints (the root orientation at half
      the amplitude): a temporally correlated part (Gaussian-filtered white
      noise, correlation time ``correlation_s``) with standard deviation
      ``pose_noise_deg`` per axis, plus white noise of ``white_fraction`` of it;
    - pelvis jitter of standard deviation ``jitter_m`` [m] per axis (vertical
      at half of it), band-limited to about fps / 12 (a two-frame Gaussian
      filter), as an estimator's frame-to-frame jitter is;
    - a slow horizontal drift growing to ``drift`` [m/s] x duration along a
      seeded direction, plus a smooth wander of the same size.

    The same ``seed`` gives the same output. Contact labels are kept (the
    estimate's contact detector is assumed right, as with MoviCam's labels).

    Args:
        motion: The clean motion.
        seed: Seed of the noise.
        sink: Downward shift [m].
        pose_noise_deg: Correlated rotation noise per axis [deg].
        jitter_m: Pelvis white noise per axis [m].
        drift: Drift speed [m/s].
        body: If given, ``joints`` of the result are recomputed on it; else the
            result has ``joints = None``.
        white_fraction: White rotation noise as a fraction of ``pose_noise_deg``.
        correlation_s: Correlation time of the rotation noise [s].

    Returns:
        The corrupted :class:`~physdyn.Motion` (same T, fps, contacts).
    """
    rng = np.random.default_rng(seed)
    T, fps = motion.n_frames, motion.fps
    sig = np.radians(pose_noise_deg)
    noise = sig * (
        _correlated(rng, (T, 24, 3), correlation_s * fps)
        + white_fraction * rng.standard_normal((T, 24, 3))
    )
    noise[:, 0] *= 0.5  # the global orientation is estimated better than limbs
    R = Rotation.from_rotvec(noise.reshape(-1, 3)) * Rotation.from_rotvec(
        motion.poses.reshape(-1, 3)
    )
    poses = R.as_rotvec().reshape(T, 24, 3)
    t = np.arange(T) / fps
    heading = rng.uniform(0.0, 2.0 * np.pi)
    direction = np.array([np.cos(heading), 0.0, np.sin(heading)])
    wander = _correlated(rng, (T, 3), 1.0 * fps) * drift * 0.5
    wander[:, 1] = 0.0
    # Band-limited (about fps / 12), as an estimator's frame-to-frame jitter is.
    jitter = jitter_m * _correlated(rng, (T, 3), 2.0) * np.array([1.0, 0.5, 1.0])
    pelvis = (
        motion.pelvis
        + np.outer(drift * t, direction)
        + wander
        + jitter
        + np.array([0.0, -float(sink), 0.0])
    )
    joints = None
    if body is not None:
        joints = body.joint_positions(body.q_from_smpl(poses, pelvis))
    return replace(
        motion,
        poses=poses,
        pelvis=pelvis,
        joints=joints,
        source=f"physdyn.synthetic.corrupt(seed={seed})",
    )

"""SMPL 24-joint facts and numpy kinematics shared by the readers and writers.

This module is deliberately independent of ``physdyn.skeleton`` / ``physdyn.body``:
the formats only need the joint tree, the neutral rest geometry, forward
kinematics and a "rotations from joint positions" retargeter.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "JOINT_NAMES",
    "PARENTS",
    "fk",
    "global_from_local",
    "local_from_global",
    "rest_joints",
    "rest_offsets",
    "rest_pelvis",
    "retarget",
    "rotations_from_positions",
]

_JSON = Path(__file__).resolve().parents[1] / "data" / "smpl24_neutral.json"


@lru_cache(maxsize=1)
def _facts() -> dict:
    with open(_JSON) as fh:
        return json.load(fh)


JOINT_NAMES: tuple[str, ...] = tuple(_facts()["joint_names"])
PARENTS: tuple[int, ...] = tuple(int(p) for p in _facts()["parents"])


def rest_joints() -> np.ndarray:
    """(24, 3) absolute rest joint positions of the neutral SMPL (betas = 0) [m]."""
    return np.asarray(_facts()["rest_joints_neutral"], dtype=np.float64)


def rest_offsets() -> np.ndarray:
    """(24, 3) rest offset of each joint from its parent [m]; row 0 is the pelvis itself."""
    return np.asarray(_facts()["rest_offsets_neutral"], dtype=np.float64)


def rest_pelvis() -> np.ndarray:
    """(3,) J0: rest pelvis joint of the neutral SMPL [m]; ``pelvis = transl + J0``."""
    return rest_joints()[0].copy()


def children(j: int) -> list[int]:
    """Indices of the SMPL children of joint ``j``."""
    return [k for k, p in enumerate(PARENTS) if p == j]


def _mats(poses: np.ndarray) -> np.ndarray:
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape[-2:] == (3, 3):
        return poses
    lead = poses.shape[:-1]
    return Rotation.from_rotvec(poses.reshape(-1, 3)).as_matrix().reshape(*lead, 3, 3)


def global_from_local(poses: np.ndarray) -> np.ndarray:
    """World rotations (T, 24, 3, 3) from SMPL poses (T, 24, 3) axis-angle or (T, 24, 3, 3)."""
    L = _mats(poses)
    G = np.empty_like(L)
    for j, p in enumerate(PARENTS):
        G[:, j] = L[:, j] if p < 0 else G[:, p] @ L[:, j]
    return G


def local_from_global(G: np.ndarray) -> np.ndarray:
    """SMPL poses (T, 24, 3) axis-angle [rad] from world rotations (T, 24, 3, 3)."""
    L = np.empty_like(G)
    for j, p in enumerate(PARENTS):
        L[:, j] = G[:, j] if p < 0 else np.swapaxes(G[:, p], -1, -2) @ G[:, j]
    T = G.shape[0]
    return Rotation.from_matrix(L.reshape(-1, 3, 3)).as_rotvec().reshape(T, 24, 3)


def fk(poses: np.ndarray, pelvis: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Forward kinematics of the SMPL tree.

    Args:
        poses: (T, 24, 3) axis-angle [rad] (or (T, 24, 3, 3) matrices), joint 0 global.
        pelvis: (T, 3) world pelvis joint position [m].
        offsets: (24, 3) or (T, 24, 3) rest offsets [m]; default the neutral SMPL.

    Returns:
        (T, 24, 3) world joint positions [m].
    """
    G = global_from_local(poses)
    off = rest_offsets() if offsets is None else np.asarray(offsets, dtype=np.float64)
    off = np.broadcast_to(off, (G.shape[0], 24, 3))
    J = np.empty((G.shape[0], 24, 3))
    J[:, 0] = pelvis
    for j in range(1, 24):
        p = PARENTS[j]
        J[:, j] = J[:, p] + np.einsum("tab,tb->ta", G[:, p], off[:, j])
    return J


def offsets_from_joints(poses: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """The rest offsets (24, 3) [m] under which :func:`fk` of ``poses`` gives ``joints``.

    Per frame ``off_j = G_parent(j)^T (J_j - J_parent(j))``, then the median over the
    frames without NaN: the skeleton a posed motion was made with (exact for one made
    by :func:`fk`, the least-moved one for recorded joints). Row 0 is zero.
    """
    G = global_from_local(poses)
    J = np.asarray(joints, dtype=np.float64)
    ok = np.isfinite(J).all(axis=(1, 2)) & np.isfinite(G).all(axis=(1, 2, 3))
    off = np.zeros((24, 3))
    for j in range(1, 24):
        p = PARENTS[j]
        local = np.einsum("tba,tb->ta", G[ok, p], J[ok, j] - J[ok, p])
        off[j] = np.median(local, axis=0)
    return off


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-12)


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T, 3, 3) minimal rotations taking unit vectors a (T, 3) onto b (T, 3)."""
    a, b = _unit(a), _unit(b)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis, axis=-1)
    c = np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)
    ang = np.arctan2(s, c)
    # Antiparallel: any axis perpendicular to a.
    perp = np.cross(a, np.array([1.0, 0.0, 0.0]))
    small = np.linalg.norm(perp, axis=-1) < 1e-6
    perp[small] = np.cross(a[small], np.array([0.0, 0.0, 1.0]))
    axis = np.where((s < 1e-9)[:, None] & (c < 0)[:, None], _unit(perp), _unit(axis))
    return Rotation.from_rotvec(axis * ang[:, None]).as_matrix()


def _kabsch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations R minimising sum_k ||R a_k - b_k||^2; a (K, 3), b (T, K, 3)."""
    H = np.einsum("tka,kb->tab", b, a)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(U @ Vt))
    D = np.zeros((len(d), 3, 3))
    D[:, 0, 0] = 1.0
    D[:, 1, 1] = 1.0
    D[:, 2, 2] = d
    return U @ D @ Vt


def rotations_from_positions(
    positions: np.ndarray,
    twist: np.ndarray | None = None,
    rest: np.ndarray | None = None,
) -> np.ndarray:
    """World joint rotations whose rest bones point along the observed bones.

    Method: for a joint with two or more children (pelvis, spine3) the rotation
    is the Kabsch fit of the rest child directions to the observed ones. For a
    joint with one child, a first guess ``G0`` (``twist[j]`` if given, else the
    parent's world rotation, i.e. local identity) is corrected by the minimal
    rotation taking ``G0 @ rest_dir`` onto the observed direction: the bone
    direction is then exact and the twist about the bone comes from ``G0``.
    Leaves (feet, head, hands) take ``twist[j]`` or the parent's rotation.

    Args:
        positions: (T, 24, 3) world joint positions [m].
        twist: Optional (T, 24, 3, 3) world rotation guesses giving the twist.
        rest: Optional (24, 3) rest offsets [m] (default neutral SMPL).

    Returns:
        (T, 24, 3, 3) world rotations.
    """
    P = np.asarray(positions, dtype=np.float64)
    off = rest_offsets() if rest is None else np.asarray(rest, dtype=np.float64)
    T = P.shape[0]
    G = np.empty((T, 24, 3, 3))
    for j in range(24):
        kids = children(j)
        p = PARENTS[j]
        if twist is not None:
            G0 = twist[:, j]
        elif p >= 0:
            G0 = G[:, p]
        else:
            G0 = np.broadcast_to(np.eye(3), (T, 3, 3))
        if len(kids) >= 2:
            G[:, j] = _kabsch(_unit(off[kids]), _unit(P[:, kids] - P[:, j : j + 1]))
        elif len(kids) == 1:
            k = kids[0]
            guess = np.einsum("tab,b->ta", G0, off[k])
            G[:, j] = _swing(guess, P[:, k] - P[:, j]) @ G0
        else:
            G[:, j] = G0
    return G


#: SMPL joint -> (source joint giving the rotation, a, b, w): the SMPL joint sits at
#: lerp(pos(a), pos(b), w), plus an optional offset in the rotation joint's frame.
JointMap = dict[str, tuple[str, str, str, float]]


def retarget(
    W: np.ndarray,
    P: np.ndarray,
    rest: tuple[np.ndarray, np.ndarray],
    names: tuple[str, ...],
    mapping: JointMap,
    local: dict[str, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """SMPL-24 joints and local rotations from another skeleton's world pose.

    Method: each SMPL joint j is placed by ``mapping`` at
    ``p_j = (1 - w) P[a] + w P[b] + W[r] @ local[j]``. Its world rotation is the
    source joint r's world rotation times a constant rest alignment
    ``C_j = W_rest[r]^T G_rest[j]``, where ``G_rest`` are the SMPL rotations that
    take the SMPL rest bones onto the source's rest bones (joints placed the same
    way in the source's rest pose); :func:`rotations_from_positions` then corrects
    it so every bone points exactly along the placed one (the twist about the bone
    comes from the source). Leaves take their parent's rest alignment, so that at
    the source's rest pose their local rotation is identity.

    Args:
        W: (T, J, 3, 3) world rotations of the source joints.
        P: (T, J, 3) world positions of the source joints [m].
        rest: (W_rest (J, 3, 3), P_rest (J, 3) [m]): the source's rest pose.
        names: The J source joint names, in the order of ``W`` and ``P``.
        mapping: One entry per SMPL joint name (see :data:`JointMap`).
        local: Optional offsets [m] in the rotation joint's frame, by SMPL name.

    Returns:
        poses (T, 24, 3) axis-angle [rad] and joints (T, 24, 3) [m], SMPL order.
    """
    idx = {n: k for k, n in enumerate(names)}
    local = local or {}

    def place(Ww: np.ndarray, Pw: np.ndarray) -> np.ndarray:
        out = np.empty((Pw.shape[0], 24, 3))
        for j, name in enumerate(JOINT_NAMES):
            r, a, b, w = mapping[name]
            out[:, j] = (1 - w) * Pw[:, idx[a]] + w * Pw[:, idx[b]]
            if name in local:
                out[:, j] += Ww[:, idx[r]] @ np.asarray(local[name], dtype=np.float64)
        return out

    W_rest, P_rest = (np.asarray(x, dtype=np.float64)[None] for x in rest)
    joints = place(W, P)
    G_rest = rotations_from_positions(place(W_rest, P_rest))[0]
    rot = [idx[mapping[n][0]] for n in JOINT_NAMES]
    C = np.empty((24, 3, 3))
    for j in range(24):
        g = G_rest[j] if children(j) else G_rest[PARENTS[j]]
        C[j] = W_rest[0, rot[j]].T @ g
    G = rotations_from_positions(joints, twist=W[:, rot] @ C)
    return local_from_global(G), joints

"""Pinocchio queries in one pass: M, h, and Jacobians, drifts, positions, velocities of points.

One :class:`Dynamics` per body (it owns the Pinocchio ``Data``); ``compute(q, v)``
returns a :class:`DynamicsState` with everything the per-frame QP needs.

Point quantities are world-frame, at the point (Pinocchio's ``LOCAL_WORLD_ALIGNED``):
for point k on joint j at world position p_k,

* ``jacobians[k]`` (3, nv): ``p_dot = J_k v``,
* ``drifts[k]`` (3,): ``J_dot_k v``, the classical acceleration of the point at a = 0,
  so that ``p_ddot = J_k a + drift_k``.

They are computed in bulk from the world-frame joint Jacobian ``J_w`` (6, nv) and its
time derivative (``computeJointJacobiansTimeVariation``): with S_j the mask of the
degrees of freedom that support joint j, the spatial velocity of j at the world
origin is V_j = (v_o, w) = J_w (S_j v), the point velocity is v_k = v_o + w x p_k,
the point Jacobian column c is J_w,lin[:, c] + J_w,ang[:, c] x p_k (on S_j), and

    drift_k = (J_dot_w S_j v)_lin + (J_dot_w S_j v)_ang x p_k + w x v_k,

the derivative of v_k = v_o + w x p_k at a = 0. This replaces one
``getFrameJacobian`` and one ``getFrameClassicalAcceleration`` call per point, which
cost more than the dynamics itself.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from physdyn.errors import InputError, check_shape

__all__ = ["Dynamics", "DynamicsState", "human_urdf_path", "load_urdf"]


@dataclass(frozen=True, eq=False)
class DynamicsState:
    """The dynamics at one (q, v).

    Attributes:
        M: (nv, nv) symmetric joint-space mass matrix [kg, kg m, kg m^2].
        h: (nv,) nonlinear effects C(q, v) v + g(q) [N, N m].
        positions: (K, 3) world positions of the points [m].
        velocities: (K, 3) world velocities [m/s].
        jacobians: (K, 3, nv) point Jacobians, LOCAL_WORLD_ALIGNED.
        drifts: (K, 3) J_dot v [m/s^2].
        names: The K point names.
    """

    M: np.ndarray
    h: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    jacobians: np.ndarray
    drifts: np.ndarray
    names: tuple[str, ...]

    def _k(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise InputError(
                "DynamicsState", "point name", f"one of {', '.join(self.names)}", repr(name)
            ) from None

    def jacobian(self, name: str) -> np.ndarray:
        """(3, nv) Jacobian of a named point."""
        return self.jacobians[self._k(name)]

    def drift(self, name: str) -> np.ndarray:
        """(3,) J_dot v of a named point [m/s^2]."""
        return self.drifts[self._k(name)]

    def position(self, name: str) -> np.ndarray:
        """(3,) world position of a named point [m]."""
        return self.positions[self._k(name)]

    def velocity(self, name: str) -> np.ndarray:
        """(3,) world velocity of a named point [m/s]."""
        return self.velocities[self._k(name)]


class Dynamics:
    """One-pass dynamics queries on a Pinocchio model.

    Args:
        model: Any Pinocchio model (a humanoid from :class:`physdyn.Humanoid`, or one
            loaded from a URDF with :func:`load_urdf`).
        points: Names of frames whose Jacobians, drifts, positions and velocities
            each :meth:`compute` returns, in that order.
        backend: ``"auto"`` (the compiled kernel of :mod:`physdyn._points_kernel`
            when numba is installed and every point's joint is spherical or a
            free-flyer, else numpy), ``"numba"`` or ``"numpy"``.

    Raises:
        InputError: For a point name that is not a frame of the model, or a
            backend that cannot serve this model.
    """

    def __init__(self, model: pin.Model, points: Sequence[str], backend: str = "auto") -> None:
        self.model = model
        self.data = model.createData()
        self.names = tuple(points)
        fids = []
        for n in self.names:
            if not model.existFrame(n):
                frames = [f.name for f in model.frames]
                raise InputError(
                    model.name or "model",
                    "point name",
                    f"a frame of the model ({len(frames)} frames, e.g. {frames[1:6]})",
                    repr(n),
                )
            fids.append(model.getFrameId(n))
        frames = [model.frames[f] for f in fids]
        self._joints = np.array([f.parentJoint for f in frames])
        self._offsets = np.array([f.placement.translation for f in frames])  # (K, 3) in joint frame
        self._has_offset = bool(np.any(np.abs(self._offsets) > 0))
        # Support mask S_j of each point's joint: dofs whose motion moves the point.
        mask = np.zeros((len(fids), model.nv))
        for k, j in enumerate(self._joints):
            for s in model.supports[int(j)]:
                if s > 0:
                    jm = model.joints[s]
                    mask[k, jm.idx_v : jm.idx_v + jm.nv] = 1.0
        self._mask = mask
        self._unique_joints = np.unique(self._joints)
        self._upper = np.triu(np.ones((model.nv, model.nv), dtype=bool))
        # Pinocchio 3+ returns M symmetric; older versions fill the upper triangle
        # only. Check once instead of mirroring every frame.
        q0 = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        pin.computeAllTerms(model, self.data, q0, np.zeros(model.nv))
        M0 = self.data.M
        self._crba_symmetric = bool(np.array_equal(M0, M0.T))
        # Joints whose three angular world-Jacobian columns are their rotation
        # (spherical and free-flyer): placements are read from J_w in bulk.
        ang_cols = []
        for j in self._unique_joints:
            jm = model.joints[int(j)]
            if jm.shortname() == "JointModelSpherical":
                ang_cols.append(jm.idx_v + np.arange(3))
            elif jm.shortname() == "JointModelFreeFlyer":
                ang_cols.append(jm.idx_v + 3 + np.arange(3))
            else:
                ang_cols = []
                break
        self._slot = np.searchsorted(self._unique_joints, self._joints)
        self._off_k = np.flatnonzero(np.any(self._offsets != 0, axis=1))
        self._vee_idx = self._rot_idx = None
        if ang_cols:
            cols = np.array(ang_cols)  # (J, 3) angular columns per joint
            nv = model.nv
            rows_l, rows_r = np.array([2, 0, 1]), np.array([4, 5, 3])  # J_lin rows, matching R rows
            self._vee_idx = (
                rows_l[:, None, None] * nv + cols[None],
                rows_r[:, None, None] * nv + cols[None],
            )
            # R_j[r, c] = J_ang[r, col_c]: flat index (3 + r) nv + col.
            ck = cols[self._slot[self._off_k]]  # (K_off, 3)
            self._rot_idx = (3 + np.arange(3))[None, :, None] * nv + ck[:, None, :]
            self._point_cols = np.ascontiguousarray(cols[self._slot], dtype=np.int64)  # (K, 3)
        from physdyn import _points_kernel

        if backend not in ("auto", "numba", "numpy"):
            raise InputError("Dynamics", "backend", "'auto', 'numba' or 'numpy'", repr(backend))
        usable = _points_kernel.AVAILABLE and self._vee_idx is not None
        if backend == "numba" and not usable:
            why = (
                "numba is not installed"
                if not _points_kernel.AVAILABLE
                else ("a point hangs off a joint that is neither spherical nor a free-flyer")
            )
            raise InputError("Dynamics", "backend", "a model the numba kernel serves", why)
        self.backend = "numba" if usable and backend != "numpy" else "numpy"
        self._mask_u8 = np.ascontiguousarray(self._mask, dtype=np.uint8)
        self._offsets_c = np.ascontiguousarray(self._offsets, dtype=np.float64)

    @property
    def nq(self) -> int:
        """Configuration size."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Velocity size."""
        return int(self.model.nv)

    def compute(self, q: np.ndarray, v: np.ndarray) -> DynamicsState:
        """Everything at (q, v) in one pass.

        Args:
            q: (nq,) configuration.
            v: (nv,) velocity (free-flyer part in the base frame).

        Returns:
            The :class:`DynamicsState`.
        """
        model, data = self.model, self.data
        q = np.asarray(q, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        if q.shape != (model.nq,) or v.shape != (model.nv,):
            raise InputError(
                "Dynamics.compute",
                "q, v",
                f"shapes ({model.nq},) and ({model.nv},)",
                f"{q.shape} and {v.shape}",
            )
        # computeAllTerms: M (crba) and h in one traversal, cheaper than the two calls.
        pin.computeAllTerms(model, data, q, v)
        M = data.M.copy()
        if not self._crba_symmetric:
            np.copyto(M, M.T, where=~self._upper)
        h = data.nle.copy()
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        Jw, dJw = data.J, data.dJ  # no Pinocchio call follows: no copy needed
        if self.backend == "numba":
            from physdyn._points_kernel import point_pass

            K = len(self.names)
            pos, vel, drift = np.empty((K, 3)), np.empty((K, 3)), np.empty((K, 3))
            jac = np.empty((K, 3, model.nv))
            point_pass(
                Jw, dJw, v, self._mask_u8, self._point_cols, self._offsets_c, pos, jac, vel, drift
            )
            return DynamicsState(M, h, pos, vel, jac, drift, self.names)
        pos = self._point_positions(Jw)
        Sp = _skew(pos)  # (K, 3, 3)
        # Column c of a point Jacobian: J_lin[:, c] + J_ang[:, c] x p = (J_lin - [p]x J_ang)[:, c].
        K = pos.shape[0]
        jac = Jw[None, :3] - (Sp.reshape(3 * K, 3) @ Jw[3:]).reshape(K, 3, -1)
        jac *= self._mask[:, None, :]
        vel = jac @ v
        sv = self._mask * v  # (K, nv): velocity restricted to each point's support
        w = sv @ Jw[3:].T  # (K, 3) angular velocity of each point's joint
        dV = sv @ dJw.T  # (K, 6) J_dot_w (S v) at the world origin
        # drift = dV_lin + dV_ang x p + w x vel = dV_lin - [p]x dV_ang - [vel]x w, one batch.
        S = np.concatenate([Sp, _skew(vel)], axis=2)  # (K, 3, 6)
        u = np.concatenate([dV[:, 3:], w], axis=1)[:, :, None]  # (K, 6, 1)
        drift = dV[:, :3] - (S @ u)[:, :, 0]
        return DynamicsState(M, h, pos, vel, jac, drift, self.names)

    def _point_positions(self, Jw: np.ndarray) -> np.ndarray:
        """(K, 3) world positions of the points after the Jacobians are computed."""
        if self._vee_idx is not None:
            # Angular columns of joint j are R_j; linear ones are p_j x R_j e_c, so
            # [p_j]x = J_lin R_j^T and p = vee: p_x = S[2,1], p_y = S[0,2], p_z = S[1,0].
            flat = Jw.ravel()
            p = np.einsum("ijc,ijc->ji", flat[self._vee_idx[0]], flat[self._vee_idx[1]])
            pk = p[self._slot]
            if self._has_offset:
                Rk = flat[self._rot_idx]  # (K_off, 3, 3) rotations of the offset points' joints
                pk[self._off_k] += np.einsum("kij,kj->ki", Rk, self._offsets[self._off_k])
            return pk
        oM = [self.data.oMi[int(j)] for j in self._unique_joints]
        Rk = np.array([m.rotation for m in oM])[self._slot]
        pk = np.array([m.translation for m in oM])[self._slot]
        if self._has_offset:
            return pk + np.einsum("kij,kj->ki", Rk, self._offsets)
        return pk


_SKEW_IDX = np.array([[0, 2, 1], [2, 0, 0], [1, 0, 0]])
_SKEW_SIGN = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 1.0, 0.0]])


def _skew(p: np.ndarray) -> np.ndarray:
    """(K, 3, 3) cross-product matrices [p]x of (K, 3) vectors (np.cross is slow when small)."""
    return p[:, _SKEW_IDX] * _SKEW_SIGN


def load_urdf(
    path: str | os.PathLike[str],
    free_flyer: bool = True,
    gravity: Sequence[float] = (0.0, -9.81, 0.0),
) -> pin.Model:
    """Load a URDF into a Pinocchio model (free-flyer root by default).

    Args:
        path: The .urdf file.
        free_flyer: Give the root link a free-flyer joint.
        gravity: (3,) world gravity [m/s^2]; physdyn's world is y up. A z-up robot
            file keeps its own frame: pass (0, 0, -9.81).

    Raises:
        InputError: If the file does not exist or does not parse.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "(file)", "an existing URDF file", "no such file")
    try:
        if free_flyer:
            model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        else:
            model = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError on parse failures
        raise InputError(str(path), "(file)", "a valid URDF", str(exc).splitlines()[0]) from exc
    g = check_shape(gravity, (3,), "gravity")
    model.gravity = pin.Motion(np.concatenate([g, np.zeros(3)]))
    return model


def human_urdf_path() -> Path:
    """Path of example-robot-data's ``human_description/robots/human.urdf``.

    Found through the installed ``example-robot-data`` distribution's file list
    (it installs its data under a cmeel prefix, not as a Python module).

    Raises:
        InputError: If example-robot-data is not installed.
    """
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise InputError(
            "example-robot-data",
            "(package)",
            "installed",
            "not installed",
            "pip install example-robot-data",
        ) from None
    for f in dist.files or []:
        if f.as_posix().endswith("human_description/robots/human.urdf"):
            return Path(str(dist.locate_file(f)))
    raise InputError("example-robot-data", "human.urdf", "a file in the distribution", "missing")

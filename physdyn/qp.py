"""The per-frame QP of PhysDynPose: assembly from one dynamics pass, ProxSuite solve.

Unknowns ``x = [a; f]``: the generalised acceleration a (nv = 75) and the
coefficients f (4 points x 4 edges = 16) of the contact forces on the friction
pyramids, lambda_k = G_k f_k with edges g_ki = n_k + mu t_ki (n_k the local surface
normal under point k, t_ki = +-t1, +-t2 its tangents). Torques are eliminated
through the equation of motion

    tau = M a + h - sum_k J_k^T lambda_k = [M, -J_c^T G] x + h,

so every term is an analytic least-squares residual ``w (A x - b)``:

* angular PD: a_rot = kp (q_ref (-) q)_rot + kd (v_ref - v)_rot (root orientation and 23 joints);
* linear PD: J_i a + Jdot_i v = kp (p_ref_i - p_i) + kd (v_ref_i - v_i), relative to the pelvis
  (``lin_mode="relative"``) or the published world velocity target kp dt v_ref - kd v;
* torque regulariser w_tau tau_joints, root residual w_root tau_root and
  w_root_vertical (R tau_root,lin)_y;
* contact forces w_lambda max(d_k, d_min) lambda_k and w_f f; accelerations w_acc a;
* soft root supervision w_drift (R a_lin - a_root) with the PD target
  a_root = root_kp (r_next - p - dt R v_lin) + root_kd (v_ref - R v_lin), or the
  one-step target ((r_next - p) / dt - R v_lin) / dt (``root_kp=None``; see
  :meth:`FrameQP.root_target`);
* touchdown w_touch (n . J_k a - (-d_k / touch_time - n . J_k v) / dt) for foot
  points labelled in contact that hover above the surface.

Constraints (rows present every frame so the QP keeps its dimensions):

* no sliding (2 rows per foot point): |t . J (v + dt a) + t . (p - p_anchor) / dt| <= eps
  for points labelled in contact and near the surface, p_anchor where the point
  was planted (:attr:`FrameProblem.anchors`; none on its first frame, nor with
  ``Config.slide_anchors`` off, as in ``paper``): the velocity rows alone let a
  planted point creep by the step's second-order term, up to 15 mm over a stance
  of the accuracy benchmark's CMU walk;
* non-penetration (foot points and the 24 joints with their radii):
  n . J (v + dt a) >= -d / dt, d the distance to the tangent plane of the surface
  (both rows bound the point's displacement over this step, dt J(q) v_{t+1}, which
  is what the semi-implicit step q_{t+1} = q (+) dt v_{t+1} produces; bounding the
  velocity *at* t+1 instead, as DESIGN.md §5 words it, adds dt Jdot v and left
  planted toes sliding by dt^2 Jdot v, up to 27 mm in one frame on the CMU walk);
* force caps (4 + 3 rows): the normal force of each point n . lambda_k = sum_i f_ki
  is at most ``max_force`` body weights, each component of the root residual force
  at most ``max_root_force``;
* unilateral contact (16 rows): 0 <= f for the points that may push. A point
  that may not (label says no contact, or it is farther than the gate distance)
  has f_k = 0 by elimination: its 4 columns are decoupled (identity block of H,
  zero gradient, zero in every row of C), so the KKT system does not carry 4
  active rows for it (measured 30 % faster than pinning f_k with l = u = 0).
  The rows are rows of C rather than ProxSuite box constraints: a box spans all
  91 variables (75 of them unbounded) and measured 10 % slower per solve; it
  also stays clear of ProxSuite 0.8's heap corruption with box constraints and
  explicit warm starts;
* hard root supervision (``root="hard"``, the paper): the root row as an equality.

Each frame first tries the active-set hot start of :mod:`physdyn.active_set`:
one KKT solve on the previous frame's tight rows, corrected a few times, accepted
only when the QP's optimality conditions hold to ProxSuite's tolerance (it was on
99.7 % of the QP solver benchmark's 1500 recorded QPs, at 0.31x ProxSuite's time).
Otherwise the QP is solved by one persistent :class:`proxsuite.proxqp.dense.QP`
per sequence, updated and warm-started from its previous solution; its Ruiz
preconditioner is computed when the solver is created and every
:data:`PRECONDITIONER_INTERVAL` frames (recomputing it on every update cost
~450 µs, twice the solve, for the same iterations). The assembly runs in the
compiled kernel of :mod:`physdyn._qp_kernel` when numba is installed; the numpy
code here is the reference it is tested against.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pinocchio as pin
import proxsuite

from physdyn import _qp_kernel
from physdyn.active_set import hot_start
from physdyn.config import Config
from physdyn.dynamics import DynamicsState
from physdyn.errors import InputError
from physdyn.io import atomic_savez

__all__ = ["FrameProblem", "FrameQP", "FrameReference", "FrameSolution", "QPStatus", "Surface"]

#: Infinite bound for ProxSuite rows that are present but inactive.
INF = 1e20
#: Frames between two recomputations of ProxSuite's preconditioner (and on every new solver).
PRECONDITIONER_INTERVAL = 100

N_CONTACT = 4
N_EDGES = 4


class QPStatus:
    """Per-frame status codes (the ``status`` array of a result)."""

    SOLVED = 0
    RELAXED_NO_SLIDING = 1
    RELAXED_NO_INEQUALITIES = 2
    RELAXED_NO_EQUALITIES = 3
    FALLBACK_REFERENCE = 4
    RESET_DIVERGED = 5
    NAMES: ClassVar[dict[int, str]] = {
        0: "solved",
        1: "solved without no-sliding rows",
        2: "solved without inequality rows",
        3: "solved without inequality and root equality rows",
        4: "QP failed: reference step lifted out of the scene",
        5: "state diverged from the reference: reset to the reference step, lifted",
    }


@dataclass(frozen=True, eq=False)
class FrameReference:
    """The kinematic reference at frame t.

    Attributes:
        q: (nq,) reference configuration at t.
        v: (nv,) reference velocity at t.
        joints: (24, 3) reference joint positions at t [m].
        joint_vel: (24, 3) reference joint velocities at t [m/s].
        root_next: (3,) reference pelvis at t + 1 [m].
        root_next2: (3,) reference pelvis at t + 2 [m] (the paper's explicit-Euler lead).
        contact: (4,) bool, points labelled in contact.
        approach: (4,) bool, points labelled in contact now or within
            ``Config.touch_lead``: the touchdown term draws them down; None = ``contact``.
        anchor: (4, 3) where each foot point was planted [m], NaN where it is not
            (the previous frame's :attr:`FrameProblem.anchors`): the no-sliding rows
            hold a planted point there, not only still; None = no anchors.
    """

    q: np.ndarray
    v: np.ndarray
    joints: np.ndarray
    joint_vel: np.ndarray
    root_next: np.ndarray
    root_next2: np.ndarray
    contact: np.ndarray
    approach: np.ndarray | None = None
    anchor: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Surface:
    """The scene under the 28 points (4 foot points, then the 24 joints).

    Attributes:
        distance: (28,) distance to the local tangent plane, minus the point's radius [m].
        normal: (28, 3) unit surface normals.
    """

    distance: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True, eq=False)
class FrameProblem:
    """One frame's QP in ProxSuite form: min 1/2 x'Hx + g'x, A x = b, l <= C x <= u.

    Rows of C: no sliding (8), non-penetration (4 foot points, 24 joints), f >= 0 (16),
    contact-force caps (4), root-force caps (3). ``push`` (4,) bool marks the
    points that may push; the force coefficients of the others are decoupled
    (identity block of H, zero in g and in every row of C), so they solve to 0.
    ``planted`` (4,) bool marks the points the no-sliding rows hold, ``anchors``
    (4, 3) where they are held [m] (NaN for the others): the frame's anchor of a
    point, if it had one within :data:`ANCHOR_REACH` of where it is along the
    surface, else where it is. If the frame is solved with every row
    (:attr:`QPStatus.SOLVED`) these are the next frame's ``FrameReference.anchor``;
    after a relaxed or failed frame the feet moved as the relaxed problem or the
    reference let them, and it has none.

    Kept so a failing frame can be saved and investigated (:meth:`save`).
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray  # noqa: E741  (ProxSuite's name for the lower bound)
    u: np.ndarray
    push: np.ndarray
    planted: np.ndarray
    anchors: np.ndarray

    def save(self, path: str | os.PathLike[str], **extra: np.ndarray) -> Path:
        """Write the problem (and any extra arrays) to an ``.npz`` file, atomically."""
        return atomic_savez(
            path,
            H=self.H,
            g=self.g,
            A=self.A,
            b=self.b,
            C=self.C,
            l=self.l,
            u=self.u,
            push=self.push,
            planted=self.planted,
            anchors=self.anchors,
            **extra,
        )


@dataclass(frozen=True, eq=False)
class FrameSolution:
    """What one frame's solve produced.

    Attributes:
        a: (nv,) generalised acceleration.
        forces: (4, 3) contact forces lambda_k in world [N].
        tau: (nv,) generalised forces (first 6: root residual, base frame) [N, N m].
        status: A :class:`QPStatus` code.
        iterations: ProxSuite iterations summed over the attempts (0 when the
            active-set hot start was accepted).
        solve_time: Wall time of the solve(s) [s].
        kkt_solves: KKT solves of the accepted active-set hot start; 0 when
            ProxSuite solved the frame.
    """

    a: np.ndarray
    forces: np.ndarray
    tau: np.ndarray
    status: int
    iterations: int
    solve_time: float
    kkt_solves: int = 0


def tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (K, 3) orthogonal to unit normals n (K, 3), with t1 x t2 = n.

    t1 is e_x projected on the tangent plane, t2 = n x t1; where n is within
    acos(0.9) (26 deg) of the x axis (a wall facing +-x: a foot point beside a
    riser takes the mesh's normal there) e_z is projected instead, so the
    projection never vanishes.
    """
    nx, ny, nz = n[:, 0], n[:, 1], n[:, 2]
    inv = 1.0 / np.sqrt(np.maximum(1.0 - nx * nx, 1e-12))
    t1 = np.empty_like(n)
    t1[:, 0] = (1.0 - nx * nx) * inv  # e_x - (n . e_x) n, normalised
    t1[:, 1] = -nx * ny * inv
    t1[:, 2] = -nx * nz * inv
    along_x = np.abs(nx) > 0.9
    if along_x.any():  # e_z - (n . e_z) n instead
        m = n[along_x]
        t = -m[:, 2:3] * m
        t[:, 2] += 1.0
        t1[along_x] = t / np.linalg.norm(t, axis=1, keepdims=True)
    t2 = np.empty_like(n)
    t2[:, 0] = ny * t1[:, 2] - nz * t1[:, 1]
    t2[:, 1] = nz * t1[:, 0] - nx * t1[:, 2]
    t2[:, 2] = nx * t1[:, 1] - ny * t1[:, 0]
    return t1, t2


#: Farthest a planted point may slide from its anchor (along the surface) [m] before
#: it is planted again where it is: the no-sliding rows never ask for a catch-up jump.
#: 0.5, 1, 2 and 5 cm gave the accuracy benchmark's flat floor (3 seeds) the same
#: metrics to 3 digits (measured once): a held point is rarely more than 5 mm away.
ANCHOR_REACH = 0.01


def gate_share(d: np.ndarray, gate: float | None, ramp: float | None) -> np.ndarray:
    """Share of the normal force cap a point may push with at distance ``d`` [m].

    1 up to ``gate - ramp``, falling linearly to 0 at ``gate`` (``Config.gate_ramp``);
    all ones without a gate or a ramp (beyond the gate a point may not push at all).
    """
    if gate is None or not ramp:
        return np.ones_like(d)
    return np.clip((gate - d) / ramp, 0.0, 1.0)


class FrameQP:
    """Assembles and solves the QP of DESIGN.md §5 frame after frame.

    Args:
        model: The humanoid's Pinocchio model (free-flyer + spherical joints).
        config: Weights, gains and switches.
        dt: Time step [s].
        joint_radius: (24,) body radius at each joint [m].
        rot_index: (72,) indices of the rotational velocity coordinates (root
            orientation and the 23 joints).
        backend: ``"auto"`` (the compiled assembly of :mod:`physdyn._qp_kernel`
            when numba is installed), ``"numba"`` or ``"numpy"`` (the reference).

    The dynamics state must hold 28 points: the 24 SMPL joints, then the 4 foot
    points (:attr:`physdyn.Humanoid.point_names` order).
    """

    def __init__(
        self,
        model: pin.Model,
        config: Config,
        dt: float,
        joint_radius: np.ndarray,
        rot_index: np.ndarray,
        backend: str = "auto",
    ) -> None:
        if backend not in ("auto", "numba", "numpy"):
            raise InputError("FrameQP", "backend", "'auto', 'numba' or 'numpy'", repr(backend))
        if backend == "numba" and not _qp_kernel.AVAILABLE:
            raise InputError("FrameQP", "backend", "numba installed", "numba missing")
        self.backend = "numba" if _qp_kernel.AVAILABLE and backend != "numpy" else "numpy"
        self.model, self.cfg, self.dt = model, config, float(dt)
        nv = model.nv
        self.nv, self.nf = nv, N_CONTACT * N_EDGES
        self.n = nv + self.nf
        self.n_eq = 3 if config.root == "hard" else 0
        self.n_in = 2 * N_CONTACT + N_CONTACT + 24 + self.nf + N_CONTACT + 3
        self._f_row0 = self.n_in - self.nf - N_CONTACT - 3  # first row of f >= 0
        self._cap_row0 = self._f_row0 + self.nf  # first row of the contact-force caps
        self._root_row0 = self._cap_row0 + N_CONTACT  # the 3 root-force caps
        weight = pin.computeTotalMass(model) * float(np.linalg.norm(model.gravity.linear))
        self._force_cap = INF if config.max_force is None else config.max_force * weight
        self._root_cap = INF if config.max_root_force is None else config.max_root_force * weight
        self.radius = np.concatenate([np.zeros(N_CONTACT), np.asarray(joint_radius, float)])
        self.rot = np.asarray(rot_index)
        lin = list(range(1, 24) if config.lin_mode == "relative" else range(24))
        if not config.lin_extremities:
            lin = [i for i in lin if i not in (10, 11, 22, 23)]  # feet and hands
        self.lin_joints = np.array(list(lin))
        self._qp: proxsuite.proxqp.dense.QP | None = None
        # Constant part of C: the identity rows of f >= 0.
        self._C0 = np.zeros((self.n_in, self.n))
        self._C0[self._f_row0 : self._cap_row0, nv:] = np.eye(self.nf)
        for k in range(N_CONTACT):  # n . lambda_k = sum of its edge coefficients (n . g = 1)
            self._C0[self._cap_row0 + k, nv + N_EDGES * k : nv + N_EDGES * (k + 1)] = 1.0
        # Residual weights of the torque rows: root (6), joints, world-vertical root force.
        self._w_tau = np.concatenate(
            [np.full(6, config.w_root), np.full(nv - 6, config.w_tau), [config.w_root_vertical]]
        )
        self._order = np.concatenate([np.arange(24, 24 + N_CONTACT), np.arange(24)])
        self._to_points = np.argsort(self._order)  # surf order -> dynamics point order
        self._up4 = np.tile([0.0, 1.0, 0.0], (N_CONTACT, 1))
        self._no_rows, self._no_rhs = np.zeros((0, self.n)), np.zeros(0)
        # The stacked least-squares rows: torques (nv + 1), linear PD, root supervision,
        # touchdown (one per foot point), hover (two per foot point).
        n_rows = nv + 1 + 3 * len(self.lin_joints) + 3 + N_CONTACT + 2 * N_CONTACT
        self._X = np.zeros((n_rows, self.n))
        self._y = np.zeros(n_rows)
        # Scatter indices: G's block diagonal (12 x 16) and H's 4 x 4 force blocks.
        pk, ax, ed = np.meshgrid(
            np.arange(N_CONTACT), np.arange(3), np.arange(N_EDGES), indexing="ij"
        )
        self._g_rows, self._g_cols = (3 * pk + ax).ravel(), (N_EDGES * pk + ed).ravel()
        pk, ed, ed2 = np.meshgrid(
            np.arange(N_CONTACT), np.arange(N_EDGES), np.arange(N_EDGES), indexing="ij"
        )
        self._f_rows = (nv + N_EDGES * pk + ed).ravel()
        self._f_cols = (nv + N_EDGES * pk + ed2).ravel()
        self._f_diag = np.arange(nv, self.n)
        self._a_diag = np.arange(nv)
        self._flat_pyramids = self._pyramids(self._up4)
        inf_or = lambda x: INF if x is None else float(x)  # noqa: E731
        c = config
        par = {
            "dt": self.dt,
            "w_lin": c.w_lin,
            "kp_lin": c.kp_lin,
            "kd_lin": c.kd_lin,
            "lin_relative": float(c.lin_mode == "relative"),
            "w_drift_soft": c.w_drift if c.root == "soft" else 0.0,
            "w_touch": c.w_touch,
            "touch_range": c.touch_range,
            "touch_time": c.touch_time,
            "w_ang": c.w_ang,
            "w_lambda": c.w_lambda,
            "lambda_min_height": c.lambda_min_height,
            "w_f": c.w_f,
            "w_acc": c.w_acc,
            "no_sliding": float(c.no_sliding),
            "slide_gate": inf_or(c.slide_gate),
            "slide_eps": c.slide_eps,
            "anchor_reach": ANCHOR_REACH,
            "non_penetration": float(c.non_penetration),
            "gate_distance": inf_or(c.gate_distance),
            "force_cap": self._force_cap,
            "root_cap": self._root_cap,
            "inf": INF,
            "depenetration": inf_or(c.depenetration_speed),
            "gate_ramp": 0.0 if c.gate_ramp is None else c.gate_ramp,
            "touch_speed": inf_or(c.touch_speed),
            "slide_release": 0.0 if c.slide_release is None else c.slide_release,
            "w_hover": c.w_hover,
        }
        self._depenetration = par["depenetration"]
        # The kernel reads them by position: the order is _qp_kernel.PAR's.
        self._par = np.array([par[name] for name in _qp_kernel.PAR])
        self._lin_i64 = self.lin_joints.astype(np.int64)
        self._no_anchor = np.full((N_CONTACT, 3), np.nan)
        self._rot_i64 = self.rot.astype(np.int64)
        self._since_preconditioner = 0
        # The last solution's tight rows (+1 upper, -1 lower): the hot start's guess.
        self._side: np.ndarray | None = None

    # ----------------------------------------------------------------- solver
    def _pyramids(
        self, normals: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tangents t1, t2 (4, 3), G (12, 16) and G_k'G_k (4, 4, 4) for (4, 3) normals.

        Edges g_ki = n + mu t_i over t in (t1, -t1, t2, -t2); lambda_k = G_k f_k.
        """
        t1, t2 = tangents(normals)
        mt1, mt2 = self.cfg.mu * t1, self.cfg.mu * t2
        edges = np.stack([normals + mt1, normals - mt1, normals + mt2, normals - mt2], axis=2)
        G = np.zeros((3 * N_CONTACT, self.nf))
        G[self._g_rows, self._g_cols] = edges.ravel()
        return t1, t2, G, np.einsum("kie,kif->kef", edges, edges)

    def _attempt(
        self, P: FrameProblem, level: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Bounds and equality rows of relaxation ``level`` (see :meth:`solve`)."""
        if level == 0:
            return P.l, P.u, P.A, P.b
        lo, hi = P.l.copy(), P.u.copy()
        # Level 1 frees the no-sliding rows, level 2 every row on a; the contact
        # rows (f >= 0, caps) always stay.
        stop = 2 * N_CONTACT if level == 1 else self._f_row0
        lo[:stop], hi[:stop] = -INF, INF
        if level == 3:
            return lo, hi, np.zeros_like(P.A), np.zeros_like(P.b)
        return lo, hi, P.A, P.b

    def _new_solver(self) -> proxsuite.proxqp.dense.QP:
        qp = proxsuite.proxqp.dense.QP(self.n, self.n_eq, self.n_in)
        s = qp.settings
        s.eps_abs = self.cfg.eps_abs
        s.eps_rel = 0.0
        s.eps_primal_inf = self.cfg.eps_primal_inf
        s.max_iter = self.cfg.max_iter
        # info.iter counts inner iterations; the inner default (1500) lets one frame
        # run for tens of milliseconds.
        s.max_iter_in = max(10, self.cfg.max_iter // 4)
        s.default_rho = self.cfg.rho
        s.verbose = False
        s.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    # --------------------------------------------------------------- assembly
    def assemble(
        self,
        s: DynamicsState,
        q: np.ndarray,
        v: np.ndarray,
        ref: FrameReference,
        surf: Surface,
    ) -> tuple[FrameProblem, np.ndarray]:
        """The frame's QP and the (12, 16) force map G (lambda = G f, stacked)."""
        n_foot = surf.normal[:N_CONTACT]
        if np.array_equal(n_foot, self._up4):  # floors and treads: the constant pyramids
            pyramids = self._flat_pyramids
        else:
            pyramids = self._pyramids(n_foot)
        if self.backend == "numba":
            return self._assemble_numba(s, q, v, ref, surf, pyramids)
        return self._assemble_numpy(s, q, v, ref, surf, pyramids)

    def _ang_target(self, q: np.ndarray, v: np.ndarray, ref: FrameReference) -> np.ndarray:
        dq = pin.difference(self.model, q, ref.q)
        damp = (ref.v - v) if self.cfg.ang_feedforward else -v
        return self.cfg.kp_ang * dq[self.rot] + self.cfg.kd_ang * damp[self.rot]

    def _assemble_numba(
        self,
        s: DynamicsState,
        q: np.ndarray,
        v: np.ndarray,
        ref: FrameReference,
        surf: Surface,
        pyramids: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    ) -> tuple[FrameProblem, np.ndarray]:
        t1, t2, G, GtG1 = pyramids
        R = pin.XYZQUATToSE3(q[:7]).rotation
        ang = self._ang_target(q, v, ref) if self.cfg.w_ang > 0 else self._no_rhs
        root_target = self.root_target(q, v, ref, R)
        n_in = self.n_in
        C, lo, hi = np.empty((n_in, self.n)), np.empty(n_in), np.empty(n_in)
        T_f = np.empty((self.nv, self.nf))
        push = np.empty(N_CONTACT, dtype=np.bool_)
        anchor = ref.anchor if self.cfg.slide_anchors else None
        planted = np.empty(N_CONTACT, dtype=np.bool_)
        anchors = np.empty((N_CONTACT, 3))
        r = _qp_kernel.fill_rows(
            s.M,
            s.h,
            s.jacobians,
            s.drifts,
            s.positions,
            s.velocities,
            v,
            np.ascontiguousarray(R),
            ref.joints,
            ref.joint_vel,
            root_target,
            ref.contact,
            ref.contact if ref.approach is None else ref.approach,
            surf.distance,
            surf.normal,
            G,
            t1,
            t2,
            self._no_anchor if anchor is None else anchor,
            self._w_tau,
            self._lin_i64,
            self._par,
            self._X,
            self._y,
            C,
            lo,
            hi,
            T_f,
            push,
            planted,
            anchors,
        )
        Xr = self._X[:r]
        H = Xr.T @ Xr
        g = Xr.T @ self._y[:r]
        np.negative(g, out=g)
        _qp_kernel.add_diagonal_terms(
            H, g, ang, self._rot_i64, surf.distance, GtG1, push, self._par
        )
        A_eq, b_eq = self._equality(R, root_target)
        return FrameProblem(H, g, A_eq, b_eq, C, lo, hi, push, planted, anchors), G

    def hover_rows(
        self,
        s: DynamicsState,
        v: np.ndarray,
        ref: FrameReference,
        distance: np.ndarray,
        t1: np.ndarray,
        t2: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The hover task t . J a = -t . J v / dt (numpy; no weight, ``Config.w_hover``).

        For each labelled foot point above ``slide_gate`` and below ``touch_range``,
        along both tangents: its next-step tangential velocity asked to be zero.

        Args:
            s: Dynamics at the state (28 points, the 4 foot points last).
            v: (nv,) state velocity.
            ref: The frame's reference (its ``contact`` labels).
            distance: (4,) the foot points' distances to their surfaces [m].
            t1: (4, 3) the first tangent of each of those surfaces.
            t2: (4, 3) the second.

        Returns:
            ``(J (2 m, nv), rhs (2 m,))`` for the m points held: t1 rows, then t2.
        """
        cfg = self.cfg
        gate = np.inf if cfg.slide_gate is None else cfg.slide_gate
        held = np.flatnonzero(ref.contact & (distance > gate) & (distance < cfg.touch_range))
        J_feet = s.jacobians[24 + held]
        Jt = np.concatenate(
            [np.einsum("ki,kij->kj", t1[held], J_feet), np.einsum("ki,kij->kj", t2[held], J_feet)]
        )
        return Jt, -(Jt @ v) / self.dt

    def linear_pd_rows(
        self, s: DynamicsState, ref: FrameReference
    ) -> tuple[np.ndarray, np.ndarray]:
        """The linear PD task J a = rhs of the tracked joints (numpy; no weight).

        ``lin_mode="relative"``: J = J_i - J_pelvis and rhs = kp dp + kd dv - (Jdot v)_rel
        with dp, dv the reference-minus-state positions and velocities relative to
        the pelvis; ``"velocity"``: J = J_i, rhs = kp dt v_ref,i - kd v_i - (Jdot v)_i.

        Returns:
            ``(J (3 m, nv), rhs (3 m,))`` for the m joints of :attr:`lin_joints`.
        """
        cfg, idx, J_pts = self.cfg, self.lin_joints, s.jacobians
        J, drift = J_pts[idx], s.drifts[idx]
        if cfg.lin_mode == "relative":
            J = J - J_pts[0]
            drift = drift - s.drifts[0]
            dp = (ref.joints[idx] - ref.joints[0]) - (s.positions[idx] - s.positions[0])
            dv = (ref.joint_vel[idx] - ref.joint_vel[0]) - (s.velocities[idx] - s.velocities[0])
            target = cfg.kp_lin * dp + cfg.kd_lin * dv
        else:
            target = cfg.kp_lin * self.dt * ref.joint_vel[idx] - cfg.kd_lin * s.velocities[idx]
        return J.reshape(-1, self.nv), (target - drift).ravel()

    def _equality(self, R: np.ndarray, root_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Hard root supervision R a_lin = target (``root="hard"``), else no rows."""
        if not self.n_eq:
            return self._no_rows, self._no_rhs
        A_eq = np.zeros((3, self.n))
        A_eq[:, :3] = R
        return A_eq, root_target

    def _assemble_numpy(
        self,
        s: DynamicsState,
        q: np.ndarray,
        v: np.ndarray,
        ref: FrameReference,
        surf: Surface,
        pyramids: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    ) -> tuple[FrameProblem, np.ndarray]:
        cfg, dt, nv = self.cfg, self.dt, self.nv
        t1, t2, G, GtG1 = pyramids
        n_foot = surf.normal[:N_CONTACT]
        J_pts = s.jacobians  # (28, 3, nv): 24 joints then 4 foot points
        Jc = J_pts[24:].reshape(3 * N_CONTACT, nv)
        R = pin.XYZQUATToSE3(q[:7]).rotation

        # All dense least-squares rows w (X x - y), stacked in one buffer so H = X'X
        # is one product: torques through the equation of motion, tau = T x + h
        # with T = [M, -Jc^T G] (the root's 6 rows, the joints', and the
        # world-vertical root force (R tau_root,lin)_y); then the linear PD and
        # soft root supervision rows, which act on a only.
        X, y = self._X, self._y
        wt = self._w_tau
        T_f = -(Jc.T @ G)  # (nv, 16): the torque of the contact forces
        np.multiply(s.M, wt[:nv, None], out=X[:nv, :nv])
        np.multiply(T_f, wt[:nv, None], out=X[:nv, nv:])
        X[nv, :nv] = (wt[nv] * R[1]) @ s.M[:3]
        X[nv, nv:] = (wt[nv] * R[1]) @ T_f[:3]
        y[:nv] = -wt[:nv] * s.h
        y[nv] = -wt[nv] * (R[1] @ s.h[:3])
        r = nv + 1
        if cfg.w_lin > 0:
            J_lin, rhs = self.linear_pd_rows(s, ref)
            m = len(rhs)
            X[r : r + m, :nv] = cfg.w_lin * J_lin
            y[r : r + m] = cfg.w_lin * rhs
            r += m
        root_target = self.root_target(q, v, ref, R)
        if cfg.root == "soft" and cfg.w_drift > 0:
            X[r : r + 3, :3] = cfg.w_drift * R
            y[r : r + 3] = cfg.w_drift * root_target
            r += 3
        d = surf.distance[:N_CONTACT]
        if cfg.w_touch > 0:
            # Touchdown: n . (J a) = (-d / touch_time - n . J v) / dt for labelled points above.
            near = ref.contact if ref.approach is None else ref.approach
            hover = near & (d > 0) & (d < cfg.touch_range)
            if hover.any():
                hov = np.flatnonzero(hover)
                Jn = np.einsum("ki,kij->kj", n_foot[hov], J_pts[24 + hov])
                speed = d[hov] / cfg.touch_time
                if cfg.touch_speed is not None:
                    speed = np.minimum(speed, cfg.touch_speed)
                target = (-speed - Jn @ v) / dt
                X[r : r + hov.size, :nv] = cfg.w_touch * Jn
                X[r : r + hov.size, nv:] = 0.0
                y[r : r + hov.size] = cfg.w_touch * target
                r += hov.size
        if cfg.w_hover > 0:
            Jt, rhs = self.hover_rows(s, v, ref, d, t1, t2)
            X[r : r + len(Jt), :nv] = cfg.w_hover * Jt
            X[r : r + len(Jt), nv:] = 0.0
            y[r : r + len(Jt)] = cfg.w_hover * rhs
            r += len(Jt)
        Xr = X[:r]
        H = Xr.T @ Xr
        g = -(Xr.T @ y[:r])

        # Angular PD on the rotational coordinates (identity rows of a).
        if cfg.w_ang > 0:
            target = self._ang_target(q, v, ref)
            w2 = cfg.w_ang**2
            H[self.rot, self.rot] += w2
            g[self.rot] -= w2 * target

        # Contact-force regularisers: height-weighted on lambda_k = G_k f_k, tiny on f.
        wl2 = (cfg.w_lambda * np.maximum(d, cfg.lambda_min_height)) ** 2
        H[self._f_rows, self._f_cols] += (GtG1 * wl2[:, None, None]).ravel()
        H[self._f_diag, self._f_diag] += cfg.w_f**2
        H[self._a_diag, self._a_diag] += cfg.w_acc**2

        # Inequalities on a: no sliding (8 rows), non-penetration (4 + 24 rows).
        free = (J_pts @ v)[self._order]  # (28, 3) displacement rate at a = 0, surf order
        C = self._C0.copy()
        lo = np.full(self.n_in, -INF)
        hi = np.full(self.n_in, INF)
        tang = np.concatenate([t1, t2])  # (8, 3): t1 of the 4 points, then t2
        Jf = J_pts[24:]
        C[: 2 * N_CONTACT, :nv] = dt * np.concatenate(
            [np.einsum("ki,kij->kj", t1, Jf), np.einsum("ki,kij->kj", t2, Jf)]
        )
        planted = np.zeros(N_CONTACT, dtype=bool)
        feet = s.positions[24:]
        anchors = np.full((N_CONTACT, 3), np.nan)
        if cfg.no_sliding:
            planted = ref.contact.copy()
            if cfg.slide_gate is not None:
                planted &= d <= cfg.slide_gate
            slide = np.concatenate([planted, planted])
            ft = np.einsum("ki,ki->k", tang, np.concatenate([free[:N_CONTACT], free[:N_CONTACT]]))
            anchors[planted] = feet[planted]
            anchor = ref.anchor if cfg.slide_anchors else None
            if anchor is not None:  # t . (p - p_anchor) / dt where the anchor is kept
                e = feet - anchor
                slid = np.einsum("ki,ki->k", tang, np.concatenate([e, e]))  # along t1, t2
                keep = planted & (slid[:N_CONTACT] ** 2 + slid[N_CONTACT:] ** 2 <= ANCHOR_REACH**2)
                anchors[keep] = anchor[keep]
                ft += np.where(np.concatenate([keep, keep]), slid, 0.0) / dt  # NaN: not kept
            bound = np.where(slide, cfg.slide_eps, INF)
            if cfg.slide_release is not None and cfg.slide_gate is not None:
                lifted = ref.contact & ~planted  # labelled, above the gate
                opened = cfg.slide_eps + (d - cfg.slide_gate) / cfg.slide_release
                bound = np.where(np.concatenate([lifted, lifted]), np.tile(opened, 2), bound)
            lo[: 2 * N_CONTACT] = -bound - ft
            hi[: 2 * N_CONTACT] = bound - ft
        pen = slice(2 * N_CONTACT, self._f_row0)
        nrm = surf.normal[self._to_points]  # normals in the dynamics' point order
        C[pen, :nv] = (dt * np.einsum("ki,kij->kj", nrm, J_pts))[self._order]
        if cfg.non_penetration:
            fn = np.einsum("ki,ki->k", surf.normal, free)
            out = -surf.distance / dt
            out[N_CONTACT:] = np.minimum(out[N_CONTACT:], self._depenetration)  # joints only
            lo[pen] = out - fn

        # Pyramid coefficients f >= 0 for the points that may push.
        push = ref.contact.copy()
        if cfg.gate_distance is not None:
            push &= d <= cfg.gate_distance
        lo[self._f_row0 : self._cap_row0] = 0.0
        hi[self._cap_row0 : self._root_row0] = self._force_cap * gate_share(
            d, cfg.gate_distance, cfg.gate_ramp
        )
        # Root residual force (base frame), tau_root,lin = T[:3] x + h[:3], within +-cap.
        C[self._root_row0 :, :nv] = s.M[:3]
        C[self._root_row0 :, nv:] = T_f[:3]
        lo[self._root_row0 :] = -self._root_cap - s.h[:3]
        hi[self._root_row0 :] = self._root_cap - s.h[:3]
        # The others' f_k = 0 is imposed by elimination, not by active rows: their
        # columns are decoupled (identity block, zero gradient, zero in every row).
        # Same solution; measured 30 % faster, as the KKT system loses 4 rows per point.
        for k in np.flatnonzero(~push).tolist():
            cols = slice(nv + N_EDGES * k, nv + N_EDGES * (k + 1))
            H[cols, :] = 0.0
            H[:, cols] = 0.0
            H[cols, cols] = np.eye(N_EDGES)
            g[cols] = 0.0
            C[:, cols] = 0.0
            lo[self._f_row0 + N_EDGES * k : self._f_row0 + N_EDGES * (k + 1)] = -INF

        A_eq, b_eq = self._equality(R, root_target)
        return FrameProblem(H, g, A_eq, b_eq, C, lo, hi, push, planted, anchors), G

    def root_target(
        self, q: np.ndarray, v: np.ndarray, ref: FrameReference, R: np.ndarray
    ) -> np.ndarray:
        """World-frame pelvis acceleration (3,) that root supervision asks for [m/s^2].

        With ``root_kp`` set: the PD a = kp (r_{t+1} - p - dt v) + kd (v_ref - v),
        v_ref = (r_{t+2} - r_{t+1}) / dt, on the pelvis position p and velocity v.
        With ``root_kp=None``, the one-step (deadbeat) targets: ``root_lead="next"``
        reaches r_{t+1} after this step, a = (r_{t+1} - p - dt v) / dt^2 (kp = 1/dt^2,
        kd = 0 above); ``"explicit"`` is the paper's ((r_{t+2} - r_{t+1}) / dt - v) / dt.
        """
        dt, cfg = self.dt, self.cfg
        v_world = R @ v[:3]
        if cfg.root_kp is not None:
            v_ref = (ref.root_next2 - ref.root_next) / dt
            return cfg.root_kp * (ref.root_next - q[:3] - dt * v_world) + cfg.root_kd * (
                v_ref - v_world
            )
        if cfg.root_lead == "explicit":
            v_target = (ref.root_next2 - ref.root_next) / dt
        else:
            v_target = (ref.root_next - q[:3]) / dt
        return (v_target - v_world) / dt

    # ------------------------------------------------------------------ solve
    def solve(
        self, problem: FrameProblem, G: np.ndarray, h: np.ndarray, M: np.ndarray, Jc: np.ndarray
    ) -> FrameSolution | None:
        """Solve, relaxing on failure; ``None`` if every attempt failed.

        First the active-set hot start (:func:`physdyn.active_set.hot_start`, up to
        ``config.active_set_trials`` KKT solves from the previous frame's tight
        rows, accepted only when the QP's KKT conditions hold to ``eps_abs``).
        Then ProxSuite, warm-started, on: the full problem; without the
        no-sliding rows; without any inequality rows; without the root equality.
        Each ProxSuite attempt is limited to ``config.max_iter`` iterations.
        """
        t0 = time.perf_counter()
        iters = 0
        P = problem
        if self.cfg.active_set_trials:
            side = np.zeros(self.n_in, np.int8) if self._side is None else self._side.copy()
            hot = hot_start(
                P.H, P.g, P.A, P.b, P.C, P.l, P.u, side, self.cfg.eps_abs, INF,
                self.cfg.active_set_trials,
            )  # fmt: skip
            if hot is not None:
                self._side = side
                return self._solution(P, G, h, M, Jc, hot[0], 0, 0, t0, hot[3])
        ok = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        for level in range(4 if self.n_eq else 3):
            lo, hi, A, b = self._attempt(P, level)
            if self._qp is None:
                self._qp = self._new_solver()
                self._qp.init(P.H, P.g, A, b, P.C, lo, hi, mu_in=self.cfg.mu_in)
                self._since_preconditioner = 0
            else:
                # Ruiz equilibration costs more than a solve (~450 µs against ~200 µs)
                # and the problem's scales change slowly: same body, weights and rows.
                refresh = self._since_preconditioner >= PRECONDITIONER_INTERVAL
                self._since_preconditioner = 0 if refresh else self._since_preconditioner + 1
                # mu_in must be passed on every update: ProxSuite resets it otherwise.
                self._qp.update(
                    H=P.H,
                    g=P.g,
                    A=A,
                    b=b,
                    C=P.C,
                    l=lo,
                    u=hi,
                    mu_in=self.cfg.mu_in,
                    update_preconditioner=refresh,
                )
            self._qp.solve()
            info = self._qp.results.info
            iters += int(info.iter)
            x = self._qp.results.x
            if info.status == ok and np.all(np.isfinite(x)):
                z = self._qp.results.z
                self._side = np.sign(z).astype(np.int8)
                return self._solution(P, G, h, M, Jc, x, level, iters, t0, 0)
            # A failed solve must not warm-start the next attempt.
            self._qp = None
        return None

    def _solution(
        self,
        P: FrameProblem,
        G: np.ndarray,
        h: np.ndarray,
        M: np.ndarray,
        Jc: np.ndarray,
        x: np.ndarray,
        status: int,
        iters: int,
        t0: float,
        kkt: int,
    ) -> FrameSolution:
        """The frame's result from the QP's minimiser x (accelerations, forces, torques)."""
        a = x[: self.nv].copy()
        # Project the solver's 1e-5 tolerance away: forces never pull, and
        # points that may not push have none.
        f = np.maximum(x[self.nv :], 0.0)
        f *= np.repeat(P.push, N_EDGES)
        lam = G @ f
        tau = M @ a + h - Jc.T @ lam
        return FrameSolution(
            a, lam.reshape(N_CONTACT, 3), tau, status, iters, time.perf_counter() - t0, kkt
        )

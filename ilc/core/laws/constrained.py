"""Constrained norm-optimal ILC: the norm-optimal update subject to bounds, as a sparse QP.

Each update solves

    min  ‖e_{k+1}‖²_We + ‖u_{k+1} − u_k‖²_Wd + ‖u_{k+1}‖²_Wu
    s.t. e_{k+1} = e_k − Ĝ Δ,   Δ = u_{k+1} − u_k,
         input bounds on u_{k+1}(t), rate bounds on u_{k+1}(t) − u_{k+1}(t−1),
         output bounds on the prediction y_{k+1} = y_k + Ĝ Δ  (y_k = r − e_k),
         bounds on extra LTI outputs z = S u_{k+1} (+ its response to the reference)

with the model's **states as variables**: ``x(t+1) = A_t x(t) + B_t Δ(t)``,
``ŷ(t) = C_t x(t) + D_t Δ(t)`` are equality rows of the QP, so its Hessian and
constraint matrix are banded with O(N (n + m)²) nonzeros, and memory is O(N).
The QP (built once per trial ``G``, only its linear term and bounds change from
trial to trial) is solved by CasADi's ``conic`` interface with OSQP (or qpOASES
for short trials), warm-started from the last solution.  The dense "Toeplitz"
QP in the inputs alone is the baseline in ``analysis/bench_constrained.py``.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

import casadi as ca
import control as ct
import numpy as np
import scipy.sparse as sp

from ilc._validate import (
    DimensionError,
    InfeasibleError,
    as_signal,
    bound_pair,
    weight_matrix,
)
from ilc.core.laws.base import Law
from ilc.core.laws.norm_optimal import check_weights
from ilc.core.lifted import LiftedSystem
from ilc.core.operators.base import check_model, lift_model
from ilc.core.signals import restore_shape
from ilc.core.time_varying import LTVSystem

__all__ = [
    "CONSTRAINED_SOLVERS",
    "SOLVER_TOLERANCE",
    "ConstrainedNormOptimal",
]

#: The QP solvers of :class:`ConstrainedNormOptimal` (all shipped with CasADi).
CONSTRAINED_SOLVERS = ("osqp", "qpoases")

#: OSQP's iteration limits: a first, short run (the active-set refinement usually
#: finishes from there), then a long one when the refinement does not converge.
OSQP_ITERATIONS = (2_000, 100_000)

#: Entries of the QP matrices below this, relative to the largest, are dropped
#: (round-off of the state-space realisation that only hurts the conditioning).
DROP_RTOL = 1e-14

#: Absolute and relative tolerance of the QP solver (OSQP's ADMM stops there, then
#: polishes the solution by an exact solve on its active set): bounds hold to it.
SOLVER_TOLERANCE = 1e-6

_INF = 1e20  # CasADi's "no bound"


def _window_form(Gh):
    """``(A_t, B_t, C_t, D_t, r, T)`` of a model: plant-time matrices, delay, samples.

    An LTI model is its shifted state space ``(A, B, C A^r, h_r)`` on the window
    (delay 0, ``T = N``, broadcast, no copies); an LTV model is itself.  ``None``
    for a :class:`~ilc.LiftedMatrix` (no state space).
    """
    N = Gh.N
    if isinstance(Gh, LiftedSystem):
        mats = [np.broadcast_to(np.asarray(m, float), (N, *np.shape(m))) for m in Gh.shifted]
        return (*mats, 0, N)
    if isinstance(Gh, LTVSystem):
        return Gh.A_t, Gh.B_t, Gh.C_t, Gh.D_t, Gh.delay, N + Gh.delay
    return None


def _state_rows(A, B, nu, n_inputs_used, col_x, col_u, row0):
    """COO triplets of ``x(t) − A_{t−1} x(t−1) − B_{t−1} Δ(t−1) = 0`` (``x(0) = 0``)."""
    T, nx = A.shape[0], A.shape[1]
    rows, cols, vals = [], [], []
    t = np.arange(T)
    a = np.arange(nx)
    rows.append((row0 + t[:, None] * nx + a).ravel())
    cols.append((col_x + t[:, None] * nx + a).ravel())
    vals.append(np.ones(T * nx))
    if T > 1:
        tt, aa, bb = np.meshgrid(np.arange(1, T), a, a, indexing="ij")
        rows.append((row0 + tt * nx + aa).ravel())
        cols.append((col_x + (tt - 1) * nx + bb).ravel())
        vals.append(-A[tt - 1, aa, bb].ravel())
        steps = np.arange(1, min(T, n_inputs_used + 1))  # Δ(t−1) exists for t−1 < N
        tt, aa, ii = np.meshgrid(steps, a, np.arange(nu), indexing="ij")
        rows.append((row0 + tt * nx + aa).ravel())
        cols.append((col_u + (tt - 1) * nu + ii).ravel())
        vals.append(-B[tt - 1, aa, ii].ravel())
    return rows, cols, vals


def _output_rows(C, D, r, N, nu, col_x, col_u):
    """COO triplets of ``ŷ(i) = C_{r+i} x(r+i) + D_{r+i} Δ(r+i)`` for ``i = 0..N-1``."""
    ny, nx = C.shape[1], C.shape[2]
    ii, pp, bb = np.meshgrid(np.arange(N), np.arange(ny), np.arange(nx), indexing="ij")
    rows = [(ii * ny + pp).ravel()]
    cols = [(col_x + (r + ii) * nx + bb).ravel()]
    vals = [C[r + ii, pp, bb].ravel()]
    nd = N - r  # Δ(r+i) exists for r + i < N
    if nd > 0:
        ii, pp, jj = np.meshgrid(np.arange(nd), np.arange(ny), np.arange(nu), indexing="ij")
        rows.append((ii * ny + pp).ravel())
        cols.append(((r + ii) * nu + jj).ravel())
        vals.append(D[r + ii, pp, jj].ravel())
    return rows, cols, vals


def _coo(parts, shape):
    rows, cols, vals = (np.concatenate(p) if p else np.zeros(0) for p in parts)
    M = sp.coo_matrix((vals, (rows.astype(np.int64), cols.astype(np.int64))), shape=shape).tocsc()
    return _clean(M)


def _clean(M):
    """Drop round-off entries (below :data:`DROP_RTOL` of the largest) and explicit zeros."""
    M = sp.csc_matrix(M)
    if M.nnz:
        M.data[np.abs(M.data) <= DROP_RTOL * np.abs(M.data).max()] = 0.0
    M.eliminate_zeros()
    return M


def _casadi(M) -> ca.DM:
    M = sp.csc_matrix(M)
    M.sort_indices()
    sparsity = ca.Sparsity(M.shape[0], M.shape[1], M.indptr.tolist(), M.indices.tolist())
    return ca.DM(sparsity, M.data)


@dataclass(frozen=True, eq=False)
class ConstrainedNormOptimal(Law):
    """Norm-optimal ILC subject to input, rate, output and actuator bounds.

    Each update solves the norm-optimal problem of :class:`~ilc.NormOptimal`
    (predicted with the model ``Ĝ``) subject to per-sample bounds, as a sparse
    quadratic program with the model's states as variables (see the module
    docstring), and returns ``u_{k+1} = u_k + step · Δ*``.

    Parameters
    ----------
    model : control.LTI, LiftedSystem, LTVSystem or LiftedMatrix
        The model ``Ĝ``, lifted on the trial's window.  A state-space model (LTI
        or LTV) gives the banded QP; a :class:`~ilc.LiftedMatrix` model (no
        states) a QP with its dense matrix as constraint rows.
    error_weight, input_weight, change_weight : float or array_like
        ``We``, ``Wu``, ``Wd`` per sample, as in :class:`~ilc.NormOptimal`.
    input_bounds : pair, optional
        ``(lo, hi)`` on the next input ``u_{k+1}``: scalars or ``(nu, N)``
        arrays; ``None`` or ``±inf`` for an unbounded side.
    rate_bounds : pair, optional
        ``(lo, hi)`` on ``u_{k+1}(t) − u_{k+1}(t−1)``, ``t = 1..N-1``, per sample
        (not divided by ``dt``): scalars or ``(nu, N-1)`` arrays.
    output_bounds : pair, optional
        ``(lo, hi)`` on the predicted output ``y_k + Ĝ (u_{k+1} − u_k)`` on the
        window, with ``y_k = r − e_k``: scalars or ``(ny, N)`` arrays.  Needs the
        reference (``law.bind(G, reference=r)``, or :func:`ilc.simulate`).
    constrained_outputs : list of tuple, optional
        Bounds on extra LTI outputs of the input: ``(system, lo, hi)`` or
        ``(system, lo, hi, offset)``.  ``system`` is a discrete python-control
        system with ``nu`` inputs (the learning input) or ``nu + ny`` inputs (the
        learning input, then the reference on the window, sample for sample),
        started from rest at the first sample; ``offset`` ``(nz, N)`` is added
        (for example the signal's response to everything else).  ``lo``/``hi``
        as for ``input_bounds``.  Example: the total actuator command
        ``u_fb + u_ff`` of a feedback loop whose feedforward is learned.
    step : float, default 1.0
        Step ``0 < step <= 1`` along the constrained optimum.  With ``step < 1``
        the input and rate bounds still hold when ``u_k`` meets them (convexity).
    solver : {"osqp", "qpoases"}, default "osqp"
        OSQP (sparse ADMM with solution polishing) on the banded QP, refined by
        CasADi's sparse active-set solver ``qrqp`` started from OSQP's solution and
        multipliers (usually one iteration: the active bounds then hold to
        round-off), or qpOASES
        (active set) on the condensed QP in the inputs alone (dense
        ``N nu × N nu``: for short trials, a few hundred samples).

    Notes
    -----
    *Guarantees.*  With an exact model and an input ``u_k`` that meets every
    bound, ``u_{k+1} = u_k`` is feasible, so the cost, and with ``Wd = Wu = 0``
    the weighted error norm, never increases from trial to trial.  The bounds
    hold to the solver's tolerance :data:`SOLVER_TOLERANCE` for the prediction
    with the model; a mismatched plant may violate output bounds.  When no bound
    is active the update equals :class:`~ilc.NormOptimal` with the same weights
    and step.

    The law is not affine: :func:`ilc.convergence` does not certify it
    (certify the unconstrained :class:`~ilc.NormOptimal`, its behaviour while
    no bound is active).

    Raises
    ------
    InfeasibleError
        At an update, when no input meets the bounds; the message names the
        bounds that conflict.
    ValueError
        On a lower bound above an upper bound, an unknown solver, ``step`` outside
        ``(0, 1]``, or a missing reference for output bounds.

    Examples
    --------
    >>> import control as ct, numpy as np, ilc
    >>> G = ilc.LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 0.1), N=5)
    >>> law = ilc.ConstrainedNormOptimal(G, change_weight=1e-6, input_bounds=(-0.8, 0.8))
    >>> law.update(G, np.zeros(5), np.ones(5)).round(6)
    array([0.8, 0.6, 0.5, 0.5, 0.5])
    """

    model: Any
    error_weight: Any = 1.0
    input_weight: Any = 0.0
    change_weight: Any = 0.0
    input_bounds: Any = None
    rate_bounds: Any = None
    output_bounds: Any = None
    constrained_outputs: Any = None
    step: float = 1.0
    solver: str = "osqp"

    #: :func:`ilc.simulate` gives this law the reference (``bind(G, reference=r)``).
    uses_reference = True

    def __post_init__(self):
        check_model(self.model)
        check_weights(self)
        if self.solver not in CONSTRAINED_SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(map(repr, CONSTRAINED_SOLVERS))}, "
                             f"got {self.solver!r}")
        if (isinstance(self.step, bool) or not isinstance(self.step, numbers.Real)
                or not 0 < self.step <= 1):
            raise ValueError(f"step must be a number in (0, 1], got {self.step!r}")
        for name in ("input_bounds", "rate_bounds", "output_bounds"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, tuple | list) or len(v) != 2):
                raise TypeError(f"{name} must be a pair (lo, hi), got {v!r}")
        outs = self.constrained_outputs
        if outs is not None:
            if not isinstance(outs, list | tuple):
                raise TypeError("constrained_outputs must be a list of (system, lo, hi) tuples")
            for k, item in enumerate(outs):
                if not isinstance(item, tuple | list) or len(item) not in (3, 4):
                    raise TypeError(f"constrained_outputs[{k}] must be (system, lo, hi) or "
                                    f"(system, lo, hi, offset), got {item!r}")
                if not isinstance(item[0], ct.LTI) or not ct.isdtime(item[0], strict=True):
                    raise TypeError(f"constrained_outputs[{k}]: the system must be a discrete "
                                    f"python-control LTI system, got {type(item[0]).__name__}")

    def __repr__(self) -> str:
        active = [n for n in ("input_bounds", "rate_bounds", "output_bounds",
                              "constrained_outputs") if getattr(self, n) is not None]
        return (f"ConstrainedNormOptimal(bounds=[{', '.join(active)}], step={self.step:g}, "
                f"solver={self.solver!r})")

    def bind(self, G, reference=None):
        """Precompute the QP for the trial ``G`` (cached per ``G``); set the reference.

        Parameters
        ----------
        G : LiftedSystem, LTVSystem, LiftedMatrix or trial map
            The trial.
        reference : array_like, optional
            ``y_d`` on the output window ``(ny, N)``: needed by output bounds and by
            constrained outputs that take the reference.
        """
        b = super().bind(G)
        if reference is not None:
            b.set_reference(as_signal(reference, "reference", G.n_outputs, G.N)[0])
        return b

    def update(self, G, u, e, *, reference=None) -> np.ndarray:
        """One constrained learning update: the next trial's input.

        As :meth:`ilc.Law.update`; ``reference`` as in :meth:`bind`.
        """
        b = self.bind(G, reference=reference)
        u2, was_1d = as_signal(u, "u", G.n_inputs, G.N)
        e2, _ = as_signal(e, "e", G.n_outputs, G.N)
        return restore_shape(b.update(u2, e2), was_1d)

    def _bind(self, G):
        return _ConstrainedBound(self, G)


class _ConstrainedBound:
    """The QP of one trial: structure built once, linear term and bounds per update."""

    causal = False
    input_identity = True

    def __init__(self, law, G, *, condensed=None):
        self.law = law
        if condensed is None:
            condensed = law.solver == "qpoases"
        N, nu, ny = G.N, G.n_inputs, G.n_outputs
        self.N, self.nu, self.ny = N, nu, ny
        self.We = weight_matrix(law.error_weight, "error_weight", ny)
        self.Wu = weight_matrix(law.input_weight, "input_weight", nu)
        self.Wd = weight_matrix(law.change_weight, "change_weight", nu)
        Gh = lift_model(law.model, G)
        self.reference = None
        # -- bounds (validated against the trial's shape) --------------------------------
        self.ubounds = None if law.input_bounds is None else bound_pair(
            law.input_bounds, "input_bounds", nu, N)
        self.rbounds = None
        if law.rate_bounds is not None and N > 1:
            self.rbounds = bound_pair(law.rate_bounds, "rate_bounds", nu, N - 1)
        self.ybounds = None if law.output_bounds is None else bound_pair(
            law.output_bounds, "output_bounds", ny, N)
        self.outputs = [self._constrained_output(k, item)
                        for k, item in enumerate(law.constrained_outputs or ())]
        # -- variables: Δ (N nu), model states, constrained-output states -----------------
        # (condensed: Δ alone, with the dense lifted matrices as rows: qpOASES, baseline)
        form = None if condensed else _window_form(Gh)
        n_delta = N * nu
        parts = [[], [], []]  # equality rows (dynamics)
        row = 0
        col = n_delta
        if form is None:  # dense rows ŷ = M Δ (a LiftedMatrix model has no states)
            Ly = sp.csc_matrix(Gh.matrix)
        else:
            A, B, C, D, r, T = form
            for p, q in zip(parts, _state_rows(A, B, nu, N, col, 0, row), strict=True):
                p.extend(q)
            ly_parts = _output_rows(C, D, r, N, nu, col, 0)
            row += T * A.shape[1]
            col += T * A.shape[1]
            Ly = None
        z_rows = []
        for o in self.outputs:
            if condensed:
                z_rows.append((sp.csc_matrix(o["u"].matrix), o))
                continue
            As, Bs, Cs, Ds = (np.broadcast_to(m, (N, *m.shape)) for m in o["ss"])
            for p, q in zip(parts, _state_rows(As, Bs, nu, N, col, 0, row), strict=True):
                p.extend(q)
            z_rows.append((_output_rows(Cs, Ds, 0, N, nu, col, 0), o))
            row += N * As.shape[1]
            col += N * As.shape[1]
        nw = col
        self.n_delta, self.nw, self.n_eq = n_delta, nw, row
        if Ly is None:
            Ly = _coo(ly_parts, (N * ny, nw))
        else:
            Ly.resize((N * ny, nw))
        self.Ly = Ly
        blocks = [_coo(parts, (row, nw))] if row else []
        self.groups = []  # (name, first row, last row) of the inequality rows
        nrow = row

        def group(name, M):
            nonlocal nrow
            blocks.append(M)
            self.groups.append((name, nrow, nrow + M.shape[0]))
            nrow += M.shape[0]

        if self.ybounds is not None:
            group("output_bounds", Ly)
        if self.rbounds is not None:
            e = np.ones(N * nu)
            Dm = sp.diags([e[nu:], -e[nu:]], [nu, 0], shape=((N - 1) * nu, n_delta))
            Dm.resize(((N - 1) * nu, nw))
            group("rate_bounds", sp.csc_matrix(Dm))
        for k, (zparts, o) in enumerate(z_rows):
            if sp.issparse(zparts):
                zparts.resize((N * o["nz"], nw))
                group(f"constrained_outputs[{k}]", zparts)
            else:
                group(f"constrained_outputs[{k}]", _coo(zparts, (N * o["nz"], nw)))
        self.Acon = _clean(sp.vstack(blocks, format="csc") if blocks else sp.csc_matrix((0, nw)))
        # -- Hessian: ĜΔ weighted, plus Δ weights --------------------------------------------
        We_b = sp.kron(sp.eye(N), sp.csc_matrix(self.We))
        R_b = sp.kron(sp.eye(N), sp.csc_matrix(self.Wd + self.Wu))
        R_b.resize((n_delta, n_delta))
        S = sp.eye(n_delta, nw, format="csc")
        self.H = _clean(Ly.T @ We_b @ Ly + S.T @ R_b @ S)
        self.LyTWe = sp.csc_matrix(Ly.T @ We_b)
        self._solver = self._make_solver()
        self._warm = None

    # -- inputs of the problem -----------------------------------------------------------
    def _constrained_output(self, k, item):
        system, lo, hi = item[:3]
        name = f"constrained_outputs[{k}]"
        sys = ct.ss(system)
        nu, ny, N = self.nu, self.ny, self.N
        if sys.ninputs not in (nu, nu + ny):
            raise DimensionError(
                f"{name}: the system must have {nu} inputs (the learning input) or {nu + ny} "
                f"(the learning input and the reference), got {sys.ninputs}")
        nz = sys.noutputs
        A, B, C, D = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
        if A.shape[0] == 0:  # a static gain: one dummy state keeps the layout uniform
            A, B, C = np.zeros((1, 1)), np.zeros((1, sys.ninputs)), np.zeros((nz, 1))
        ss_u = (A, B[:, :nu], C, D[:, :nu])
        lifted_u = LiftedSystem(ct.ss(*ss_u, True), N, delay=0)
        lifted_r = None
        if sys.ninputs == nu + ny:
            lifted_r = LiftedSystem(ct.ss(A, B[:, nu:], C, D[:, nu:], True), N, delay=0)
        offset = np.zeros((nz, N))
        if len(item) == 4:
            offset = as_signal(item[3], f"{name} offset", nz, N)[0]
        lo, hi = bound_pair((lo, hi), name, nz, N)
        return {"ss": ss_u, "nz": nz, "u": lifted_u, "r": lifted_r, "offset": offset,
                "lo": lo, "hi": hi, "name": name}

    def set_reference(self, r):
        self.reference = r

    def _osqp_options(self, max_iter):
        tol = SOLVER_TOLERANCE
        return {"osqp": {"verbose": False, "eps_abs": tol, "eps_rel": tol, "polish": True,
                         "polish_refine_iter": 10, "max_iter": max_iter,
                         "eps_prim_inf": 1e-7, "eps_dual_inf": 1e-7},
                "warm_start_primal": True, "warm_start_dual": True, "error_on_fail": False}

    def _make_solver(self):
        tol = SOLVER_TOLERANCE
        if self.law.solver == "osqp":
            opts = self._osqp_options(OSQP_ITERATIONS[0])
        else:
            opts = {"printLevel": "none", "error_on_fail": False, "terminationTolerance": tol}
        self._h = _casadi(self.H)
        self._a = _casadi(self.Acon)
        shape = {"h": self._h.sparsity(), "a": self._a.sparsity()}
        self._refine = None
        self._patient = None
        if self.law.solver == "osqp":
            self._patient = ca.conic("constrained_ilc_patient", "osqp", shape,
                                     self._osqp_options(OSQP_ITERATIONS[1]))
            # an exact active-set solve from OSQP's solution and multipliers: usually one
            # iteration, it makes the active bounds hold to round-off
            self._refine = ca.conic("constrained_ilc_refine", "qrqp", shape, {
                "print_iter": False, "print_header": False, "print_info": False,
                "error_on_fail": False, "max_iter": 1000})
        return ca.conic("constrained_ilc", self.law.solver, shape, opts)

    def _bounds(self, u, e):
        """``(lbx, ubx, lba, uba)`` for the update from ``(u_k, e_k)``."""
        lbx = np.full(self.nw, -_INF)
        ubx = np.full(self.nw, _INF)
        if self.ubounds is not None:
            lo, hi = self.ubounds
            lbx[: self.n_delta] = (lo - u).T.reshape(-1)
            ubx[: self.n_delta] = (hi - u).T.reshape(-1)
        lba, uba = [np.zeros(self.n_eq)], [np.zeros(self.n_eq)]
        for name, _, _ in self.groups:
            if name == "output_bounds":
                y = self._reference(name) - e
                lo, hi = self.ybounds
                lba.append((lo - y).T.reshape(-1))
                uba.append((hi - y).T.reshape(-1))
            elif name == "rate_bounds":
                du = np.diff(u, axis=1)
                lo, hi = self.rbounds
                lba.append((lo - du).T.reshape(-1))
                uba.append((hi - du).T.reshape(-1))
            else:
                o = self.outputs[int(name.split("[")[1].rstrip("]"))]
                z = o["u"]._apply2d(u) + o["offset"]
                if o["r"] is not None:
                    z = z + o["r"]._apply2d(self._reference(name))
                lba.append((o["lo"] - z).T.reshape(-1))
                uba.append((o["hi"] - z).T.reshape(-1))
        clip = lambda v: np.clip(np.concatenate(v), -_INF, _INF)  # noqa: E731
        return (np.clip(lbx, -_INF, _INF), np.clip(ubx, -_INF, _INF), clip(lba), clip(uba))

    def _reference(self, name):
        if self.reference is None:
            raise ValueError(
                f"{name} need the reference: give it by law.bind(G, reference=r), "
                "law.update(G, u, e, reference=r), or run the law with ilc.simulate")
        return self.reference

    def _solve(self, g, lbx, ubx, lba, uba, warm=None):
        args = {"h": self._h, "a": self._a, "g": g, "lbx": lbx, "ubx": ubx, "lba": lba,
                "uba": uba}
        if warm is not None:
            args.update(x0=warm[0], lam_x0=warm[1], lam_a0=warm[2])
        cold = {k: v for k, v in args.items() if k not in ("x0", "lam_x0", "lam_a0")}
        for solver in (self._solver, self._patient):  # few ADMM iterations, then many
            if solver is None:
                break
            sol = solver(**args)
            stats = solver.stats()
            ok, status = bool(stats["success"]), str(stats.get("return_status", ""))
            if self._refine is None or "infeasible" in status.lower():
                return sol, ok, status
            start = dict(cold, x0=sol["x"], lam_x0=sol["lam_x"], lam_a0=sol["lam_a"])
            fine = self._refine(**start)  # exact, from OSQP's active set
            if self._refine.stats()["success"]:
                return fine, True, status if ok else "solved by the active-set solver"
            args = start
        fine = self._refine(**cold)  # exact, from scratch
        if self._refine.stats()["success"]:
            return fine, True, "solved by the active-set solver"
        return sol, ok, status  # OSQP's own solution (to its tolerance), or its failure

    def update(self, u, e):
        g = -(self.LyTWe @ e.T.reshape(-1))
        g[: self.n_delta] += (self.Wu @ u).T.reshape(-1)
        bounds = self._bounds(u, e)
        sol, ok, status = self._solve(g, *bounds, warm=self._warm)
        if not ok:
            self._diagnose(g, bounds, status)
        self._warm = (sol["x"], sol["lam_x"], sol["lam_a"])
        delta = np.asarray(sol["x"]).reshape(-1)[: self.n_delta].reshape(self.N, self.nu).T
        return u + self.law.step * delta

    def _diagnose(self, g, bounds, status):
        """Name the bounds that make the problem infeasible, by relaxing each group."""
        lbx, ubx, lba, uba = bounds
        names = (["input_bounds"] if self.ubounds is not None else []) + [
            n for n, _, _ in self.groups]

        def feasible(drop):
            lx, ux, la, ua = lbx.copy(), ubx.copy(), lba.copy(), uba.copy()
            for name in drop:
                if name == "input_bounds":
                    lx[:], ux[:] = -_INF, _INF
                else:
                    _, a, b = next(grp for grp in self.groups if grp[0] == name)
                    la[a:b], ua[a:b] = -_INF, _INF
            return self._solve(g, lx, ux, la, ua)[1]

        if "infeasible" not in status.lower():
            raise RuntimeError(
                f"the QP solver ({self.law.solver}) did not solve the constrained update: "
                f"{status}")
        culprits = [n for n in names if feasible([n])]
        alone = [n for n in names if not feasible([m for m in names if m != n])]
        if alone:
            what = f"{' and '.join(alone)} cannot be met by any input"
        elif culprits:
            what = (f"the bounds conflict: {', '.join(names)} cannot all hold; relaxing any one "
                    f"of {', '.join(culprits)} makes the update feasible")
        else:
            what = f"the bounds {', '.join(names)} cannot all hold"
        raise InfeasibleError(
            f"the constrained norm-optimal update is infeasible ({self.law.solver}: {status}): "
            f"{what}")

    # -- not affine -----------------------------------------------------------------------
    def affine(self, *args):
        raise TypeError(
            "ConstrainedNormOptimal is not an affine law (its bounds make it piecewise affine); "
            "certify the unconstrained ilc.NormOptimal with the same weights instead")

    affine_frequency = apply_au = apply_be = apply_au_adjoint = apply_be_adjoint = affine

    def diagonal_blocks(self):
        return None

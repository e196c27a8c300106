"""Newton learning: the model-based operator in its nonlinear form.

Each update linearises the *model* trial map ``ŷ = F̂(u)`` along the last
trial's input ``u_k`` and takes the damped Gauss–Newton step

    (Ĵᵀ Ĵ + λ I) Δu = Ĵᵀ e_k,     u_{k+1} = u_k + step · Δu,      Ĵ = ∂F̂/∂u (u_k)

the nonlinear counterpart of :class:`~ilc.ModelInverse` (``λ → 0``, square
``Ĵ``: ``Δu = Ĵ⁻¹ e_k``).  Matrix-free (default), the step is the damped least
squares ``min ‖Ĵ Δu − e_k‖² + λ ‖Δu‖²`` solved by LSQR (Paige & Saunders, the
numerically stable form of conjugate gradients on the normal equations) on
the model's Jacobian-vector and vector-Jacobian products: no Jacobian is
formed and each product costs O(N) time and memory.  ``matrix_free=False``
forms ``Ĵ`` and solves the normal equations directly (small N).  With box
``bounds`` on the input the step is the bounded least squares
``lo ≤ u_k + Δu ≤ hi`` (:func:`scipy.optimize.lsq_linear`), so every trial's
input respects them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.optimize as sopt
import scipy.sparse.linalg as spla

from ilc._validate import DimensionError, as_signal, bound_pair, real_scalar
from ilc.core.laws.base import Law
from ilc.nonlinear.sparse_step import gauss_newton_step
from ilc.nonlinear.trial import check_nonlinear_trial

__all__ = [
    "NewtonILC",
    "UpdateRecord",
    "check_model_shape",
    "norm_squared",
]


@dataclass(frozen=True)
class UpdateRecord:
    """What one update of a nonlinear law cost.

    Attributes
    ----------
    seconds : float
        Wall-clock time of the update.
    iterations : int
        Solver iterations (LSQR / bounded least squares / IPOPT).
    """

    seconds: float
    iterations: int


class _Logged:
    """A frozen law that keeps the :class:`UpdateRecord` of every update it made."""

    _log: list[UpdateRecord]

    @property
    def records(self) -> tuple[UpdateRecord, ...]:
        """One :class:`UpdateRecord` per update made so far (all trials, all bindings)."""
        return tuple(self._log)

    @property
    def seconds_per_update(self) -> np.ndarray:
        """Wall-clock seconds of each update so far."""
        return np.array([r.seconds for r in self._log])

    def clear_records(self) -> None:
        """Forget the records (before a new run)."""
        self._log.clear()


def check_model_shape(model, G, name: str = "model_trial") -> None:
    """The model trial must have the shape of the trial ``G`` the law is applied to."""
    for attr in ("N", "n_inputs", "n_outputs"):
        if getattr(model, attr) != getattr(G, attr):
            raise DimensionError(f"{name} has {attr} = {getattr(model, attr)}, but the trial "
                                 f"the law is applied to has {getattr(G, attr)}")


@dataclass(frozen=True, eq=False)
class NewtonILC(_Logged, Law):
    """Damped Gauss–Newton learning on a nonlinear model (module docstring).

    Parameters
    ----------
    model_trial : NonlinearTrial
        The model of the trial map (it may differ from the plant).
    damping : float, default 1e-6
        ``λ >= 0`` of ``(ĴᵀĴ + λ I)``; relative to ``‖Ĵ‖₂²`` when ``relative_damping``.
    step : float, default 1.0
        Step length (1 is the full Gauss–Newton step).
    bounds : tuple (lo, hi), optional
        Box bounds on the input (scalars, ``(nu,)`` or ``(nu, N)``; ``None`` sides
        unbounded); every input the law returns satisfies them.
    matrix_free : bool, default True
        LSQR (bounded: LSMR inside :func:`scipy.optimize.lsq_linear`) on the model's
        ``jvp``/``vjp``, O(N) memory per product.  ``False``: the step as a sparse
        problem in the model's states, solved directly in O(N)
        (:mod:`ilc.nonlinear.sparse_step`; bounded: a primal-dual active set).
    tol : float, default 1e-12
        Relative tolerance of the matrix-free solvers.
    maxiter : int, optional
        Most matrix-free iterations per update (the solvers' defaults when omitted).
    relative_damping : bool, default True
        Scale ``damping`` by an estimate of ``‖Ĵ‖₂²`` (so it is unit-free).

    Attributes
    ----------
    records : tuple of UpdateRecord
        Time and iterations of every update made.

    Raises
    ------
    TypeError
        If ``model_trial`` is not a NonlinearTrial.
    ValueError
        If ``damping < 0``, ``step <= 0`` or ``tol <= 0``; if ``bounds`` is malformed.

    Examples
    --------
    On a linear trial the full undamped step is the model inverse: one update
    removes the error.

    >>> import casadi as ca, numpy as np, ilc
    >>> x, u = ca.SX.sym("x"), ca.SX.sym("u")
    >>> trial = ilc.NonlinearTrial(ca.Function("f", [x, u], [0.5 * x + u]), None, [0.0], 4, 0.1)
    >>> law = ilc.NewtonILC(trial, damping=0.0)
    >>> res = ilc.simulate(trial, law, np.ones(4), trials=1)
    >>> bool(res.error_norms[1] < 1e-10)
    True
    """

    model_trial: Any
    damping: float = 1e-6
    step: float = 1.0
    bounds: Any = None
    matrix_free: bool = True
    tol: float = 1e-12
    maxiter: int | None = None
    relative_damping: bool = True
    _log: list = field(default_factory=list, init=False, repr=False, compare=False)

    def __post_init__(self):
        check_nonlinear_trial(self.model_trial, "model_trial")
        for name, minimum, strict in (("damping", 0.0, False), ("step", 0.0, True),
                                      ("tol", 0.0, True)):
            value = real_scalar(getattr(self, name), name)
            if value < minimum or (strict and value == minimum):
                raise ValueError(f"{name} must be {'positive' if strict else 'non-negative'}, "
                                 f"got {value}")
            object.__setattr__(self, name, value)
        m = self.model_trial
        if self.bounds is not None:
            object.__setattr__(self, "bounds", bound_pair(self.bounds, "bounds", m.n_inputs, m.N))

    def __repr__(self) -> str:
        return (f"NewtonILC(damping={self.damping:g}, step={self.step:g}, "
                f"bounded={self.bounds is not None}, matrix_free={self.matrix_free})")

    def _bind(self, G):
        check_model_shape(self.model_trial, G)
        return _NewtonBound(self)

    def direction(self, u, e) -> np.ndarray:
        """The Gauss–Newton step ``Δu`` for the last input ``u`` and error ``e`` (2-D).

        Parameters
        ----------
        u : array_like, shape (nu, N)
        e : array_like, shape (ny, N)

        Returns
        -------
        numpy.ndarray, shape (nu, N)
            Unbounded laws: ``(ĴᵀĴ + λI)⁻¹ Ĵᵀ e``; bounded ones: the bounded least-squares step.

        Raises
        ------
        DimensionError
            If ``u`` or ``e`` has the wrong shape.
        """
        return self.bind(self.model_trial).direction(*self._signals(u, e))[0]

    def _signals(self, u, e):
        m = self.model_trial
        return as_signal(u, "u", m.n_inputs, m.N)[0], as_signal(e, "e", m.n_outputs, m.N)[0]

    def linearized(self, trial, u):
        """The law linearised at the operating input ``u``: ``u⁺ = u + step (ĴᵀĴ + λI)⁻¹ Ĵᵀ e``.

        Exact to first order at a fixed point with zero error (Gauss–Newton
        neglects the curvature of the model times the error); without bounds.
        :func:`ilc.convergence` uses it for the local rate.

        Parameters
        ----------
        trial : NonlinearTrial or trial map
            The plant (gives the shapes).
        u : array_like, shape (nu, N)
            The operating input.

        Returns
        -------
        Law
            An affine law with ``A_u = I`` and a dense ``B_e``.
        """
        from ilc.nonlinear.linearized import AffineLaw

        check_model_shape(self.model_trial, trial)
        u2, _ = self._signals(u, np.zeros((self.model_trial.n_outputs, self.model_trial.N)))
        J = self.model_trial.jacobian(u2)
        N = self.model_trial.N
        lam = self.bind(self.model_trial).damping_value(
            lambda v: (J @ v.T.reshape(-1)).reshape(N, -1).T,
            lambda w: (J.T @ w.T.reshape(-1)).reshape(N, -1).T)
        H = J.T @ J + lam * np.eye(J.shape[1])
        Be = self.step * sla.solve(H, J.T, assume_a="pos")
        return AffineLaw(np.eye(J.shape[1]), Be)


def norm_squared(jvp, vjp, shape, *, rtol: float = 1e-3, maxiter: int = 50) -> float:
    """``‖J‖₂²`` by power iteration on ``JᵀJ`` (a fixed start: deterministic).

    Parameters
    ----------
    jvp, vjp : callable
        ``v -> J v`` and ``w -> Jᵀ w`` on 2-D signals.
    shape : tuple of int
        The input signal's shape ``(nu, N)``.
    rtol : float, default 1e-3
        Relative change at which the iteration stops.
    maxiter : int, default 50

    Returns
    -------
    float
    """
    v = np.random.default_rng(0).standard_normal(shape)
    v /= np.linalg.norm(v)
    s = 0.0
    for _ in range(maxiter):
        w = vjp(jvp(v))
        s_new = float(np.linalg.norm(w))
        if s_new == 0.0:
            return 0.0
        v = w / s_new
        if abs(s_new - s) <= rtol * s_new:
            break
        s = s_new
    return s_new


class _NewtonBound:
    input_identity = True
    causal = False

    def __init__(self, law: NewtonILC):
        self.law = law
        self.model = law.model_trial

    def damping_value(self, jvp, vjp) -> float:
        """``λ``: ``damping``, times ``‖Ĵ‖₂²`` along this trial when relative."""
        law = self.law
        if not law.relative_damping or law.damping == 0.0:
            return law.damping
        m = self.model
        return law.damping * norm_squared(jvp, vjp, (m.n_inputs, m.N))

    def direction(self, u, e):
        law, m = self.law, self.model
        nu, N = m.n_inputs, m.N
        box = None if law.bounds is None else (law.bounds[0] - u, law.bounds[1] - u)
        if not law.matrix_free:
            A, B, C, D = m._step_jacobians(u)
            lam = self.damping_value(*m._products(u))
            return gauss_newton_step(A, B, C, D, e, lam, box, tol=law.tol)
        jvp, vjp = m._products(u)
        lam = self.damping_value(jvp, vjp)
        ny = m.n_outputs

        def mv(v):
            return jvp(v.reshape(N, nu).T).T.reshape(-1)

        def rmv(w):
            return vjp(w.reshape(N, ny).T).T.reshape(-1)

        b = e.T.reshape(-1)
        if box is None:
            J = spla.LinearOperator((N * ny, N * nu), matvec=mv, rmatvec=rmv, dtype=float)
            out = spla.lsqr(J, b, damp=np.sqrt(lam), atol=law.tol, btol=law.tol,
                            iter_lim=law.maxiter)
            d, its = out[0], int(out[2])
        else:
            s = np.sqrt(lam)

            def amv(v):
                return np.concatenate([mv(v), s * v])

            def armv(w):
                return rmv(w[: N * ny]) + s * w[N * ny:]

            A = spla.LinearOperator((N * ny + N * nu, N * nu), matvec=amv, rmatvec=armv,
                                    dtype=float)
            sol = sopt.lsq_linear(A, np.concatenate([b, np.zeros(N * nu)]),
                                  bounds=(box[0].T.reshape(-1), box[1].T.reshape(-1)),
                                  method="trf", lsq_solver="lsmr", tol=law.tol,
                                  lsmr_tol=law.tol, max_iter=law.maxiter)
            d, its = np.clip(sol.x, box[0].T.reshape(-1), box[1].T.reshape(-1)), int(sol.nit)
        return d.reshape(N, nu).T, its

    def update(self, u, e):
        start = time.perf_counter()
        d, its = self.direction(u, e)
        u_next = u + self.law.step * d
        if self.law.bounds is not None:  # also repairs an infeasible first input
            u_next = np.clip(u_next, *self.law.bounds)
        self.law._log.append(UpdateRecord(time.perf_counter() - start, its))
        return u_next

    def _nonlinear(self, *args):
        raise TypeError("NewtonILC is nonlinear: certify it at an operating input with "
                        "ilc.convergence(trial, law, operating_input=u)")

    affine = affine_frequency = apply_au = apply_be = _nonlinear
    apply_au_adjoint = apply_be_adjoint = diagonal_blocks = _nonlinear

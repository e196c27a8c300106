"""Optimisation-based nonlinear learning: a correction estimate, then a tracking NLP.

Each update runs two steps on the model trial map ``F̂`` (the scheme of
model-based ILC with nonlinear programming):

1. *Estimation*: a correction signal that makes the model reproduce the last
   trial.  ``correction="output"``: the output offset ``δy = y_k − F̂(u_k)``
   (the least-squares fit is exact); ``correction="input"``: an input offset
   ``δu = argmin ‖y_k − F̂(u_k + δu)‖² + ε ‖δu‖²`` (an NLP of its own).
2. *Control*: the next input

       u_{k+1} = argmin  w_e ‖y_d − ŷ(u)‖² + w_u ‖u‖² + w_Δ ‖u − u_k‖²
                 s.t.    lo ≤ u ≤ hi,  state and output bounds on the model's trajectory

   with ``ŷ(u) = F̂(u) + δy`` or ``F̂(u + δu)``.

Both are solved with IPOPT through CasADi :class:`casadi.Opti` in multiple
shooting (the model's states are variables, its step a mapped constraint: the
problem is sparse, O(N)), warm-started from the previous solution.  With the
output correction ``y_d − ŷ(u) = e_k − (F̂(u) − F̂(u_k))`` needs only the error;
the input correction needs the measured output, so the reference must be given.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ilc._validate import as_signal, bound_pair, real_scalar
from ilc.core.laws.base import Law
from ilc.nonlinear.newton import UpdateRecord, _Logged, check_model_shape
from ilc.nonlinear.trial import check_nonlinear_trial

__all__ = [
    "CORRECTIONS",
    "OptimalNonlinearILC",
]

#: The ``correction`` values of :class:`OptimalNonlinearILC`.
CORRECTIONS = ("output", "input")

_IPOPT = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
          "ipopt.tol": 1e-12, "ipopt.acceptable_tol": 1e-9, "ipopt.max_iter": 300}


class _TrackingNLP:
    """``min w_e ‖T − y(U + c)‖² + w_u ‖U‖² + w_Δ ‖U − U_prev‖²`` over the model's trial.

    The model's states ``x(1..N+r-1)`` are variables; ``x(t+1) = f(x(t), v(t), p(t))``
    is one mapped constraint; ``y`` is the output window.
    """

    def __init__(self, model, weights, input_bounds=None, state_bounds=None,
                 output_bounds=None):
        N, r = model.N, model.delay
        nx, nu = model.n_states, model.n_inputs
        step = model._step_fn  # (x, u, p) -> (x_next, y), also for subclasses
        opti = ca.Opti()
        U = opti.variable(nu, N)
        S = N + r - 1  # steps whose successor state reaches the window
        X = opti.variable(nx, S) if S else None
        T = opti.parameter(model.n_outputs, N)
        c = opti.parameter(nu, N)
        prev = opti.parameter(nu, N)
        P = np.hstack([model.parameters, np.repeat(model.parameters[:, -1:], r, axis=1)])
        V = ca.horzcat(U + c, ca.MX.zeros(nu, r)) if r else U + c
        states = ca.horzcat(ca.DM(model.x0), X) if S else ca.DM(model.x0)
        if S:
            xn, _ = step.map(S)(states[:, :S], V[:, :S], P[:, :S])
            opti.subject_to(xn == X)
        _, Y = step.map(N + r)(states, V, P)
        Y = Y[:, r:]
        we, wu, wd = weights
        cost = we * ca.sumsqr(T - Y)
        if wu:
            cost += wu * ca.sumsqr(U)
        if wd:
            cost += wd * ca.sumsqr(U - prev)
        opti.minimize(cost)
        if input_bounds is not None:
            self._box(opti, ca.vec(U), *input_bounds)
        if state_bounds is not None and S:
            lo, hi = state_bounds
            self._box(opti, ca.vec(X), lo[:, :S], hi[:, :S])
        if output_bounds is not None:
            lo, hi = output_bounds
            self._box(opti, ca.vec(Y), lo, hi)
        opti.solver("ipopt", dict(_IPOPT))
        self.opti, self.U, self.X, self.T, self.c, self.prev = opti, U, X, T, c, prev
        self._warm = None

    @staticmethod
    def _box(opti, z, lo, hi):
        lo, hi = lo.ravel(order="F"), hi.ravel(order="F")
        for bound, sign in ((lo, -1.0), (hi, 1.0)):
            idx = np.flatnonzero(np.isfinite(bound))
            if idx.size:
                opti.subject_to(sign * z[idx.tolist()] <= sign * bound[idx])

    def solve(self, target, offset, previous, initial):
        opti = self.opti
        opti.set_value(self.T, target)
        opti.set_value(self.c, offset)
        opti.set_value(self.prev, previous)
        if self._warm is None:
            opti.set_initial(self.U, initial)
        else:
            u, x, lam = self._warm
            opti.set_initial(self.U, u)
            if self.X is not None:
                opti.set_initial(self.X, x)
            opti.set_initial(opti.lam_g, lam)
        sol = opti.solve_limited()
        u = np.array(sol.value(self.U)).reshape(self.U.shape)
        x = None if self.X is None else sol.value(self.X)
        self._warm = (u, x, sol.value(opti.lam_g))
        stats = sol.stats()
        return u, int(stats.get("iter_count", 0)), bool(stats.get("success", False))


@dataclass(frozen=True, eq=False)
class OptimalNonlinearILC(_Logged, Law):
    """Correction estimate + constrained tracking NLP per trial (module docstring).

    Parameters
    ----------
    model_trial : NonlinearTrial
        The model of the trial map.
    correction : {"output", "input"}, default "output"
        How the model is made to reproduce the last trial.
    error_weight, input_weight, change_weight : float, default 1, 0, 0
        ``w_e``, ``w_u``, ``w_Δ`` of the tracking cost (non-negative, ``w_e > 0``).
    bounds : tuple (lo, hi), optional
        Box bounds on the input (scalars or ``(nu, N)``; ``None`` sides unbounded).
    state_bounds, output_bounds : tuple (lo, hi), optional
        Bounds on the model's states ``(nx, N)`` at samples ``1..N`` and on its
        outputs ``(ny, N)`` on the window (the model's prediction, without the
        output correction).
    reference : array_like, shape (ny, N), optional
        ``y_d``; required with ``correction="input"`` (to know the measured output).
    estimation_weight : float, default 1e-8
        ``ε`` of the input-correction estimate.

    Attributes
    ----------
    records : tuple of UpdateRecord
        Time (both NLPs) and IPOPT iterations of every update.

    Raises
    ------
    TypeError
        If ``model_trial`` is not a NonlinearTrial.
    ValueError
        On an unknown ``correction``, negative weights, ``error_weight = 0``, a missing
        ``reference`` with the input correction, or malformed bounds.

    Examples
    --------
    >>> import casadi as ca, numpy as np, ilc
    >>> x, u = ca.SX.sym("x"), ca.SX.sym("u")
    >>> model = ilc.NonlinearTrial(ca.Function("f", [x, u], [0.5 * x + u]), None, [0.0], 4, 0.1)
    >>> law = ilc.OptimalNonlinearILC(model, bounds=(-0.8, 0.8))
    >>> u1 = law.update(model, np.zeros(4), np.ones(4))
    >>> bool(np.all(np.abs(u1) <= 0.8 + 1e-8)), bool(np.isclose(u1[0], 0.8))
    (True, True)
    """

    model_trial: Any
    correction: str = "output"
    error_weight: float = 1.0
    input_weight: float = 0.0
    change_weight: float = 0.0
    bounds: Any = None
    state_bounds: Any = None
    output_bounds: Any = None
    reference: Any = None
    estimation_weight: float = 1e-8
    _log: list = field(default_factory=list, init=False, repr=False, compare=False)
    _nlp: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        m = check_nonlinear_trial(self.model_trial, "model_trial")
        if self.correction not in CORRECTIONS:
            raise ValueError(f"correction must be 'output' or 'input', got {self.correction!r}")
        for name in ("error_weight", "input_weight", "change_weight", "estimation_weight"):
            value = real_scalar(getattr(self, name), name)
            if value < 0:
                raise ValueError(f"{name} must be non-negative, got {value}")
            object.__setattr__(self, name, value)
        if self.error_weight == 0:
            raise ValueError("error_weight must be positive")
        for name, n in (("bounds", m.n_inputs), ("state_bounds", m.n_states),
                        ("output_bounds", m.n_outputs)):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, bound_pair(value, name, n, m.N))
        if self.reference is not None:
            object.__setattr__(self, "reference",
                               as_signal(self.reference, "reference", m.n_outputs, m.N)[0])
        elif self.correction == "input":
            raise ValueError("reference must be given with correction='input': the input "
                             "correction fits the model to the measured output y = y_d − e")

    def __repr__(self) -> str:
        return (f"OptimalNonlinearILC(correction={self.correction!r}, "
                f"weights=({self.error_weight:g}, {self.input_weight:g}, "
                f"{self.change_weight:g}), bounded={self.bounds is not None})")

    def _bind(self, G):
        check_model_shape(self.model_trial, G)
        return _OptimalBound(self)

    def _problem(self, key):
        nlp = self._nlp.get(key)
        if nlp is None:
            m = self.model_trial
            if key == "control":
                nlp = _TrackingNLP(m, (self.error_weight, self.input_weight, self.change_weight),
                                   self.bounds, self.state_bounds, self.output_bounds)
            else:
                nlp = _TrackingNLP(m, (1.0, self.estimation_weight, 0.0))
            self._nlp[key] = nlp
        return nlp


class _OptimalBound:
    input_identity = True
    causal = False

    def __init__(self, law):
        self.law = law

    def update(self, u, e):
        law, m = self.law, self.law.model_trial
        start = time.perf_counter()
        iterations = 0
        if law.correction == "output":
            target = m._evaluate(u)[0] + e  # y_d − δy = F̂(u_k) + e_k
            offset = np.zeros_like(u)
        else:
            measured = law.reference - e
            est = law._problem("estimate")
            offset, its, _ = est.solve(measured, u, np.zeros_like(u), np.zeros_like(u))
            iterations += its
            target = law.reference
        u_next, its, _ = law._problem("control").solve(target, offset, u, u)
        iterations += its
        if law.bounds is not None:  # IPOPT's interior iterate, to the box's round-off
            u_next = np.clip(u_next, *law.bounds)
        law._log.append(UpdateRecord(time.perf_counter() - start, iterations))
        return u_next

    def _nonlinear(self, *args):
        raise TypeError("OptimalNonlinearILC is nonlinear and has no affine form")

    affine = affine_frequency = apply_au = apply_be = _nonlinear
    apply_au_adjoint = apply_be_adjoint = diagonal_blocks = _nonlinear

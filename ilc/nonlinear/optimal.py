"""Optimisation-based nonlinear learning: a correction estimate, then a tracking NLP.

Each update runs two steps on the model trial map ``F̂`` (the scheme of
model-based ILC with nonlinear programming, as gILC, Volckaert et al. 2010):

1. *Estimation*: a correction signal that makes the model reproduce the last
   trial (:mod:`~ilc.nonlinear.correction`).  ``correction="input"`` (the
   default): an input offset ``δu = argmin ‖y_k − F̂(u_k + δu)‖² + ε ‖δu‖²`` (an
   NLP of its own), with the measured output ``y_k = y_d − e_k``;
   ``correction="output"``: the output offset ``δy = y_k − F̂(u_k)`` (exact, and
   it needs the error alone).
2. *Control*: the next input

       u_{k+1} = argmin  w_e ‖y_d − ŷ(u)‖² + w_u ‖u‖² + w_Δ ‖u − u_k‖²
                 s.t.    lo ≤ u ≤ hi,  state and output bounds on the model's trajectory

   with ``ŷ(u) = F̂(u + δu) + y_k − F̂(u_k + δu)`` (the second term vanishes when
   the fit is exact) or ``F̂(u) + δy``.

Both are solved with IPOPT through CasADi :class:`casadi.Opti` in multiple
shooting (the model's states are variables, its step a mapped constraint: the
problem is sparse, O(N)), warm-started from the previous solution.

The input correction works on unstable and open-loop trials, where the output
correction linearizes along a model trajectory that has left the measured one
(:mod:`~ilc.nonlinear.correction`); it needs the reference, which
:func:`ilc.simulate` and :class:`ilc.Learner` give the law.  Up to version 0.1.0 the default was
``"output"``: pass ``correction="output"`` for the results of those versions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ilc._validate import as_signal, bound_pair, choice, real_scalar
from ilc.core.laws.base import Law
from ilc.nonlinear.correction import CORRECTIONS, ReferenceWorkspace, TrackingNLP
from ilc.nonlinear.newton import UpdateRecord, check_model_shape
from ilc.nonlinear.trial import check_nonlinear_trial

__all__ = [
    "CORRECTIONS",
    "OptimalNonlinearILC",
]


@dataclass(frozen=True, eq=False)
class OptimalNonlinearILC(Law):
    """Correction estimate + constrained tracking NLP per trial (module docstring).

    Parameters
    ----------
    model_trial : NonlinearTrial
        The model of the trial map.
    correction : {"input", "output"}, default "input"
        How the model is made to reproduce the last trial
        (:mod:`~ilc.nonlinear.correction`).  The input correction converges on
        unstable and open-loop trials; the output correction needs only the
        error and learns alike where the model's trajectory under the plant's
        input stays near the plant's (stable or feedback-controlled trials).
    error_weight, input_weight, change_weight : float, default 1, 0, 0
        ``w_e``, ``w_u``, ``w_Δ`` of the tracking cost (non-negative, ``w_e > 0``).
    input_bounds : tuple (lo, hi), optional
        Box bounds on the input (scalars or ``(nu, N)``; ``None`` sides unbounded).
    state_bounds, output_bounds : tuple (lo, hi), optional
        Bounds on the model's states ``(nx, N)`` at samples ``1..N`` and on its
        outputs ``(ny, N)`` on the window (the model's prediction, without the
        output correction).
    reference : array_like, shape (ny, N), optional
        ``y_d``; the input correction takes it from the run
        (``law.start(G, reference=r)``: :func:`ilc.simulate`, :class:`ilc.Learner`,
        ``law.update(G, u, e, reference=r)``) when it is not given here.
    estimation_weight : float, default 1e-8
        ``ε`` of the input-correction estimate.

    Notes
    -----
    The two NLPs are built once per trial and shared by every run; the warm starts
    live in the run's workspace (:meth:`start`), whose log holds an
    :class:`~ilc.nonlinear.newton.UpdateRecord` per update (time of both NLPs,
    IPOPT iterations): :attr:`ilc.ILCResult.log` after :func:`ilc.simulate`.

    Raises
    ------
    TypeError
        If ``model_trial`` is not a NonlinearTrial.
    ValueError
        On an unknown ``correction``, negative weights, ``error_weight = 0``, or
        malformed bounds; at the first update, if the input correction has no
        reference.

    Examples
    --------
    >>> import casadi as ca, numpy as np, ilc
    >>> x, u = ca.SX.sym("x"), ca.SX.sym("u")
    >>> model = ilc.NonlinearTrial(ca.Function("f", [x, u], [0.5 * x + u]), None, [0.0], 4, 0.1)
    >>> law = ilc.OptimalNonlinearILC(model, input_bounds=(-0.8, 0.8))
    >>> u1 = law.update(model, np.zeros(4), np.ones(4), reference=np.ones(4))
    >>> bool(np.all(np.abs(u1) <= 0.8 + 1e-8)), bool(np.isclose(u1[0], 0.8))
    (True, True)

    Run by :func:`ilc.simulate`, the law gets the reference from it:

    >>> res = ilc.simulate(model, ilc.OptimalNonlinearILC(model), np.ones(4), trials=1)
    >>> bool(res.error_norms[1] < 1e-8)
    True
    """

    model_trial: Any
    correction: str = "input"
    error_weight: float = 1.0
    input_weight: float = 0.0
    change_weight: float = 0.0
    input_bounds: Any = None
    state_bounds: Any = None
    output_bounds: Any = None
    reference: Any = None
    estimation_weight: float = 1e-8

    #: The input correction reads the measured output as ``y_d − e``.
    needs_reference = True
    #: Nonlinear: :meth:`linearized` is its affine law at an operating input.
    affine = False
    certify_instead = ("OptimalNonlinearILC is nonlinear and has no affine form: certify it "
                       "at an operating input with ilc.convergence(trial, law, "
                       "operating_input=u)")

    def __post_init__(self):
        m = check_nonlinear_trial(self.model_trial, "model_trial")
        object.__setattr__(self, "correction", choice(self.correction, "correction",
                                                      CORRECTIONS))
        for name in ("error_weight", "input_weight", "change_weight", "estimation_weight"):
            value = real_scalar(getattr(self, name), name)
            if value < 0:
                raise ValueError(f"{name} must be non-negative, got {value}")
            object.__setattr__(self, name, value)
        if self.error_weight == 0:
            raise ValueError("error_weight must be positive")
        for name, n in (("input_bounds", m.n_inputs), ("state_bounds", m.n_states),
                        ("output_bounds", m.n_outputs)):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, bound_pair(value, name, n, m.N))
        if self.reference is not None:
            object.__setattr__(self, "reference",
                               as_signal(self.reference, "reference", m.n_outputs, m.N)[0])

    def __repr__(self) -> str:
        return (f"OptimalNonlinearILC(correction={self.correction!r}, "
                f"weights=({self.error_weight:g}, {self.input_weight:g}, "
                f"{self.change_weight:g}), bounded={self.input_bounds is not None})")

    def start(self, G, reference=None) -> _OptimalWorkspace:
        """A fresh workspace on the trial ``G``: one run, cold starts for both NLPs.

        Parameters
        ----------
        G : NonlinearTrial or trial map
            The trial the law is applied to (the model trial's shape).
        reference : array_like, shape (ny, N), optional
            ``y_d``: the input correction reads the measured output as ``y_d − e``.

        Returns
        -------
        Workspace
            It holds the NLPs' warm starts; its
            :attr:`~ilc.core.laws.base.Workspace.log` an
            :class:`~ilc.nonlinear.newton.UpdateRecord` per update.

        Raises
        ------
        DimensionError
            If the model trial's shape differs from ``G``'s, or ``reference`` is
            not shaped ``(ny, N)``.
        ValueError
            If ``reference`` differs from the law's own ``reference``.
        """
        return _OptimalWorkspace(self, G, reference)

    def _bind(self, G):
        check_model_shape(self.model_trial, G)
        return _OptimalShared(self)

    def linearized(self, trial, u):
        """The law linearized at the operating input ``u``:
        ``u⁺ = u + (w_e ĴᵀĴ + w_Δ I)⁻¹ w_e Ĵᵀ e``.

        Exact to first order at a fixed point with zero error, where no bound is
        active: the tracking NLP's solution moves with the error through its
        optimality condition, the model's curvature times the (zero) error drops
        out, and with the input correction the offset's own change cancels.
        ``Ĵ`` is the model's Jacobian at the corrected input ``u + δu`` that
        reproduces the plant's output at ``u`` (input correction) or at ``u``.
        :func:`ilc.convergence` uses it for the local rate.

        Parameters
        ----------
        trial : NonlinearTrial or trial map
            The plant (gives the shapes, and with the input correction the output at ``u``).
        u : array_like, shape (nu, N)
            The operating input.

        Returns
        -------
        Law
            An affine law with ``A_u = I`` and a dense ``B_e``.

        Raises
        ------
        ValueError
            If ``input_weight > 0``: its fixed points keep an error, and the law's
            linearization there needs the model's second derivatives.
        """
        from ilc.nonlinear.linearized import AffineLaw

        if self.input_weight > 0:
            raise ValueError("input_weight: the law with input_weight > 0 has fixed points "
                             "with an error; it is linearized only with input_weight = 0")
        m = self.model_trial
        check_model_shape(m, trial)
        u2 = as_signal(u, "u", m.n_inputs, m.N)[0]
        v = u2
        if self.correction == "input":
            y = as_signal(trial(u2), "the trial's output", m.n_outputs, m.N)[0]
            v = u2 + self.bind(trial).problem("estimate").solve(
                y, u2, np.zeros_like(u2), np.zeros_like(u2))[0]
        J = m.jacobian(v)
        H = self.error_weight * (J.T @ J) + self.change_weight * np.eye(J.shape[1])
        Be = self.error_weight * np.linalg.solve(H, J.T)
        return AffineLaw(np.eye(J.shape[1]), Be)



class _OptimalShared:
    """The two NLPs of :class:`OptimalNonlinearILC` (built on first use), shared by every run.

    :meth:`TrackingNLP.solve <ilc.nonlinear.correction.TrackingNLP.solve>` sets
    every parameter and initial value, so a shared problem carries nothing from
    one run to another.
    """

    def __init__(self, law):
        self.law = law
        self._nlp: dict[str, TrackingNLP] = {}

    def problem(self, key: str) -> TrackingNLP:
        """The tracking NLP (``"control"``) or the input-correction estimate (``"estimate"``)."""
        nlp = self._nlp.get(key)
        if nlp is None:
            law = self.law
            m = law.model_trial
            if key == "control":
                nlp = TrackingNLP(m, (law.error_weight, law.input_weight, law.change_weight),
                                  law.input_bounds, law.state_bounds, law.output_bounds)
            else:
                nlp = TrackingNLP(m, (1.0, law.estimation_weight, 0.0))
            self._nlp[key] = nlp
        return nlp


class _OptimalWorkspace(ReferenceWorkspace):
    """One run of :class:`OptimalNonlinearILC`: the NLPs' warm starts and the log."""

    def __init__(self, law, G, reference=None):
        super().__init__(law, G, reference)
        self._shared = law.bind(G)
        self._warm = {"estimate": None, "control": None}
        self._offset = None

    def compute_input(self, u, e):
        law, m = self._law, self._law.model_trial
        start = time.perf_counter()
        iterations = 0
        if law.correction == "output":
            target = m._evaluate(u)[0] + e  # y_d − δy = F̂(u_k) + e_k
            offset = np.zeros_like(u)
        else:
            measured = self.measured(e)
            first = np.zeros_like(u) if self._offset is None else self._offset
            offset, its, _, self._warm["estimate"] = self._shared.problem("estimate").solve(
                measured, u, np.zeros_like(u), first, self._warm["estimate"])
            self._offset = offset
            iterations += its
            # what the input offset leaves unexplained stays as an output offset, so that
            # the corrected model reproduces the last trial exactly
            target = m._evaluate(u + offset)[0] + e
        u_next, its, _, self._warm["control"] = self._shared.problem("control").solve(
            target, offset, u, u, self._warm["control"])
        iterations += its
        if law.input_bounds is not None:  # IPOPT's interior iterate, to the box's round-off
            u_next = np.clip(u_next, *law.input_bounds)
        self._log.append(UpdateRecord(time.perf_counter() - start, iterations))
        return u_next

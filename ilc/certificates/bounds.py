"""Convergence and stability certificates of learning laws.

For a law ``u_{k+1} = A_u u_k + B_e e_k`` on the plant ``y = G u + d`` the input
obeys ``u_{k+1} = T u_k + B_e (y_d − d)`` with ``T = A_u − B_e G``
(``T = Q (I − L G)`` for :class:`~ilc.UpdateLaw`).  :func:`convergence` reports

* ``spectral_radius`` ``ρ(T)``: asymptotic stability iff ``ρ < 1``;
* ``monotone_bound`` ``‖T‖₂``: the input error contracts every trial if ``< 1``;
* ``error_monotone_bound``: the 2-norm of the error iteration
  ``e_{k+1} − e_∞ = E (e_k − e_∞)``, ``E = G T G⁻¹`` (``E = I − G B_e`` when
  ``A_u = I``); if ``< 1`` the measured error norms ``‖e_k − e_∞‖`` never rise.
  For SISO LTI laws built of Toeplitz operators ``E`` and ``T`` commute with
  ``G`` and both bounds coincide;
* ``frequency_bound`` ``sup_ω σ_max(T(e^{jω}))`` from python-control frequency
  responses (the ``N → ∞`` condition; ``None`` when a part is not LTI);
* ``transient_growth`` ``max_k ‖E^k‖₂``: the largest factor by which the error can
  grow before it decays (Bristow, Tharayil & Alleyne 2006); ``max_k ‖T^k‖₂``, the
  input's, when ``E`` is not available (``transient_of`` says which);
* ``converged_error`` ``e_∞ = [I − G (I − T)⁻¹ B_e] (y_d − d)``;
* ``verdict``: ``"monotone"``, ``"asymptotic with transient growth"``,
  ``"marginal: bounded, converges to a non-zero error"``, ``"divergent"`` or
  ``"not certified"``; ``monotone_in`` says which quantity converges monotonically
  (``"error"`` or ``"input"``), ``statement`` the verdict in words, with the
  converged error's norm (or a bound of it).

**Tolerances.**  Every comparison with 1 has an explicit tolerance derived from
the conditioning of the computation (:func:`certificate_tolerances`; the values
are in ``report.tolerances``).  Forming ``T = A_u − B_e G`` in floating point
perturbs it by about ``δ = TOL_FACTOR · ε · √n · (‖A_u‖ + ‖B_e‖ ‖G‖)`` (``n`` the
lifted dimension, ``ε`` the machine epsilon, the norms by 10 Lanczos steps), so

* ``ρ`` is known to ``tol_ρ = κ δ + ARNOLDI_TOL``, ``κ`` the condition number of
  its eigenvalue (from the left and right eigenvectors); for a causal
  iteration, whose ``ρ`` comes from its diagonal blocks (on both paths),
  ``tol_ρ = κ · TOL_FACTOR · ε · nu · max (‖A_u,ii‖ + ‖B_e,ii‖ ‖h_r‖)``; for a
  symmetric ``T`` (``ρ = ‖T‖₂``) ``max(δ, NORM_VERDICT_TOL)`` plus the accuracy of
  its Lanczos estimate on the iterative path; when Arnoldi does not converge,
  ``ρ`` is unknown (``tol_ρ = ∞``): the power iteration's growth rate over
  trials 200–400 is reported, but a transient of a non-normal iteration can
  dominate it for as many trials as the lifted dimension, so only the norms
  certify ("not certified", never "divergent", when they do not);
* ``‖E‖`` is known to ``tol_E = NORM_VERDICT_TOL + TOL_FACTOR · ε · √n · (1 + ‖G‖ ‖B_e‖)``
  when ``A_u = I``, and with the extra factor ``cond(G)`` for ``E = G T G⁻¹``
  (which applies ``G⁻¹``; ``E`` is not formed when that tolerance exceeds
  :data:`E_TOL_MAX`).

With ``ρ̄ = min(ρ + tol_ρ, ‖T‖₂ + tol, ‖E‖₂ + tol_E)`` (an upper bound of ``ρ``
however ill-conditioned its eigenvalue) a bound that decides, decides:

* ``ρ̄ < 1``: :data:`MONOTONE` in the error if ``‖E‖ < 1 − tol_E``; :data:`MONOTONE`
  in the input if ``E`` could not be formed and ``‖T‖ < 1 − tol`` (``‖T‖ < 1`` makes
  ``u ↦ T u + B_e (y_d − d)`` a contraction: ``u_k`` converges monotonically to the
  unique ``u_∞``, so the error converges to ``e_∞ = y_d − d − G u_∞`` with
  ``‖e_k − e_∞‖ ≤ ‖G‖ ‖T‖^k ‖u_0 − u_∞‖``; that ``E`` is missing does not hide it);
  otherwise :data:`ASYMPTOTIC` (``monotone_in = "input"`` when ``‖T‖ < 1`` but ``E``
  is expansive: the input contracts while the error may grow first);
* else :data:`DIVERGENT` if ``ρ > 1 + tol_ρ``;
* else a **power certificate**: ``ρ ≤ ‖T^K‖^{1/K}``, so a power ``K = 2, 4, …``
  (at most :data:`POWER_CERTIFICATE_MAX`, whatever ``max_power``) with
  ``‖T^K‖₂ + tol_K < 1`` proves :data:`ASYMPTOTIC` — the certificate of a strongly
  non-normal iteration (a zero-phase Q on a lightly damped plant) whose
  eigenvalues are lost to round-off but whose powers decay.  ``T^K`` is formed by
  repeated squaring (dense) or applied as ``K`` products (iterative, at most
  :data:`POWER_LANCZOS_STEPS` Lanczos steps), its norm the Lanczos estimate raised
  by its accuracy on both paths; ``tol_K = δ' Σ_{j<K} m_j m_{K−1−j}``, the
  first-order effect of the round-off of ``T`` and of every product
  (``δ' = δ + TOL_FACTOR ε √n ‖T‖``, ``m_j ≥ ‖T^j‖`` from the computed powers),
  as ``κ δ`` is for the eigenvalue;
* else :data:`MARGINAL` if ``|ρ − 1| ≤ tol_ρ`` and ``‖E‖ ≤ 1 + tol_E`` (the error is
  bounded and non-increasing but need not converge to zero: the regularised
  inverse of a long non-minimum-phase trial, say); :data:`NOT_CERTIFIED`
  otherwise (``tol_ρ ≥ 0.5`` or ``∞``: the eigenvalue is lost to round-off; ``E``
  expansive or missing), the reason in ``report.reason``.

The transient growth is never NaN: a number (1 for a monotone verdict — for the
input, whose powers ``‖T^k‖ ≤ 1``, when the error's norm is unknown), ``inf`` when
divergent, or ``None`` when not certified (``report.transient_reason``).  When it
is the input's, ``report.error_growth_bound = κ(G) · growth`` bounds the error's.
It is exact on the dense path (a proven maximum) and a lower estimate on the
iterative path (``transient_exact = False``, which the reason, the statement and
the printed report say).  Both paths use the same norms for the tolerances, so
the verdict does not depend on the path or on round-off (BLAS threads).

Two paths compute them (``method=`` of :func:`convergence`):

* ``"dense"``: from the dense lifted matrices, the reference, O(N³); exact
  spectral radius for block lower-triangular iterations, SVD norms, powers of
  ``E`` for the transient growth (proven maximum, see :func:`transient_growth`);
* ``"iterative"``: matrix-free, O(N) per operator product, for long trials
  (:mod:`ilc.certificates.matrix_free`): diagonal blocks or Arnoldi for ``ρ``, Lanczos for the
  norms (tolerance :data:`~ilc.certificates.matrix_free.NORM_RTOL`), a lower estimate of the
  transient growth (``transient_exact = False``), GMRES for ``e_∞``;
* ``"auto"`` (default): the cheaper by :func:`estimated_cost` (flops, and the
  memory of the dense matrices, at most :data:`DENSE_MEMORY_MAX`); dense whenever
  it costs at most :data:`DENSE_FLOPS_FLOOR` (about a second), never beyond a
  lifted dimension of :data:`~ilc.core.lifted.DENSE_AUTO_MAX`.

A certificate that runs longer than :data:`PROGRESS_AFTER` seconds shows a
:mod:`tqdm` progress bar on a terminal (none when stderr is not a TTY).

The frequency bound is the same on both paths (python-control frequency
responses, independent of ``N``).
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from ilc._results import Result, geometric_bounds
from ilc._typing import ArrayLike, Axes
from ilc._validate import (
    DimensionError,
    IllConditionedWarning,
    as_array,
    as_signal,
    choice,
    count,
    freeze_fields,
    user_stacklevel,
)
from ilc.certificates import matrix_free
from ilc.certificates.frequency import frequency_bound
from ilc.core.laws.base import Law, check_law, iteration_operator
from ilc.core.lifted import DENSE_AUTO_MAX, Lifted, LiftedSystem
from ilc.core.operators.model import condition_estimate
from ilc.core.signals import restore_shape
from ilc.core.trial import LinearizableTrial, Trial, as_linear_operator, check_lifted

__all__ = [
    "ASYMPTOTIC",
    "CONVERGENCE_METHODS",
    "DENSE_FLOPS_FLOOR",
    "DENSE_MEMORY_MAX",
    "DIVERGENT",
    "E_TOL_MAX",
    "MARGINAL",
    "MONOTONE",
    "NORM_VERDICT_TOL",
    "NOT_CERTIFIED",
    "POWER_CERTIFICATE_MAX",
    "POWER_LANCZOS_STEPS",
    "PROGRESS_AFTER",
    "RHO_WARN",
    "TOL_FACTOR",
    "VERDICTS",
    "ConvergenceReport",
    "certificate_tolerances",
    "convergence",
    "estimated_cost",
    "spectral_radius",
    "transient_growth",
]

#: The ``method`` values of :func:`convergence`.
CONVERGENCE_METHODS = ("auto", "dense", "iterative")


MONOTONE = "monotone"


ASYMPTOTIC = "asymptotic with transient growth"


DIVERGENT = "divergent"


MARGINAL = "marginal: bounded, converges to a non-zero error"


NOT_CERTIFIED = "not certified"


#: Every verdict of :func:`convergence`.
VERDICTS = (MONOTONE, ASYMPTOTIC, MARGINAL, DIVERGENT, NOT_CERTIFIED)


#: Safety factor of the round-off tolerances over ``ε n ‖·‖`` (see the module notes).
TOL_FACTOR = 10.0


#: Relative tolerance of a 2-norm in a verdict, on both paths.  The iterative path adds
#: the accuracy of its Lanczos estimates
#: (:attr:`~ilc.certificates.matrix_free.NormEstimate.accuracy`; the tolerances
#: ``"lanczos_T"`` and ``"lanczos_E"`` of the report).
NORM_VERDICT_TOL = 1e-7


#: Largest tolerance of ``‖E‖`` for which ``E = G T G⁻¹`` is still formed.
E_TOL_MAX = 1e-3


#: Tolerance of ``ρ`` above which an :class:`~ilc._validate.IllConditionedWarning`
#: says that the spectral radius is ill-conditioned (paths may then disagree).
RHO_WARN = 1e-6


#: With ``method="auto"`` the dense path is used whenever it costs at most this many flops.
DENSE_FLOPS_FLOOR = 2e9


#: With ``method="auto"`` the dense path is used only while its matrices fit in this (bytes).
DENSE_MEMORY_MAX = 2 * 1024**3




#: Seconds after which a running certificate shows a progress bar (on a terminal).
PROGRESS_AFTER = 2.0


#: Largest power ``K`` of the iteration tried by the power certificate of :func:`convergence`
#: (``K = 2, 4, …, 64``: at most about 15 000 operator products on the iterative path).
POWER_CERTIFICATE_MAX = 64


#: Most Lanczos steps of a norm of a power ``T^K`` in the matrix-free power certificate.
POWER_LANCZOS_STEPS = 60


@dataclass(frozen=True, repr=False)
class ConvergenceReport(Result):
    """Convergence certificate of a learning law on a lifted plant.

    A :class:`~ilc._results.Result`: its performance sequence is
    :attr:`error_bounds`, the certified factor per trial; ``first_below(1e-3)`` is
    the number of trials after which the certificate guarantees a thousandfold
    reduction; ``plot()`` draws that bound per trial.  :attr:`statement` says the
    verdict in words: which quantity converges monotonically, how much it may grow
    first, and what the converged error is.

    Attributes
    ----------
    spectral_radius : float
        ``ρ(T)``; the learning iteration is asymptotically stable iff ``ρ < 1``.
    monotone_bound : float
        ``‖T‖₂``: the input error ``u_∞ − u_k`` shrinks every trial if ``< 1``.
    error_monotone_bound : float or None
        ``‖E‖₂`` of the error iteration; the errors ``e_k − e_∞`` shrink in norm every
        trial if ``< 1``.  For a plant with more outputs than inputs it is the norm
        on ``range(G)``, where ``e_k − e_∞ = G (u_∞ − u_k)`` always lies (dense path;
        ``None`` when ``A_u ≠ I`` and ``G`` is wide; on the
        iterative path also when ``A_u ≠ I`` and ``G`` has no stable causal
        inverse — non-minimum phase or singular ``h_r`` — since ``E = G T G⁻¹``
        needs ``G⁻¹``; and on both paths when ``G`` is too ill-conditioned for
        ``G⁻¹``; the verdict then uses ``monotone_bound``).
    frequency_bound : float or None
        ``sup_ω σ_max(T(e^{jω}))``; ``None`` when the plant or an operator is not LTI.
    transient_growth : float or None
        ``max_{k ≥ 0} ‖X^k‖₂`` for the quantity :attr:`transient_of` names: the
        error (``X = E``) when ``E`` is known, else the input (``X = T``;
        :attr:`error_growth_bound` then bounds the error's growth); 1 for a
        monotone law, ``inf`` for a divergent one, ``None`` when not certified
        (:attr:`transient_reason` says why).
    transient_peak : int
        The trial ``k`` at which that maximum occurs.
    transient_exact : bool
        False if the search for the maximum stopped at ``max_power`` trials before
        it was proven, or on the iterative path, whose value is a lower estimate
        attained by actual vectors (see :mod:`ilc.certificates.matrix_free`); then
        ``transient_growth`` is a lower bound, and :attr:`reason`, :attr:`statement`
        and the printed report say so.
    converged_error : numpy.ndarray or None
        ``e_∞`` for the reference given (``None`` without a reference, when
        divergent, or on the iterative path when GMRES does not converge;
        :attr:`converged_error_bound` then bounds its norm when ``‖T‖₂ < 1``).
    verdict : str
        :data:`MONOTONE` (a norm contracts every trial: the error's,
        ``‖E‖ < 1``, or — when ``E`` cannot be formed — the input's, ``‖T‖ < 1``;
        :attr:`monotone_in` says which), :data:`ASYMPTOTIC` (``ρ < 1``: the error
        converges but may grow first, by up to ``transient_growth``),
        :data:`MARGINAL` (``ρ = 1`` and a non-expansive error iteration: bounded,
        non-increasing errors that need not reach zero), :data:`DIVERGENT`
        (``ρ > 1``: the error does not converge for every initial input) or
        :data:`NOT_CERTIFIED` (a quantity the verdict needs could not be
        computed, see :attr:`reason`); each comparison with 1 under the
        tolerances of :attr:`tolerances`.
    method : str
        ``"dense"`` or ``"iterative"``: how the numbers were computed.
    """

    spectral_radius: float
    monotone_bound: float
    error_monotone_bound: float | None
    frequency_bound: float | None
    transient_growth: float | None
    transient_peak: int
    transient_exact: bool
    converged_error: np.ndarray | None
    verdict: str
    _details: dict = field(default_factory=dict, repr=False, compare=False)

    performance_name = "error_bounds"
    count_in_repr = False

    @property
    def error_bounds(self) -> np.ndarray:
        """Certified factor ``‖x_k − x_∞‖ / ‖x_0 − x_∞‖`` for trials ``k = 0 .. 100``.

        ``x`` is the error (the input when :attr:`error_monotone_bound` is ``None``):
        the powers of that bound, capped by :attr:`transient_growth` where it is
        proven.  Below 1 from trial 1 on when the verdict is monotone.
        """
        rate = self.monotone_bound if self.error_monotone_bound is None \
            else self.error_monotone_bound
        growth = self.transient_growth
        cap = growth if self.transient_exact and growth is not None else np.inf
        return geometric_bounds(rate, cap)

    def _headline(self) -> str:
        if self.verdict == MONOTONE and self.monotone_in == "input":
            return f"{self.verdict} in the input"
        if self.verdict == ASYMPTOTIC and not self.transient_exact \
                and self.transient_growth is not None:
            return f"{self.verdict} (≥ {self.transient_growth:.3g}, a lower estimate)"
        return self.verdict

    def _numbers(self) -> dict:
        return {**self.as_dict(), "method": self.method}

    def plot(self, ax: Axes | None = None, **kwargs: Any) -> Axes:
        """The certified factor per trial (:attr:`error_bounds`, log scale).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ilc._plotting import legend_if_labelled, plot_sequence, reference_line

        ax = plot_sequence(self.error_bounds, ax, ylabel="certified bound on ‖e_k‖ / ‖e_0‖",
                           label=kwargs.pop("label", "certified bound"), **kwargs)
        reference_line(ax, 1.0, "first trial's error")
        ax.set_title(self._headline(), fontsize="medium")
        legend_if_labelled(ax)
        return ax

    def __post_init__(self):
        freeze_fields(self)

    @property
    def method(self) -> str:
        """``"dense"`` or ``"iterative"``: the path that computed the report."""
        return self._details.get("method", "dense")

    @property
    def tolerances(self) -> dict:
        """``{"spectral_radius": tol_ρ, "error_bound": tol_E, ...}``: the tolerances of
        the verdict's comparisons with 1 and what they were derived from."""
        return dict(self._details.get("tolerances", {}))

    @property
    def reason(self) -> str:
        """Why the verdict is what it is when it is not a plain comparison (else ``""``)."""
        return self._details.get("reason", "")

    @property
    def monotone_in(self) -> str | None:
        """Which quantity's distance to its limit shrinks every trial.

        ``"error"``: ``‖e_k − e_∞‖`` (``‖E‖₂ < 1``); ``"input"``: ``‖u_k − u_∞‖``
        (``‖T‖₂ < 1``) while the error's norm is not certified to shrink (``E``
        could not be formed, or it is expansive and the verdict is
        :data:`ASYMPTOTIC`); ``None``: neither.  With ``"input"`` the error still
        converges to ``e_∞ = y_d − d − G u_∞``, and
        ``‖e_k − e_∞‖ ≤ ‖G‖₂ ‖T‖₂^k ‖u_0 − u_∞‖``.
        """
        return self._details.get("monotone_in")

    @property
    def q_norm(self) -> float | None:
        """``‖A_u‖₂``: the lifted 2-norm of the Q filter of an :class:`~ilc.UpdateLaw`
        (of the input map of any law), on this trial; ``None`` when ``A_u = I``.

        Above 1 the filter itself can amplify the input on a finite trial (the
        edges of a forward–backward filter with ``edges="odd"``, for example).
        """
        return self._details.get("q_norm")

    @property
    def power_certificate(self) -> dict | None:
        """``{"K", "norm", "tolerance", "bound"}`` when a power of the iteration certified
        convergence (``ρ ≤ (‖T^K‖₂ + tol)^(1/K) = bound < 1``, see the module notes):
        the certificate of an iteration whose eigenvalues are lost to round-off;
        ``None`` otherwise."""
        cert = self._details.get("power_certificate")
        return None if cert is None else dict(cert)

    @property
    def transient_of(self) -> str | None:
        """``"error"`` or ``"input"``: the quantity whose growth :attr:`transient_growth`
        is (``None`` when it is not computed)."""
        return self._details.get("transient_of")

    @property
    def transient_reason(self) -> str:
        """Why :attr:`transient_growth` is ``None`` (``""`` when it is a number)."""
        return self._details.get("transient_reason", "")

    @property
    def error_growth_bound(self) -> float | None:
        """When :attr:`transient_growth` is the input's: ``κ(G) · transient_growth``
        with ``κ(G) = ‖G‖₂ ‖G⁻¹‖₂``, which bounds ``‖e_k − e_∞‖ / ‖e_0 − e_∞‖``
        (``e_k − e_∞ = G T^k G⁻¹ (e_0 − e_∞)``); ``None`` otherwise or for a non-square
        plant.  ``κ(G)`` is :func:`~ilc.core.operators.model.condition_estimate`
        (power iterations, a few per cent), so the bound is as accurate."""
        return self._details.get("error_growth_bound")

    @property
    def converged_error_reason(self) -> str:
        """Why :attr:`converged_error` is ``None`` (``""`` when it is not)."""
        return self._details.get("converged_error_reason", "")

    @property
    def converged_error_norm(self) -> float | None:
        """2-norm of :attr:`converged_error` (``None`` if it is ``None``)."""
        e = self.converged_error
        return None if e is None else float(np.linalg.norm(e))

    @property
    def converged_error_bound(self) -> float | None:
        """An upper bound of ``‖e_∞‖`` when :attr:`converged_error` could not be computed
        but ``‖T‖₂ < 1``: ``‖y_d − d‖ + ‖G‖₂ ‖B_e (y_d − d)‖ / (1 − ‖T‖₂)``; else ``None``."""
        return self._details.get("converged_error_bound")

    @property
    def statement(self) -> str:
        """The verdict in words: which quantity converges monotonically (or how much it
        may grow first, saying when that is a lower estimate) and what the converged
        error is (its norm, or a bound of it)."""
        v, g = self.verdict, self.transient_growth
        if v == MONOTONE and self.monotone_in == "error":
            text = (f"monotone in the error: ‖e_k − e_∞‖ shrinks every trial by the factor "
                    f"‖E‖₂ = {self.error_monotone_bound:.4g}")
        elif v == MONOTONE:
            text = (f"monotone in the input: ‖u_k − u_∞‖ shrinks every trial by the factor "
                    f"‖T‖₂ = {self.monotone_bound:.4g}, so the error converges to e_∞; "
                    "its own norm is not certified to shrink every trial")
            if self.error_growth_bound is not None:
                text += (f" (‖e_k − e_∞‖ ≤ κ(G) ‖T‖₂^k ‖e_0 − e_∞‖, κ(G) = "
                         f"{self.error_growth_bound:.3g})")
        elif v == ASYMPTOTIC:
            what = self.transient_of or "error"
            exact = "" if self.transient_exact else ", a lower estimate"
            text = (f"asymptotic: ρ = {self.spectral_radius:.4g}; the {what} converges but "
                    f"may first grow by a factor {g:.4g} (at trial {self.transient_peak}"
                    f"{exact})")
            if self.monotone_in == "input":
                text += (f"; the input converges monotonically (‖T‖₂ = "
                         f"{self.monotone_bound:.4g})")
            if what == "input" and self.error_growth_bound is not None:
                text += f"; the error grows by at most {self.error_growth_bound:.3g} (κ(G) bound)"
        else:
            text = v + (f": {self.reason}" if self.reason else "")
        if v in (MONOTONE, ASYMPTOTIC, MARGINAL):
            if self.converged_error_norm is not None:
                text += f"; ‖e_∞‖ = {self.converged_error_norm:.3g}"
            elif self.converged_error_bound is not None:
                text += f"; ‖e_∞‖ ≤ {self.converged_error_bound:.3g} (not computed: a bound)"
        return text

    def as_dict(self) -> dict:
        """The scalar entries as a dict (for tables)."""
        return {
            "spectral_radius": self.spectral_radius,
            "monotone_bound": self.monotone_bound,
            "error_monotone_bound": self.error_monotone_bound,
            "q_norm": self.q_norm,
            "frequency_bound": self.frequency_bound,
            "transient_growth": self.transient_growth,
            "transient_peak": self.transient_peak,
            "transient_of": self.transient_of,
            "converged_error_norm": self.converged_error_norm,
            "verdict": self.verdict,
            "monotone_in": self.monotone_in,
        }

    def __str__(self) -> str:
        def f(v):
            return "n/a" if v is None else f"{v:.4g}"

        g = self.transient_growth
        if g is None:
            growth = f"n/a ({self.transient_reason})"
        else:
            growth = (f"{'' if self.transient_exact else '≥ '}{g:.4g} ({self.transient_of}) "
                      f"at trial {self.transient_peak}"
                      + ("" if self.transient_exact else " (a lower estimate)"))
        lines = [
            f"verdict: {self._headline()}",
            f"  {self.statement}",
            f"  spectral radius        {f(self.spectral_radius)}",
            f"  monotone bound (input) {f(self.monotone_bound)}",
            f"  monotone bound (error) {f(self.error_monotone_bound)}",
        ]
        if self.q_norm is not None:
            lines.append(f"  Q filter norm ‖Q‖₂     {f(self.q_norm)}")
        lines += [f"  frequency bound        {f(self.frequency_bound)}",
                  f"  transient growth       {growth}"]
        return "\n".join(lines)


def spectral_radius(T: np.ndarray, block: int = 1) -> float:
    """Spectral radius of a square matrix, exact for block lower-triangular ones.

    A causal learning iteration is block lower triangular; its eigenvalues are
    those of its diagonal blocks.  Computing them from the blocks avoids the
    large errors that a general eigenvalue solver makes on such strongly
    non-normal matrices.  For other (non-causal) iterations
    :func:`numpy.linalg.eigvals` is used; when they are strongly non-normal
    their eigenvalues are ill-conditioned and the result only locates the
    ε-pseudospectrum (the matrix-free Arnoldi of :mod:`ilc.certificates.matrix_free` likewise).

    Parameters
    ----------
    T : array_like
        Square matrix ``(N*block, N*block)``.
    block : int, default 1
        Block size (the number of inputs ``nu`` for a lifted iteration).
    """
    T = as_array(T, "T", ndim=2)
    n = T.shape[0]
    if T.shape != (n, n) or n % block:
        raise DimensionError(f"T must be square with a multiple of {block} rows, got {T.shape}")
    N = n // block
    Tb = T.reshape(N, block, N, block)
    iu = np.triu_indices(N, 1)
    if N == 1 or not np.any(Tb[iu[0], :, iu[1], :]):
        diag = Tb[np.arange(N), :, np.arange(N), :]
        if block == 1:
            return float(np.max(np.abs(diag)))
        return float(np.max(np.abs(np.linalg.eigvals(diag))))
    return float(np.max(np.abs(np.linalg.eigvals(T))))


def transient_growth(E: np.ndarray, max_power: int = 2000, *, block: int = 1,
                     progress=None) -> tuple[float, int, bool]:
    """``max_{k ≥ 0} ‖E^k‖₂``, the trial where it occurs, and whether it is proven.

    Powers are formed one by one.  Once some ``‖E^K‖₂ ≤ 1``, every later power
    satisfies ``‖E^{qK+m}‖ ≤ ‖E^K‖^q ‖E^m‖ ≤ max_{m<K} ‖E^m‖``, so the maximum
    over the first ``K`` powers is the maximum over all of them.  If no such
    ``K ≤ max_power`` is found, the maximum so far is returned as a lower bound
    (``proven = False``).

    Each power is kept normalised (its scale is tracked separately, so growth
    past 1e300 does not overflow; it is then reported as ``inf``), and its 2-norm
    is found by power iteration warm-started from the previous power's top
    singular vector.  A block lower-triangular block-Toeplitz ``E`` (a causal LTI
    iteration with ``Q = I``) is handled through its first block column with
    direct convolutions, O(N²) per power instead of O(N³).

    Parameters
    ----------
    E : array_like
        Square iteration matrix.
    max_power : int, default 2000
        Most powers examined.
    block : int, default 1
        Block size of ``E`` (signals per sample).
    progress : callable, optional
        Called with no arguments after each power.

    Returns
    -------
    growth : float
    peak : int
    proven : bool
    """
    E = as_array(E, "E", ndim=2)
    n = E.shape[0]
    if E.shape != (n, n) or n % block:
        raise DimensionError(f"E must be square with a multiple of {block} rows, got {E.shape}")
    ops = _ToeplitzPowers(E, block) if _is_block_toeplitz(E, block) else _DensePowers(E)
    best_log, peak = 0.0, 0
    log_scale = 0.0
    v = np.random.default_rng(0).standard_normal(n)
    for k in range(1, max_power + 1):
        ops.step()
        if progress is not None:
            progress()
        sigma, v = _power_norm(ops.matvec, ops.rmatvec, v)
        if not np.isfinite(sigma) or sigma == 0.0:
            if sigma == 0.0:  # nilpotent: every later power vanishes
                return float(np.exp(best_log)), peak, True
            return np.inf, k, False
        log_scale += np.log(sigma) + ops.normalise(sigma)
        if log_scale > best_log:
            best_log, peak = log_scale, k
        if log_scale <= 0.0:
            break
    else:
        return _exp(best_log), peak, False
    return _exp(best_log), peak, True


def _exp(x: float) -> float:
    return float(np.exp(x)) if x < 700 else np.inf


def _power_norm(matvec, rmatvec, v, tol: float = 1e-10, maxiter: int = 500):
    """Largest singular value by power iteration on ``AᵀA``, warm-started at ``v``."""
    v = v / np.linalg.norm(v)
    sigma = 0.0
    for _ in range(maxiter):
        w = matvec(v)
        s = np.linalg.norm(w)
        if s == 0.0:
            return 0.0, v
        z = rmatvec(w / s)
        zn = np.linalg.norm(z)
        v = z / zn
        if abs(zn - sigma) <= tol * zn:
            return float(zn), v
        sigma = float(zn)
    return float(sigma), v


def _is_block_toeplitz(E, b) -> bool:
    N = E.shape[0] // b
    if N < 2:
        return False
    Eb = E.reshape(N, b, N, b)
    iu = np.triu_indices(N, 1)
    if np.any(Eb[iu[0], :, iu[1], :]):
        return False
    col = Eb[:, :, 0, :]
    scale = np.abs(col).max() + 1e-300
    for k in range(N):  # every block sub-diagonal constant
        idx = np.arange(N - k)
        if np.abs(Eb[idx + k, :, idx, :] - col[k]).max() > 1e-12 * scale:
            return False
    return True


class _DensePowers:
    """``P_k = E^k / scale`` kept dense."""

    def __init__(self, E):
        self.E, self.P = E, np.eye(E.shape[0])

    def step(self):
        self.P = self.E @ self.P

    def matvec(self, v):
        return self.P @ v

    def rmatvec(self, w):
        return self.P.T @ w

    def normalise(self, sigma):
        self.P /= sigma
        return 0.0


class _ToeplitzPowers:
    """Powers of a block lower-triangular Toeplitz matrix through its first block column.

    ``c_k = c_1 * c_{k-1}`` (block convolution truncated to N samples) costs
    O(N² b³) per power; direct sums keep the entrywise accuracy of a dense
    product (an FFT product would not: its round-off is relative to the largest
    entry, which ruins the small entries of strongly growing powers).
    """

    def __init__(self, E, b):
        N = E.shape[0] // b
        self.N, self.b = N, b
        self.c1 = E.reshape(N, b, N, b)[:, :, 0, :].copy()
        self.c = np.zeros_like(self.c1)
        self.c[0] = np.eye(b)
        d = np.subtract.outer(np.arange(N), np.arange(N))
        self.idx, self.mask = np.clip(d, 0, None), d >= 0
        self.P = None

    def step(self):
        N, b = self.N, self.b
        new = np.empty_like(self.c)
        for i in range(b):
            for j in range(b):
                new[:, i, j] = sum(np.convolve(self.c1[:, i, m], self.c[:, m, j])[:N]
                                   for m in range(b))
        self.c = new
        P = self.c[self.idx] * self.mask[:, :, None, None]  # (N, N, b, b)
        self.P = P.transpose(0, 2, 1, 3).reshape(N * b, N * b)

    def matvec(self, v):
        return self.P @ v

    def rmatvec(self, w):
        return self.P.T @ w

    def normalise(self, sigma):
        self.c /= sigma
        self.P /= sigma
        return 0.0


def convergence(G: Lifted | Trial, law: Law, reference: ArrayLike | None = None, *,
                disturbance: ArrayLike | None = None, max_power: int = 2000,
                n_freq: int = 2048, method: str = "auto",
                operating_input: ArrayLike | None = None) -> ConvergenceReport:
    """Convergence certificate of ``law`` on the lifted plant ``G``.

    Parameters
    ----------
    G : LiftedSystem, LiftedMatrix or nonlinear trial map
        The (true) plant over one trial.  A nonlinear trial map (a
        :class:`~ilc.core.trial.LinearizableTrial`, such as
        :class:`~ilc.NonlinearTrial` and :class:`~ilc.ArmTrial`) is linearized
        along the trial of ``operating_input``: the report is then *local*, the
        rate of the learning iteration near that input (a learned fixed point).
    law : Law
        The update law (its operators may use a model that differs from ``G``);
        an affine law (``law.affine``).  On a nonlinear trial map the law's
        local affine law at ``operating_input`` is certified
        (``law.linearized(G, u)``: a nonlinear law such as :class:`~ilc.NewtonILC`
        is linearized there, an affine law is its own).
    reference : array_like, optional
        ``y_d`` on the output window ``(ny, N)``; gives ``converged_error``.
    disturbance : array_like, optional
        The trial-invariant ``d`` of ``y = G u + d`` ``(ny, N)`` (default 0); given
        without a reference, ``y_d = 0`` (regulation) and ``converged_error`` is that
        of rejecting ``d``.
    max_power : int, default 2000
        Most trials searched for the peak of the transient growth.
    n_freq : int, default 2048
        Frequency grid of the frequency bound.
    method : {"auto", "dense", "iterative"}, default "auto"
        ``"dense"``: dense lifted matrices (the reference); ``"iterative"``:
        matrix-free, O(N) per product (:mod:`ilc.certificates.matrix_free`); ``"auto"``:
        the cheaper by :func:`estimated_cost` (see the module notes).
    operating_input : array_like, optional
        ``(nu, N)``: the input at which a nonlinear ``G`` (and law) is linearized;
        required for a nonlinear trial map, refused for a lifted plant.

    Returns
    -------
    ConvergenceReport

    Raises
    ------
    ValueError
        If ``method`` is not one of :data:`CONVERGENCE_METHODS`, or
        ``operating_input`` is missing for a nonlinear trial map or given for a
        lifted plant.
    TypeError
        If the law is not affine (``law.affine`` is false: a constrained law, or a
        nonlinear law on a lifted plant); the message names what to certify
        instead (``law.certify_instead``).
    DimensionError
        If ``reference`` or ``disturbance`` is not shaped ``(ny, N)`` (naming it, with
        the expected and the actual shape).

    Warns
    -----
    IllConditionedWarning
        Once per call, when the spectral radius is ill-conditioned (its
        tolerance exceeds :data:`RHO_WARN`: the dense eigenvalue solver and
        Arnoldi may then disagree by that much).

    Examples
    --------
    >>> import control as ct, ilc
    >>> G = ilc.LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 0.1), N=50)
    >>> rep = ilc.convergence(G, ilc.UpdateLaw(ilc.PType(0.5)))
    >>> round(rep.spectral_radius, 12), round(rep.monotone_bound, 3), rep.verdict
    (0.5, 0.667, 'monotone')

    With gain 1.5 the spectral radius ``|1 − 1.5 h_1|`` is again 0.5, but the
    error first grows by a factor of about 4e13 (at trial 73):

    >>> rep = ilc.convergence(G, ilc.UpdateLaw(ilc.PType(1.5)))
    >>> round(rep.spectral_radius, 12), rep.verdict, f"{rep.transient_growth:.1e}"
    (0.5, 'asymptotic with transient growth', '4.3e+13')

    The matrix-free path gives the same numbers (the growth as a lower estimate):

    >>> it = ilc.convergence(G, ilc.UpdateLaw(ilc.PType(1.5)), method="iterative")
    >>> round(it.monotone_bound, 6) == round(rep.monotone_bound, 6), it.transient_exact
    (True, False)

    An integrator plant with a model 20 % off and gain 0.8: ``|1 − 0.8 G/Ĝ| = 1/3``
    at every frequency (the pole at ``z = 1`` cancels):

    >>> P = ct.tf([0.01], [1, -1], 0.01)
    >>> rep = ilc.convergence(ilc.LiftedSystem(P, 100),
    ...                       ilc.UpdateLaw(ilc.ModelInverse(1.2 * P, gain=0.8)))
    >>> rep.verdict, round(rep.frequency_bound, 9)
    ('monotone', 0.333333333)
    """
    check_law(law)
    G, law = _local(G, law, operating_input)
    check_lifted(G)
    method = choice(method, "method", CONVERGENCE_METHODS)
    max_power = count(max_power, "max_power", minimum=1)
    n_freq = count(n_freq, "n_freq", minimum=2)
    if method == "auto":
        method = _auto_method(G, max_power)
    r2 = was_1d = None
    if reference is not None:
        r2, was_1d = as_signal(reference, "reference", G.n_outputs, G.N)
    if disturbance is not None:
        d2, d_1d = as_signal(disturbance, "disturbance", G.n_outputs, G.N)
        if r2 is None:  # regulation: y_d = 0
            r2, was_1d = np.zeros_like(d2), d_1d
        r2 = r2 - d2
    progress = _Progress(f"convergence ({method})")
    bound = law.affine_form(G)
    progress.step("tolerances")
    tol = certificate_tolerances(G, bound)
    progress.step("iteration")
    paths = _dense_parts if method == "dense" else _iterative_parts
    parts = paths(G, bound, max_power, tol, progress)
    rho, monotone, error_bound, (kappa, source), details = parts
    tol["eigenvalue_condition"] = kappa
    if source == "power":
        # a growth rate over trials 200–400 is not ρ: a transient of a non-normal T (a
        # shift-like part grows for as many trials as the lifted dimension) can
        # dominate it, so ρ is unknown and only the norms may certify
        rho_tol = np.inf
    elif source == "blocks":
        rho_tol = kappa * tol["forming_blocks"]
    elif source == "symmetric":  # ρ = ‖T‖: known as well as a norm
        rho_tol = max(kappa * tol["forming"], NORM_VERDICT_TOL)
    else:
        rho_tol = kappa * tol["forming"] + matrix_free.ARNOLDI_TOL
    conditioning = rho_tol
    if source == "symmetric":  # and as well as the Lanczos estimate of that norm
        rho_tol += tol.get("lanczos_T", 0.0) * monotone
    tol["spectral_radius"] = rho_tol = float(rho_tol)
    # a Lanczos norm is a lower estimate: its extrapolated accuracy widens the comparison
    tol["error_bound"] = norm_tol = float(
        tol["error_bound"] + tol.get("lanczos_E", 0.0) * (error_bound or 0.0))
    tol["monotone_bound"] = float(NORM_VERDICT_TOL + tol.get("lanczos_T", 0.0))
    if conditioning > RHO_WARN:  # (a Lanczos accuracy is not ill-conditioning)
        why = ("Arnoldi did not converge and the power-iteration growth rate stands in"
               if source == "power" else f"eigenvalue condition number {kappa:.3g}")
        warnings.warn(
            f"the spectral radius {rho:.6g} is ill-conditioned ({why}): it is known only to "
            f"±{conditioning:.2g}, and the dense eigenvalue solver and Arnoldi may disagree by "
            "that much", IllConditionedWarning, stacklevel=user_stacklevel())
    need_e = details.pop("e_reason", "")
    upper = _rho_upper(rho, rho_tol, monotone, tol["monotone_bound"], error_bound, norm_tol)
    input_contracts = _contracts(monotone, tol["monotone_bound"])
    verdict, reason, monotone_in = _verdict(rho, rho_tol, upper, error_bound, norm_tol,
                                            monotone, input_contracts, need_e,
                                            power=source == "power")
    if verdict == NOT_CERTIFIED:
        # ρ ≤ ‖T^K‖^(1/K): a power of T that is a contraction proves convergence however
        # ill-conditioned the eigenvalue and whether or not E could be formed
        progress.step("powers of the iteration")
        cert = _power_certificate(details, tol, monotone, method)
        if cert is not None:
            details["power_certificate"] = cert
            upper = cert["bound"]
            verdict, reason = ASYMPTOTIC, (
                f"ρ(T) ≤ (‖T^K‖₂ + tol)^(1/K) = {cert['bound']:.6g} < 1 with K = {cert['K']} "
                f"(‖T^K‖₂ = {cert['norm']:.3g} ± {cert['tolerance']:.2g}), although {reason}")
    progress.step("transient growth")
    E_avail = error_bound is not None and np.isfinite(error_bound)
    transient_of: str | None = "error" if E_avail else "input"
    transient_reason = ""
    if verdict == DIVERGENT:
        growth, peak, exact = np.inf, 0, True
    elif verdict in (MONOTONE, MARGINAL):
        # ‖E‖ ≤ 1, or (E missing) ‖T‖ < 1: the powers never exceed the zeroth, 1
        growth, peak, exact = 1.0, 0, True
    elif verdict == NOT_CERTIFIED:
        growth, peak, exact, transient_of = None, 0, False, None
        transient_reason = ("not computed: the iteration is not certified to converge, so "
                            "the growth need not be bounded")
    else:
        growth, peak, exact = details.pop("transient")(progress, transient_of)
        first = error_bound if E_avail else monotone  # the first power is ‖E‖ (‖T‖) itself
        if growth < first:
            growth, peak = first, 1
    details.pop("transient", None)
    error_growth = None
    if transient_of == "input" and growth is not None:
        cond = tol.get("cond_G", np.inf)
        error_growth = float(cond * growth) if np.isfinite(cond * growth) else None
    if verdict == ASYMPTOTIC and not exact:
        how = ("the iterative path's estimate, attained by actual vectors"
               if method == "iterative" else f"the search stopped at max_power = {max_power}")
        note = (f"the transient growth {growth:.4g} is a lower estimate ({how}): the "
                f"{transient_of} may grow more before it converges")
        reason = f"{reason}; {note}" if reason else note
    progress.step("frequency bound")
    fb = frequency_bound(G, law, n_freq)

    e_inf = None
    stable = upper < 1.0
    if r2 is not None and not stable:
        details["converged_error_reason"] = (
            "the iteration is not asymptotically stable (ρ ≥ 1 within tolerance): "
            "e_∞ = [I − G (I − T)⁻¹ B_e] (y_d − d) is not defined")
    elif r2 is not None:
        progress.step("converged error")
        if method == "dense":
            e2, why = _dense_converged_error(G, details, r2)
        else:
            e2, why = matrix_free.converged_error_matrix_free(G, bound, details["T"], r2)
            details["converged_error_method"] = why
            if e2 is None:
                details["converged_error_reason"] = why
        if method == "dense" and e2 is None:
            details["converged_error_reason"] = why
        if e2 is None and input_contracts:
            details["converged_error_bound"] = _converged_error_bound(
                G, bound, r2, monotone, tol["monotone_bound"])
        e_inf = None if e2 is None else restore_shape(e2, bool(was_1d))
    details.pop("Be", None)
    if not bound.input_identity:
        details["q_norm"] = _input_map_norm(G, bound)
    details.update(tolerances=tol, reason=reason, monotone_in=monotone_in,
                   transient_of=transient_of, transient_reason=transient_reason,
                   error_growth_bound=error_growth)
    progress.close()

    return ConvergenceReport(
        spectral_radius=rho,
        monotone_bound=monotone,
        error_monotone_bound=error_bound,
        frequency_bound=fb,
        transient_growth=None if growth is None else float(growth),
        transient_peak=int(peak),
        transient_exact=bool(exact),
        converged_error=e_inf,
        verdict=verdict,
        _details=details,
    )


def _rho_upper(rho, rho_tol, monotone, monotone_tol, error_bound, norm_tol):
    """An upper bound of ``ρ``: ``ρ + tol_ρ``, and ``ρ ≤ ‖T‖₂``, ``ρ ≤ ‖E‖₂`` (similar on
    range(G)) with their tolerances, which hold however ill-conditioned the eigenvalue."""
    upper = min(rho + rho_tol, monotone * (1 + monotone_tol) + NORM_VERDICT_TOL)
    if error_bound is not None and np.isfinite(error_bound):
        upper = min(upper, error_bound + norm_tol)
    return upper


def _local(G, law, operating_input):
    """A nonlinear trial map (and law) linearized at ``operating_input``."""
    if not isinstance(G, LinearizableTrial):
        if operating_input is not None:
            raise ValueError("operating_input is only for a nonlinear trial map (with a "
                             f"linearize method); G is a {type(G).__name__}")
        return G, law
    if operating_input is None:
        raise ValueError(f"operating_input must be given to certify the nonlinear trial map "
                         f"{type(G).__name__}: the input at which it is linearized")
    return G.linearize(operating_input), law.linearized(G, operating_input)


def _contracts(norm: float, norm_tol: float) -> bool:
    """``‖X‖₂ < 1`` by the verdict's tolerance (the value raised by its relative accuracy),
    the comparison :func:`_rho_upper` makes for ``‖T‖₂``."""
    return bool(np.isfinite(norm) and norm * (1 + norm_tol) + NORM_VERDICT_TOL < 1.0)


def _rho_text(rho, rho_tol, power) -> str:
    """Why ``ρ`` does not certify by itself (``ρ + tol_ρ ≥ 1``)."""
    if rho_tol == np.inf:
        if power:
            return (f"Arnoldi did not converge, so the spectral radius is unknown (the error "
                    f"grows by {rho:.6g} per trial over trials 200–400 of a power iteration)")
        return (f"the eigenvalue ρ = {rho:.6g} is defective or infinitely ill-conditioned, so "
                "the spectral radius is unknown to working precision")
    if rho_tol >= 0.5:
        return (f"the spectral radius cannot be computed to working precision "
                f"(ρ = {rho:.6g} ± {rho_tol:.2g})")
    return f"ρ = {rho:.16g} is 1 within its tolerance {rho_tol:.2g}"


def _verdict(rho, rho_tol, upper, error_bound, norm_tol, monotone, input_contracts, missing,
             power=False):
    """``(verdict, reason, monotone_in)`` from ``ρ``, its upper bound, the two norms and their
    tolerances.

    A norm below 1 decides before the eigenvalue (it bounds ``ρ`` however ill-conditioned
    the eigenvalue is): ``‖E‖ < 1`` makes the error monotone; without ``E``, ``‖T‖ < 1`` makes
    the input monotone (the error then converges to ``e_∞``, its own norm unknown); with an
    expansive ``E`` the input still contracts, but the error may grow first.
    """
    e_known = error_bound is not None and np.isfinite(error_bound)
    missing = missing or "the error iteration's norm could not be computed"
    if upper < 1.0:
        if e_known and error_bound < 1.0 - norm_tol:
            return MONOTONE, "", "error"
        if input_contracts and not e_known:
            return MONOTONE, (f"the input converges monotonically (‖T‖₂ = {monotone:.6g} < 1) "
                              f"to its fixed point u_∞, and the error to e_∞ = y_d − d − G u_∞; "
                              f"the error's own norm is not certified, since {missing}"), "input"
        if input_contracts:
            return ASYMPTOTIC, (f"the input converges monotonically (‖T‖₂ = {monotone:.6g} "
                                f"< 1), but the error iteration is expansive (‖E‖₂ = "
                                f"{error_bound:.6g}): the error may grow first"), "input"
        if not e_known:
            return ASYMPTOTIC, (f"ρ = {rho:.6g} < 1 (± {rho_tol:.2g}) certifies convergence "
                                f"of the input, and so of the error; {missing}, so its growth "
                                "is that of the input"), None
        return ASYMPTOTIC, "", None
    if rho > 1.0 + rho_tol:
        return DIVERGENT, "", None
    rho_why = _rho_text(rho, rho_tol, power)
    if not e_known:
        return NOT_CERTIFIED, (f"{missing}; ‖T‖₂ = {monotone:.6g} ≥ 1 does not certify the "
                               f"input, and {rho_why}"), None
    if rho_tol == np.inf or rho_tol >= 0.5:
        return NOT_CERTIFIED, f"{rho_why}, and ‖E‖ = {error_bound:.6g} does not bound it below 1", \
            None
    if error_bound <= 1.0 + norm_tol:
        return MARGINAL, (f"ρ = {rho:.16g} is 1 within its tolerance {rho_tol:.2g} and "
                          f"‖E‖ = {error_bound:.16g} ≤ 1 + {norm_tol:.2g}"), None
    return NOT_CERTIFIED, (f"ρ = {rho:.16g} is 1 within its tolerance {rho_tol:.2g} but "
                           f"the error iteration is expansive (‖E‖ = {error_bound:.6g})"), None


def _power_certificate(details, tol, norm_T, method):
    """``ρ(T) ≤ (‖T^K‖₂ + tol_K)^(1/K) < 1`` for the smallest ``K = 2, 4, 8, …`` that gives it.

    ``T^K`` is formed by repeated squaring (dense) or applied as ``K`` products
    (iterative), kept normalised so that large powers do not overflow; its norm is the
    Lanczos estimate raised by its accuracy, on both paths.  ``tol_K`` is the first-order
    effect of the round-off of forming ``T`` and of every product,
    ``δ' Σ_{j<K} m_j m_{K−1−j}`` with ``δ' = δ + TOL_FACTOR ε √n ‖T‖`` and ``m_j`` the
    bounds of ``‖T^j‖`` from the computed powers (``m_j ≤ ∏ ‖T^{2^i}‖`` over the binary
    digits of ``j``), as ``tol_ρ = κ δ`` is for the eigenvalue.  ``None`` when no
    ``K ≤ POWER_CERTIFICATE_MAX`` certifies.
    """
    T = details["T"]
    n = T.shape[0]
    eps = np.finfo(float).eps
    delta = tol["forming"] + TOL_FACTOR * eps * np.sqrt(n) * norm_T
    levels = [norm_T * (1 + tol["monotone_bound"])]  # ‖T^(2^i)‖, raised by their accuracy
    top = POWER_CERTIFICATE_MAX
    P, log_scale = (np.array(T, dtype=float), 0.0) if method == "dense" else (None, 0.0)
    K = 1
    with np.errstate(all="ignore"):
        while top >= 2 * K:
            K *= 2
            if P is not None:  # the stored P is T^(K/2) / exp(log_scale)
                P = P @ P
                log_scale *= 2.0
                est = matrix_free.norm_estimate(spla.aslinearoperator(P))
                value = est.value
                log_value = np.log(value) + log_scale if value > 0 else -np.inf
                if value > 0 and np.isfinite(value):
                    P /= value
                    log_scale = log_value
            else:
                est, log_value = _power_norm_matrix_free(T, K, levels)
            if np.isnan(log_value) or log_value == np.inf:
                return None
            norm_K = float(np.exp(log_value)) * (1 + est.accuracy) if log_value < 700 else np.inf
            levels.append(norm_K)
            m = np.ones(K)
            for j in range(1, K):
                bits = [i for i in range(len(levels)) if j >> i & 1]
                m[j] = float(np.prod([levels[i] for i in bits]))
            tol_K = float(delta * np.sum(m * m[::-1]))
            if not np.isfinite(norm_K) or tol_K >= 1.0:
                return None
            if norm_K + tol_K < 1.0:
                return {"K": K, "norm": norm_K, "tolerance": tol_K,
                        "bound": float((norm_K + tol_K) ** (1.0 / K))}
            if P is not None and not np.all(np.isfinite(P)):
                return None
    return None


def _power_norm_matrix_free(T, K, levels):
    """Lanczos estimate of ``‖T^K‖₂`` (``T`` applied ``K`` times, scaled by the previous
    level so that nothing overflows): ``(estimate of the scaled norm, log ‖T^K‖)``."""
    prev = levels[-1]  # ‖T^(K/2)‖
    scale = prev ** (2.0 / K) if np.isfinite(prev) and prev > 0 else 1.0
    est = matrix_free.norm_estimate(matrix_free.scaled_power(T, K, scale),
                                    maxiter=POWER_LANCZOS_STEPS)
    log_value = np.log(est.value) + K * np.log(scale) if est.value > 0 else -np.inf
    return est, log_value


def _converged_error_bound(G, bound, r2, monotone, monotone_tol) -> float:
    """``‖e_∞‖ ≤ ‖y_d − d‖ + ‖G‖₂ ‖B_e (y_d − d)‖ / (1 − ‖T‖₂)`` (``‖u_∞‖ ≤ ‖(I − T)⁻¹‖ ‖B_e r‖``
    and ``‖(I − T)⁻¹‖ ≤ 1/(1 − ‖T‖)``), with both norms raised by their accuracy."""
    g = matrix_free.norm_estimate(G.as_linear_operator())
    norm_g = g.value * (1 + g.accuracy)
    t = monotone * (1 + monotone_tol) + NORM_VERDICT_TOL
    return float(np.linalg.norm(r2) + norm_g * np.linalg.norm(bound.apply_be(r2)) / (1 - t))


def _input_map_norm(G, bound) -> float:
    """``‖A_u‖₂`` (``‖Q‖₂`` of an :class:`~ilc.UpdateLaw`), matrix-free on both paths."""
    op = as_linear_operator(bound.apply_au, bound.apply_au_adjoint, G.n_inputs, G.n_inputs,
                            G.N)
    with np.errstate(all="ignore"):
        return float(matrix_free.norm_estimate(op).value)


def _dense_converged_error(G, details, r2):
    """``(e_∞ (ny, N), "")``, or ``(None, reason)`` when ``I − T`` is singular to working
    precision."""
    T, Be = details["T"], details["Be"]
    rv = r2.T.reshape(-1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", sla.LinAlgWarning)
            u_inf = sla.solve(np.eye(T.shape[0]) - T, Be @ rv)
    except (np.linalg.LinAlgError, sla.LinAlgWarning) as err:
        return None, f"I − T is singular to working precision ({err})"
    if not np.all(np.isfinite(u_inf)):
        return None, "I − T is singular to working precision (non-finite solution)"
    return (rv - G.matrix @ u_inf).reshape(G.N, G.n_outputs).T, ""


class _Progress:
    """A tqdm bar over the stages of a certificate, shown only after :data:`PROGRESS_AFTER`
    seconds and only on a terminal."""

    STAGES = 6

    def __init__(self, label):
        self.label, self.start, self.bar, self.done = label, time.monotonic(), None, 0

    def step(self, stage: str) -> None:
        self.done += 1
        self.tick(stage)

    def tick(self, stage: str | None = None) -> None:
        if self.bar is None:
            if time.monotonic() - self.start < PROGRESS_AFTER or not sys.stderr.isatty():
                return
            from tqdm.auto import tqdm

            self.bar = tqdm(total=self.STAGES, desc=self.label, leave=False)
        self.bar.n = min(self.done, self.STAGES)
        if stage is not None:
            self.bar.set_postfix_str(stage, refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _norm_of(op) -> float:
    """``‖op‖₂`` by at most 10 Lanczos steps (a few per cent: the scale of a tolerance,
    computed the same way on both paths)."""
    return matrix_free.operator_norm(op, tol=1e-4, maxiter=10)


def certificate_tolerances(G, bound) -> dict:
    """The tolerances of :func:`convergence`'s comparisons with 1 (see the module notes).

    Returns a dict with ``"forming"`` (``δ``, the round-off of forming ``T``),
    ``"error_bound"`` (``tol_E``), the norms they come from (``"norm_G"``,
    ``"norm_Be"``, ``"norm_Au"``) and ``"cond_G"``
    (:func:`~ilc.core.operators.model.condition_estimate`,
    only when ``A_u ≠ I``); :func:`convergence` adds ``"spectral_radius"``
    (``tol_ρ = κ δ``) and ``"eigenvalue_condition"`` (``κ``).  Computed from
    matrix-free products, identically on the dense and the iterative path.
    """
    N, nu, ny = G.N, G.n_inputs, G.n_outputs
    with np.errstate(all="ignore"):
        norm_g = _norm_of(G.as_linear_operator())
        norm_be = _norm_of(as_linear_operator(bound.apply_be, bound.apply_be_adjoint, ny, nu, N))
        norm_au = 1.0 if bound.input_identity else _norm_of(
            as_linear_operator(bound.apply_au, bound.apply_au_adjoint, nu, nu, N))
    eps = np.finfo(float).eps
    n = G.lifted_dimension
    forming = TOL_FACTOR * eps * np.sqrt(n) * (norm_au + norm_be * norm_g)
    tol = {"forming": float(forming), "norm_G": norm_g, "norm_Be": norm_be, "norm_Au": norm_au}
    blocks = bound.diagonal_blocks()
    Gd = matrix_free.plant_diagonal(G) if blocks is not None else None
    if Gd is not None:
        def top(m):
            m = np.asarray(m, dtype=float)
            return float(np.linalg.norm(m.reshape(-1, *m.shape[-2:]), 2, axis=(-2, -1)).max())

        size = top(blocks[0]) + top(blocks[1]) * top(Gd)
        tol["forming_blocks"] = float(TOL_FACTOR * eps * max(nu, 1) * size)
    if bound.input_identity:
        tol["error_bound"] = float(NORM_VERDICT_TOL + TOL_FACTOR * eps * np.sqrt(n)
                                   * (1.0 + norm_g * norm_be))
    else:
        cond = condition_estimate(G) if nu == ny else np.inf
        tol["cond_G"] = cond
        tol["error_bound"] = float(NORM_VERDICT_TOL + forming * cond)
    return tol


def estimated_cost(G, method: str, max_power: int = 2000) -> tuple[float, float]:
    """``(flops, bytes)`` that :func:`convergence` is expected to need on ``method``'s path.

    Dense: about ``40 n³`` flops (eigenvalues with eigenvectors, two SVDs, LU
    solves) and eight ``n × n`` matrices, ``n`` the lifted dimension.
    Iterative: at most ``1000 + 5 max_power`` operator products (the Lanczos
    norms, Arnoldi, the transient growth) of ``8 N (n_x + nu + ny)²`` flops each
    for an LTI plant with ``n_x`` states (``2 n²`` for a dense lifted plant), and a
    few dozen vectors of length ``n``.
    """
    n = G.lifted_dimension
    if method == "dense":
        return 40.0 * n**3, 64.0 * n**2
    if isinstance(G, LiftedSystem):
        per = 8.0 * G.N * (G.n_states + G.n_inputs + G.n_outputs) ** 2
    else:
        per = 2.0 * n**2
    return (1000 + 5 * max_power) * per, 8.0 * 80 * n


def _auto_method(G, max_power) -> str:
    if G.lifted_dimension > DENSE_AUTO_MAX:
        return "iterative"
    flops, memory = estimated_cost(G, "dense", max_power)
    if memory > DENSE_MEMORY_MAX:
        return "iterative"
    if flops <= DENSE_FLOPS_FLOOR:
        return "dense"
    return "dense" if flops <= estimated_cost(G, "iterative", max_power)[0] else "iterative"


def _dense_parts(G, bound, max_power, tol, progress):
    Au, Be = bound.matrices()
    Gm = G.matrix
    T = Au - Be @ Gm
    rho, kappa, source = _spectral_radius_condition(T, G.n_inputs,
                                                    "forming_blocks" in tol)
    progress.tick("norms")
    monotone = float(np.linalg.norm(T, 2))
    block = G.n_outputs
    E, e_reason = None, ""
    if Gm.shape[0] > Gm.shape[1]:
        # More outputs than inputs: e_k − e_∞ = G (u_∞ − u_k) stays in range(G).  With
        # G = U R (reduced QR) the error iteration there is R T R⁻¹ in U's coordinates
        # (I − R B_e U when A_u = I), whose 2-norm is that of E on range(G).
        U, R = np.linalg.qr(Gm)
        if bound.input_identity:
            E = np.eye(R.shape[0]) - R @ Be @ U
        elif np.linalg.cond(R) * tol["forming"] <= E_TOL_MAX:
            E = sla.solve_triangular(R, (R @ T).T, trans="T").T
        else:
            e_reason = "E = R T R⁻¹ needs R⁻¹, which is singular to working precision"
        block = 1
    elif bound.input_identity:
        E = np.eye(Gm.shape[0]) - Gm @ Be
    elif Gm.shape[0] == Gm.shape[1]:
        e_reason = _e_unavailable(tol)
        if not e_reason:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", sla.LinAlgWarning)
                lu = sla.lu_factor(Gm)
                E = sla.lu_solve(lu, (Gm @ T).T, trans=1).T  # (G T) G⁻¹
    else:
        e_reason = ("E = G T G⁻¹ is not defined for a plant with more inputs than outputs "
                    "and A_u ≠ I")
    if E is not None and not np.all(np.isfinite(E)):
        E, e_reason = None, "E = G T G⁻¹ is not finite (G is singular to working precision)"
    error_bound = None if E is None else float(np.linalg.norm(E, 2))

    def transient(progress, of):
        if of == "error":
            return transient_growth(E, max_power, block=block, progress=progress.tick)
        return transient_growth(T, max_power, block=G.n_inputs, progress=progress.tick)

    return rho, monotone, error_bound, (kappa, source), {
        "method": "dense", "T": T, "E": E, "Be": Be, "e_reason": e_reason,
        "transient": transient}


def _e_unavailable(tol) -> str:
    """Why ``E = G T G⁻¹`` is not formed (``""`` when it is)."""
    cond = tol.get("cond_G", np.inf)
    if tol["error_bound"] <= E_TOL_MAX:
        return ""
    return (f"E = G T G⁻¹ needs G⁻¹, and G is too ill-conditioned (condition number "
            f"{cond:.3g}: ‖E‖ would be known only to ±{tol['error_bound']:.2g})")


def _spectral_radius_condition(T, block, causal):
    """``(ρ, κ, source)`` of a dense iteration: from its diagonal blocks when the law and
    the plant are causal (as the iterative path), ``ρ = ‖T‖₂`` when ``T`` is symmetric
    (the iterative path's test), else all eigenvalues."""
    n = T.shape[0]
    N = n // block
    if causal:
        Tb = T.reshape(N, block, N, block)
        return (*matrix_free.dominant_eigenvalue(Tb[np.arange(N), :, np.arange(N), :]),
                "blocks")
    v = np.random.default_rng(0).standard_normal(n)
    a, b = T @ v, T.T @ v
    if np.linalg.norm(a - b) <= 1e-10 * np.linalg.norm(a):
        return float(np.linalg.norm(T, 2)), 1.0, "symmetric"
    return (*matrix_free.dominant_eigenvalue(T), "full")


def _iterative_parts(G, bound, max_power, tol, progress):
    T = iteration_operator(G, bound)
    est = matrix_free.norm_estimate(T)
    monotone = est.value
    tol["lanczos_T"] = est.accuracy
    progress.tick("spectral radius")
    rho, rho_how, kappa = matrix_free.spectral_radius_matrix_free(G, bound, T, monotone)
    E, e_how, e_reason = None, "none", ""
    if bound.input_identity:
        E, e_how = matrix_free.error_operator(G, bound, T)
    elif G.n_inputs != G.n_outputs:
        e_reason = ("E on range(G) of a non-square plant with A_u ≠ I is not formed on the "
                    "iterative path (use method='dense')")
    else:
        e_reason = _e_unavailable(tol)
        if not e_reason:
            E, e_how = matrix_free.error_operator(G, bound, T)
            if E is None:
                e_reason = "E = G T G⁻¹ needs G⁻¹: h_r is singular or the inverse overflows"
    progress.tick("error iteration")
    error_bound, e_steps = None, None
    if E is not None:
        e_est = matrix_free.norm_estimate(E)
        error_bound, e_steps, tol["lanczos_E"] = e_est.value, e_est.steps, e_est.accuracy

    def transient(progress, of):
        X, steps = (E, e_steps) if of == "error" else (T, est.steps)
        starts = [matrix_free.top_singular_vector(X, steps=steps),
                  np.random.default_rng(1).standard_normal(X.shape[0])]
        return matrix_free.transient_growth_matrix_free(X, max_power, starts)

    source = {"diagonal blocks": "blocks", "symmetric": "symmetric"}.get(
        rho_how, "power" if rho_how.startswith("power") else "full")
    return rho, monotone, error_bound, (kappa, source), {
        "method": "iterative", "T": T, "E": E, "spectral_radius_method": rho_how,
        "error_iteration": e_how, "e_reason": e_reason, "transient": transient}

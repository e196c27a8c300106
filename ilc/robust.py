"""Robust convergence: certificates that hold for a set of plants around the model.

Multiplicative uncertainty
--------------------------
For plants ``G = Ĝ (1 + W Δ)`` with ``‖Δ‖∞ ≤ γ`` (``W`` a python-control weight,
``Δ`` any stable LTI perturbation), the iteration's frequency response is

    T(e^{jω}) = T₀(e^{jω}) − B(e^{jω}) Δ(e^{jω}),
    T₀ = A_u − B_e Ĝ_r,   B = B_e Ĝ_r W,

with ``Ĝ_r = e^{jωr} Ĝ(e^{jω})`` the shifted model.  The frequency-domain
monotone condition ``sup_ω σ_max(T) < 1`` holds for every such plant iff (SISO)

    |T₀(e^{jω})| + γ |B(e^{jω})| < 1   for all ω,

so the robust margin is ``γ* = inf_ω (1 − |T₀|) / |B|`` (Bristow, Tharayil &
Alleyne 2006; for MIMO the same formula with ``σ_max`` is a sufficient margin).
:func:`robust_margin` computes it; :func:`robustness_tradeoff` traces the paper's
closing remark — "reducing or filtering the estimated command correction will
make model-based learning more robust to modelling errors; convergence will be
slowed" — as the margin against the nominal convergence rate when the learning
gain and the Q-filter bandwidth vary.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.optimize as opt

from .laws import Law, UpdateLaw
from .lifted import LiftedSystem
from .operators import ModelInverse, ZeroPhaseLowPass, _lti_frequency_response

__all__ = ["RobustMargin", "robust_margin", "robustness_tradeoff"]


@dataclass(frozen=True)
class RobustMargin:
    """Result of :func:`robust_margin`.

    Attributes
    ----------
    margin : float
        ``γ*``: monotone convergence (frequency-domain condition) is certified for
        every ``‖Δ‖∞ < γ*``; 0 if the nominal law is not monotone.
    frequency : float
        The frequency (rad/s) where the infimum is attained.
    nominal_bound : float
        ``sup_ω σ_max(T₀)`` of the nominal plant.
    """

    margin: float
    frequency: float
    nominal_bound: float


def _curves(law, G, omega, weight):
    ab = law.bind(G).affine_frequency(omega)
    if ab is None:
        raise ValueError("robust_margin needs a law whose operators are LTI (their frequency "
                         "response exists); this law has a time-varying or non-LTI part")
    Au, Be = ab
    H = G.frequency_response(omega).transpose(2, 0, 1)
    W = _lti_frequency_response(weight, omega, G.dt).transpose(2, 0, 1)
    T0 = Au - Be @ H
    Bp = Be @ H @ W
    t0 = np.linalg.svd(T0, compute_uv=False)[:, 0]
    b = np.linalg.svd(Bp, compute_uv=False)[:, 0]
    return t0, b


def _weight(weight, model):
    if weight is None:
        return ct.ss([], [], [], np.eye(model.n_inputs), model.plant.dt)
    if not isinstance(weight, ct.LTI):
        raise TypeError(f"weight must be a python-control LTI system or None, got "
                        f"{type(weight).__name__}")
    w = ct.ss(weight)
    if w.ninputs != model.n_inputs or w.noutputs != model.n_inputs:
        raise ValueError(f"weight must be {model.n_inputs} x {model.n_inputs} (input "
                         f"multiplicative), got {w.noutputs} x {w.ninputs}")
    if ct.isctime(w, strict=True):
        raise ValueError("weight must be discrete-time, with the model's sample time")
    return w


def robust_margin(law: Law, model, weight=None, *, n_freq: int = 4096) -> RobustMargin:
    """Largest ``γ`` for which monotone convergence holds for all ``G = Ĝ (1 + W Δ)``, ``‖Δ‖∞ ≤ γ``.

    Parameters
    ----------
    law : Law
        An update law with LTI operators (e.g. ``UpdateLaw(ModelInverse(model), Q)``).
    model : control.LTI or LiftedSystem
        The nominal plant ``Ĝ`` (discrete).
    weight : control.LTI, optional
        The uncertainty weight ``W`` (input multiplicative, ``nu x nu``); 1 by default.
    n_freq : int, default 4096
        Frequency grid on ``(0, π/dt]``; the infimum is refined around the grid's minimum.

    Returns
    -------
    RobustMargin

    Examples
    --------
    The exact model inverse with gain ``g`` has ``T₀ = 1 − g`` and ``B = g``: the
    margin is ``(1 − |1 − g|) / g``.

    >>> import control as ct, ilc
    >>> model = ct.ss(0.5, 1.0, 1.0, 0.0, 0.1)
    >>> law = ilc.UpdateLaw(ilc.ModelInverse(model, gain=0.5))
    >>> round(robust_margin(law, model).margin, 9)
    1.0
    """
    G = model if isinstance(model, LiftedSystem) else LiftedSystem(model, 2)
    W = _weight(weight, G)
    omega = np.linspace(0.0, np.pi / G.dt, n_freq)[1:]
    t0, b = _curves(law, G, omega, W)
    nominal = float(t0.max())
    if nominal >= 1.0:
        return RobustMargin(0.0, float(omega[int(np.argmax(t0))]), nominal)
    with np.errstate(divide="ignore"):
        ratio = np.where(b > 0, (1.0 - t0) / b, np.inf)
    i = int(np.argmin(ratio))
    best, w_best = float(ratio[i]), float(omega[i])
    lo, hi = omega[max(i - 1, 0)], omega[min(i + 1, len(omega) - 1)]
    if np.isfinite(best) and hi > lo:
        def f(w):
            t, bb = _curves(law, G, np.array([w]), W)
            return (1.0 - t[0]) / bb[0] if bb[0] > 0 else np.inf

        res = opt.minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                  options={"xatol": 1e-10 * (hi - lo) + 1e-14})
        if res.fun < best:
            best, w_best = float(res.fun), float(res.x)
    return RobustMargin(best, w_best, nominal)


def robustness_tradeoff(model, *, gains=(1.0, 0.75, 0.5, 0.25), cutoffs_hz=(None,),
                        weight=None, N: int = 200, reference=None):
    """Robust margin against convergence for the model-based operator.

    For every learning gain and Q-filter bandwidth (``None``: no filter), the law
    ``UpdateLaw(ModelInverse(model, gain), ZeroPhaseLowPass(cutoff))`` gets its
    robust margin (:func:`robust_margin`) and, on the nominal plant lifted over
    ``N`` samples (:func:`ilc.convergence`), its convergence rate (the spectral
    radius, ``|1 − gain|`` without a filter) and the share of the reference it
    never learns (``‖e_∞‖ / ‖y_d‖``; a Q filter leaves the content above its
    bandwidth).  Reducing the gain slows every trial; lowering the bandwidth
    gives up accuracy; both buy margin when the model error grows with frequency.

    Parameters
    ----------
    model : control.LTI or LiftedSystem
        The nominal plant (and the model inside the operator).
    gains, cutoffs_hz : sequence
        The grid.
    weight : control.LTI, optional
        Uncertainty weight (see :func:`robust_margin`).
    N : int, default 200
        Trial length of the lifted nominal certificate.
    reference : array_like, optional
        ``(ny, N)``; a smooth 1-unit move by default.

    Returns
    -------
    list of dict
        Keys ``gain``, ``cutoff_hz``, ``margin``, ``rate``, ``residual``, ``frequency_bound``.
    """
    from .bounds import convergence
    from .examples import smooth_step

    G = model if isinstance(model, LiftedSystem) else LiftedSystem(model, N)
    if reference is None:
        reference = np.tile(smooth_step(G.N, G.dt), (G.n_outputs, 1))
    ref_norm = float(np.linalg.norm(reference))
    rows = []
    for cutoff in cutoffs_hz:
        Q = None if cutoff is None else ZeroPhaseLowPass(cutoff)
        for gain in gains:
            law = UpdateLaw(ModelInverse(G.plant, gain=gain), Q)
            rm = robust_margin(law, G, weight)
            rep = convergence(G, law, reference)
            rows.append({"gain": gain, "cutoff_hz": cutoff, "margin": rm.margin,
                         "rate": rep.spectral_radius,
                         "residual": rep.converged_error_norm / ref_norm,
                         "frequency_bound": rm.nominal_bound})
    return rows

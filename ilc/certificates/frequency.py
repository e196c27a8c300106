"""Frequency-domain certificates: the curve ``σ_max(T(e^{jω}))`` and its supremum.

For an LTI plant and an LTI law the lifted iteration ``T = A_u − B_e G`` tends,
as ``N → ∞``, to the transfer function ``A_u(z) − B_e(z) z^r G(z)``; its largest
singular value on the unit circle bounds ``‖T‖₂`` for every trial length
(Bristow, Tharayil & Alleyne, 2006).  :func:`iteration_frequency_response` gives
the curve, :func:`frequency_bound` its supremum over ``[0, π/dt]``.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize as opt

from ilc._validate import as_array, count
from ilc.core.laws.base import Law, check_law
from ilc.core.lifted import LiftedSystem
from ilc.core.operators.base import check_lifted

__all__ = [
    "frequency_bound",
    "iteration_frequency_response",
]


def _frequency_grid(dt: float, n: int) -> np.ndarray:
    return np.linspace(0.0, np.pi / dt, n)


def _sigma_max(M: np.ndarray) -> np.ndarray:
    return np.linalg.svd(M, compute_uv=False)[..., 0]


def iteration_frequency_response(G, law: Law, omega) -> np.ndarray | None:
    """``σ_max(T(e^{jω}))`` of the learning iteration at the frequencies ``omega`` (rad/s).

    ``T(e^{jω}) = A_u(e^{jω}) − B_e(e^{jω}) e^{jωr} G(e^{jω})``, for an
    :class:`~ilc.UpdateLaw` ``Q (I − L z^r G)``: the curve whose supremum is
    :func:`frequency_bound`.  Returns ``None`` if ``G`` or a part of the law is not LTI.
    """
    check_lifted(G)
    check_law(law)
    if not isinstance(G, LiftedSystem):
        return None
    omega = as_array(omega, "omega", ndim=(0, 1))
    ab = law.bind(G).affine_frequency(omega)
    if ab is None:
        return None
    Au, Be = ab
    H = G.frequency_response(omega).transpose(2, 0, 1)
    return _sigma_max(Au - Be @ H)


def frequency_bound(G, law: Law, n_freq: int = 2048) -> float | None:
    """``sup_ω σ_max(A_u(e^{jω}) − B_e(e^{jω}) e^{jωr} G(e^{jω}))`` over ``[0, π/dt]``.

    For :class:`~ilc.UpdateLaw` this is ``sup σ_max(Q (I − L z^r G))``.  The
    supremum of :func:`iteration_frequency_response` is taken on a grid of
    ``n_freq`` frequencies and refined around the largest value by bounded scalar
    maximisation.

    Returns ``None`` if ``G`` or a part of the law is not LTI.
    """
    check_lifted(G)
    omega = _frequency_grid(G.dt, count(n_freq, "n_freq", minimum=2))
    s = iteration_frequency_response(G, law, omega)
    if s is None:
        return None
    i = int(np.argmax(s))
    lo, hi = omega[max(i - 1, 0)], omega[min(i + 1, len(omega) - 1)]
    best = float(s[i])
    if hi > lo:
        res = opt.minimize_scalar(
            lambda w: -iteration_frequency_response(G, law, np.array([w]))[0],
            bounds=(lo, hi), method="bounded",
            options={"xatol": 1e-10 * (hi - lo) + 1e-14},
        )
        best = max(best, float(-res.fun))
    return best

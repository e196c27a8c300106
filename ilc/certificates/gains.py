"""Gain intervals of P- and D-type learning: asymptotic (closed form) and monotone (computed).

:func:`gain_interval` (re-exported by :mod:`ilc.certificates.bounds` and :mod:`ilc`) gives the
learning gains ``g`` of ``PType(g Γ₀)`` or ``DType(g Γ₀)`` with ``Q = I`` that
converge: asymptotically, from ``h_r`` in closed form (Arimoto), and
monotonically in the 2-norm of the error iteration ``I − g G L₀``, which is
convex in ``g`` and found by bounded scalar minimisation and root finding.
Short trials use the dense norm; long ones (lifted dimension above
:data:`~ilc.core.lifted.DENSE_AUTO_MAX`, or ``method="iterative"``) the matrix-free
Lanczos norm of :func:`ilc.certificates.matrix_free.operator_norm`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize as opt
import scipy.sparse.linalg as spla

from ilc._validate import DimensionError, as_array
from ilc.certificates.matrix_free import operator_norm
from ilc.core.lifted import DENSE_AUTO_MAX, LiftedSystem
from ilc.core.operators.arimoto import DType, PType
from ilc.core.operators.base import check_lifted, gain_matrix
from ilc.core.time_varying import LTVSystem

__all__ = [
    "GainInterval",
    "gain_interval",
]


@dataclass(frozen=True)
class GainInterval:
    """Learning gains ``g`` (operator ``family(g * direction)``) that make learning converge.

    Attributes
    ----------
    family : str
        ``"p"`` or ``"d"``.
    asymptotic : tuple of float
        Open interval ``(lo, hi)`` of asymptotically stable gains, in closed form
        from ``h_r``: the diagonal block of ``I − L G`` is ``I − g Γ₀ h_r`` (P-type)
        or ``I − g Γ₀ h_r / dt`` (D-type); ``(0, 0)`` when none exists.
    monotone : tuple of float or None
        Open interval of gains for which the error iteration's 2-norm is below 1
        (computed: the norm is convex in ``g``); ``None`` when no gain is monotone.
    best_gain : float
        The gain that minimises that norm.
    best_bound : float
        The minimal norm.
    """

    family: str
    asymptotic: tuple[float, float]
    monotone: tuple[float, float] | None
    best_gain: float
    best_bound: float

    def operator(self, gain: float, direction=None):
        """The operator of this family with ``gain`` (times ``direction``)."""
        cls = PType if self.family == "p" else DType
        return cls(gain if direction is None else gain * np.asarray(direction))


_FAMILIES = {"p": "p", "d": "d", PType: "p", DType: "d"}


def gain_interval(G, operator_family, *, direction=None, tol: float = 1e-10,
                  method: str = "auto") -> GainInterval:
    """Gains of P- or D-type learning (``Q = I``) that converge asymptotically and monotonically.

    Parameters
    ----------
    G : LiftedSystem or LiftedMatrix
        The plant (its delay gives ``h_r``).
    operator_family : {"p", "d", PType, DType}
        The family.
    direction : array_like, optional
        ``Γ₀`` ``(nu, ny)``: the gain is ``g Γ₀``; default the identity (square plants).
    tol : float
        Relative tolerance of the monotone interval's end points.
    method : {"auto", "dense", "iterative"}, default "auto"
        How the 2-norms are computed: dense SVD, or Lanczos on the matrix-free
        ``I − g G L₀`` (tolerance :data:`~ilc.certificates.matrix_free.NORM_RTOL`); ``"auto"`` is
        dense up to a lifted dimension of :data:`~ilc.core.lifted.DENSE_AUTO_MAX`.

    Returns
    -------
    GainInterval

    Examples
    --------
    >>> import control as ct, ilc
    >>> G = ilc.LiftedSystem(ct.ss(0.5, 1.0, 2.0, 0.0, 0.1), N=20)   # h_1 = 2
    >>> gi = ilc.gain_interval(G, "p")
    >>> gi.asymptotic
    (0.0, 1.0)
    """
    check_lifted(G)
    try:
        family = _FAMILIES[operator_family.lower() if isinstance(operator_family, str)
                           else operator_family]
    except (KeyError, TypeError):
        raise ValueError(
            f"operator_family must be 'p', 'd', ilc.PType or ilc.DType, got {operator_family!r}"
        ) from None
    if method not in ("auto", "dense", "iterative"):
        raise ValueError(f"method must be 'auto', 'dense' or 'iterative', got {method!r}")
    nu, ny = G.n_inputs, G.n_outputs
    G0 = gain_matrix(1.0 if direction is None else as_array(direction, "direction", ndim=2),
                      "direction", nu, ny)
    if nu != ny:
        raise DimensionError(f"gain_interval needs a square plant, got {ny} outputs and {nu} "
                             "inputs")
    dense = method == "dense" or (method == "auto" and G.lifted_dimension <= DENSE_AUTO_MAX)
    if isinstance(G, LiftedSystem):
        hr = G.shifted[3]
    elif isinstance(G, LTVSystem):
        hr = G.diagonal[0]
    else:
        hr = G.matrix[:ny, :nu]
    scale = 1.0 if family == "p" else 1.0 / G.dt
    mu = np.linalg.eigvals(G0 @ hr * scale)
    lo, hi = -np.inf, np.inf
    for m in mu:
        if abs(m.real) <= 1e-300:
            lo, hi = 0.0, 0.0
            break
        edge = 2.0 * m.real / abs(m) ** 2
        lo, hi = (max(lo, 0.0), min(hi, edge)) if edge > 0 else (max(lo, edge), min(hi, 0.0))
    if not lo < hi:
        lo = hi = 0.0
    asymptotic = (float(lo), float(hi))

    L0 = (PType if family == "p" else DType)(G0)
    if dense:
        M = G.matrix @ L0.matrix(G)
        eye = np.eye(M.shape[0])

        def norm(g):
            return float(np.linalg.norm(eye - g * M, 2))
    else:
        Lb = L0.bind(G)
        n = G.N * ny

        def norm(g):
            def mv(v):
                x = v.reshape(G.N, ny).T
                return (x - g * G._apply2d(Lb.apply(x))).T.reshape(-1)

            def rmv(w):
                y = w.reshape(G.N, ny).T
                return (y - g * Lb.apply_adjoint(G._adjoint2d(y))).T.reshape(-1)

            return operator_norm(spla.LinearOperator((n, n), matvec=mv, rmatvec=rmv,
                                                     dtype=float))

    if lo == hi:
        return GainInterval(family, asymptotic, None, 0.0, 1.0)
    res = opt.minimize_scalar(norm, bounds=(lo, hi), method="bounded",
                              options={"xatol": tol * (hi - lo)})
    g_best, f_best = float(res.x), float(res.fun)
    monotone = None
    if f_best < 1.0:
        xt = tol * max(abs(lo), abs(hi))
        a = opt.brentq(lambda g: norm(g) - 1.0, lo, g_best, xtol=xt) if norm(lo) >= 1 else lo
        b = opt.brentq(lambda g: norm(g) - 1.0, g_best, hi, xtol=xt) if norm(hi) >= 1 else hi
        monotone = (float(a), float(b))
    return GainInterval(family, asymptotic, monotone, g_best, f_best)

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
  grow before it decays (Bristow, Tharayil & Alleyne 2006);
* ``converged_error`` ``e_∞ = [I − G (I − T)⁻¹ B_e] (y_d − d)``;
* ``verdict``: ``"monotone"``, ``"asymptotic with transient growth"`` or ``"divergent"``.

These are computed from the dense lifted matrices, the reference for trials of
up to a few thousand samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.optimize as opt

from .laws import Law
from .lifted import LiftedSystem
from .operators import DType, PType, _check_lifted, _gain_matrix
from .signals import DimensionError, as_array, as_signal, restore_shape

__all__ = [
    "ASYMPTOTIC",
    "DIVERGENT",
    "MONOTONE",
    "ConvergenceReport",
    "GainInterval",
    "convergence",
    "frequency_bound",
    "gain_interval",
    "spectral_radius",
    "transient_growth",
]

MONOTONE = "monotone"
ASYMPTOTIC = "asymptotic with transient growth"
DIVERGENT = "divergent"


@dataclass(frozen=True)
class ConvergenceReport:
    """Convergence certificate of a learning law on a lifted plant.

    Attributes
    ----------
    spectral_radius : float
        ``ρ(T)``; the learning iteration is asymptotically stable iff ``ρ < 1``.
    monotone_bound : float
        ``‖T‖₂``: the input error ``u_∞ − u_k`` shrinks every trial if ``< 1``.
    error_monotone_bound : float or None
        ``‖E‖₂`` of the error iteration; the errors ``e_k − e_∞`` shrink in norm every
        trial if ``< 1`` (``None`` when ``A_u ≠ I`` and ``G`` is not square).
    frequency_bound : float or None
        ``sup_ω σ_max(T(e^{jω}))``; ``None`` when the plant or an operator is not LTI.
    transient_growth : float
        ``max_{k ≥ 0} ‖E^k‖₂`` (``‖T^k‖₂`` when ``E`` is unavailable); 1 for a
        monotone law, ``inf`` for a divergent one.
    transient_peak : int
        The trial ``k`` at which that maximum occurs.
    transient_exact : bool
        False if the search for the maximum stopped at ``max_power`` trials before
        it was proven (then ``transient_growth`` is a lower bound).
    converged_error : numpy.ndarray or None
        ``e_∞`` for the reference given (``None`` without a reference or when divergent).
    verdict : str
        :data:`MONOTONE` (``ρ < 1`` and the error bound ``< 1``), :data:`ASYMPTOTIC`
        (``ρ < 1``, errors may grow first by up to ``transient_growth``) or
        :data:`DIVERGENT` (``ρ ≥ 1``: the error does not converge for every
        initial input).
    """

    spectral_radius: float
    monotone_bound: float
    error_monotone_bound: float | None
    frequency_bound: float | None
    transient_growth: float
    transient_peak: int
    transient_exact: bool
    converged_error: np.ndarray | None
    verdict: str
    _details: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def converged_error_norm(self) -> float | None:
        """2-norm of :attr:`converged_error` (``None`` if it is ``None``)."""
        e = self.converged_error
        return None if e is None else float(np.linalg.norm(e))

    def as_dict(self) -> dict:
        """The scalar entries as a dict (for tables)."""
        return {
            "spectral_radius": self.spectral_radius,
            "monotone_bound": self.monotone_bound,
            "error_monotone_bound": self.error_monotone_bound,
            "frequency_bound": self.frequency_bound,
            "transient_growth": self.transient_growth,
            "transient_peak": self.transient_peak,
            "converged_error_norm": self.converged_error_norm,
            "verdict": self.verdict,
        }

    def __str__(self) -> str:
        def f(v):
            return "n/a" if v is None else f"{v:.4g}"

        return (
            f"verdict: {self.verdict}\n"
            f"  spectral radius        {f(self.spectral_radius)}\n"
            f"  monotone bound (input) {f(self.monotone_bound)}\n"
            f"  monotone bound (error) {f(self.error_monotone_bound)}\n"
            f"  frequency bound        {f(self.frequency_bound)}\n"
            f"  transient growth       {f(self.transient_growth)} at trial {self.transient_peak}"
        )


# -- building blocks ------------------------------------------------------------------


def spectral_radius(T: np.ndarray, block: int = 1) -> float:
    """Spectral radius of a square matrix, exact for block lower-triangular ones.

    A causal learning iteration is block lower triangular; its eigenvalues are
    those of its diagonal blocks.  Computing them from the blocks avoids the
    large errors that a general eigenvalue solver makes on such strongly
    non-normal matrices.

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


def transient_growth(E: np.ndarray, max_power: int = 2000, *, block: int = 1
                     ) -> tuple[float, int, bool]:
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
        sigma = zn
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


def _frequency_grid(dt: float, n: int) -> np.ndarray:
    return np.linspace(0.0, np.pi / dt, n)


def _sigma_max(M: np.ndarray) -> np.ndarray:
    return np.linalg.svd(M, compute_uv=False)[..., 0]


def frequency_bound(G, law: Law, n_freq: int = 2048) -> float | None:
    """``sup_ω σ_max(A_u(e^{jω}) − B_e(e^{jω}) e^{jωr} G(e^{jω}))`` over ``[0, π/dt]``.

    For :class:`~ilc.UpdateLaw` this is ``sup σ_max(Q (I − L z^r G))``.  The
    supremum is taken on a grid of ``n_freq`` frequencies and refined around
    the largest value by bounded scalar maximisation.

    Returns ``None`` if ``G`` or a part of the law is not LTI.
    """
    if not isinstance(G, LiftedSystem):
        return None
    bound = law.bind(G)

    def values(omega):
        ab = bound.affine_frequency(omega)
        if ab is None:
            return None
        Au, Be = ab
        H = G.frequency_response(omega).transpose(2, 0, 1)
        return _sigma_max(Au - Be @ H)

    omega = _frequency_grid(G.dt, n_freq)
    s = values(omega)
    if s is None:
        return None
    i = int(np.argmax(s))
    lo, hi = omega[max(i - 1, 0)], omega[min(i + 1, len(omega) - 1)]
    best = float(s[i])
    if hi > lo:
        res = opt.minimize_scalar(
            lambda w: -values(np.array([w]))[0], bounds=(lo, hi), method="bounded",
            options={"xatol": 1e-10 * (hi - lo) + 1e-14},
        )
        best = max(best, float(-res.fun))
    return best


# -- the certificate ----------------------------------------------------------------


def convergence(G, law: Law, reference=None, *, disturbance=None, max_power: int = 2000,
                n_freq: int = 2048) -> ConvergenceReport:
    """Convergence certificate of ``law`` on the lifted plant ``G``.

    Parameters
    ----------
    G : LiftedSystem or LiftedMatrix
        The (true) plant over one trial.
    law : Law
        The update law (its operators may use a model that differs from ``G``).
    reference : array_like, optional
        ``y_d`` on the output window ``(ny, N)``; gives ``converged_error``.
    disturbance : array_like, optional
        The trial-invariant ``d`` of ``y = G u + d`` (default 0).
    max_power : int, default 2000
        Most trials searched for the peak of the transient growth.
    n_freq : int, default 2048
        Frequency grid of the frequency bound.

    Returns
    -------
    ConvergenceReport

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
    """
    _check_lifted(G)
    if not isinstance(law, Law):
        raise TypeError(f"law must be an ilc update law (UpdateLaw, NormOptimal), got "
                        f"{type(law).__name__}")
    bound = law.bind(G)
    Au, Be = bound.affine()
    Gm = G.matrix
    T = Au - Be @ Gm
    rho = spectral_radius(T, G.n_inputs)
    monotone = float(np.linalg.norm(T, 2))

    if bound.input_identity:
        E = np.eye(Gm.shape[0]) - Gm @ Be
    elif Gm.shape[0] == Gm.shape[1]:
        lu = sla.lu_factor(Gm)
        E = sla.lu_solve(lu, (Gm @ T).T, trans=1).T  # (G T) G⁻¹
    else:
        E = None
    error_bound = None if E is None else float(np.linalg.norm(E, 2))
    fb = frequency_bound(G, law, n_freq)

    stable = rho < 1.0
    decisive = error_bound if error_bound is not None else monotone
    if not stable:
        verdict, growth, peak, exact = DIVERGENT, np.inf, 0, True
    elif decisive < 1.0:
        verdict, growth, peak, exact = MONOTONE, 1.0, 0, True
    else:
        verdict = ASYMPTOTIC
        growth, peak, exact = transient_growth(E if E is not None else T, max_power,
                                                block=G.n_outputs if E is not None else G.n_inputs)

    e_inf = None
    if reference is not None:
        r2, was_1d = as_signal(reference, "reference", G.n_outputs, G.N)
        if disturbance is not None:
            d2, _ = as_signal(disturbance, "disturbance", G.n_outputs, G.N)
            r2 = r2 - d2
        if stable:
            rv = r2.T.reshape(-1)
            u_inf = np.linalg.solve(np.eye(T.shape[0]) - T, Be @ rv)
            e_inf = restore_shape((rv - Gm @ u_inf).reshape(G.N, G.n_outputs).T, was_1d)

    return ConvergenceReport(
        spectral_radius=rho,
        monotone_bound=monotone,
        error_monotone_bound=error_bound,
        frequency_bound=fb,
        transient_growth=float(growth),
        transient_peak=int(peak),
        transient_exact=bool(exact),
        converged_error=e_inf,
        verdict=verdict,
        _details={"T": T, "E": E},
    )


# -- gain intervals --------------------------------------------------------------------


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


def gain_interval(G, operator_family, *, direction=None, tol: float = 1e-10) -> GainInterval:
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
    _check_lifted(G)
    try:
        family = _FAMILIES[operator_family.lower() if isinstance(operator_family, str)
                           else operator_family]
    except (KeyError, TypeError):
        raise ValueError(
            f"operator_family must be 'p', 'd', ilc.PType or ilc.DType, got {operator_family!r}"
        ) from None
    nu, ny = G.n_inputs, G.n_outputs
    G0 = _gain_matrix(1.0 if direction is None else as_array(direction, "direction", ndim=2),
                      "direction", nu, ny)
    if nu != ny:
        raise DimensionError(f"gain_interval needs a square plant, got {ny} outputs and {nu} "
                             "inputs")
    Gm = G.matrix
    hr = Gm[:ny, :nu]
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

    L0 = (PType if family == "p" else DType)(G0).matrix(G)
    M = Gm @ L0
    eye = np.eye(M.shape[0])

    def norm(g):
        return float(np.linalg.norm(eye - g * M, 2))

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


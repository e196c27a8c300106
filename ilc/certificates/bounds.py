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

Two paths compute them (``method=`` of :func:`convergence`):

* ``"dense"``: from the dense lifted matrices, the reference, O(N³); exact
  spectral radius for block lower-triangular iterations, SVD norms, powers of
  ``E`` for the transient growth (proven maximum, see :func:`transient_growth`);
* ``"iterative"``: matrix-free, O(N) per operator product, for long trials
  (:mod:`ilc.certificates.matrix_free`): diagonal blocks or Arnoldi for ``ρ``, Lanczos for the
  norms (tolerance :data:`~ilc.certificates.matrix_free.NORM_RTOL`), a lower estimate of the
  transient growth (``transient_exact = False``), GMRES for ``e_∞``;
* ``"auto"`` (default): dense while ``N * max(nu, ny) <=``
  :data:`~ilc.core.lifted.DENSE_AUTO_MAX` (1500), iterative beyond.

The frequency bound is the same on both paths (python-control frequency
responses, independent of ``N``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ilc._validate import DimensionError, as_array, as_signal
from ilc.certificates import matrix_free
from ilc.certificates.frequency import frequency_bound
from ilc.core.laws.base import Law, iteration_operator
from ilc.core.lifted import DENSE_AUTO_MAX
from ilc.core.operators.base import check_lifted
from ilc.core.signals import restore_shape

__all__ = [
    "ASYMPTOTIC",
    "CONVERGENCE_METHODS",
    "DIVERGENT",
    "MONOTONE",
    "ConvergenceReport",
    "convergence",
    "spectral_radius",
    "transient_growth",
]

#: The ``method`` values of :func:`convergence`.
CONVERGENCE_METHODS = ("auto", "dense", "iterative")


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
        trial if ``< 1``.  For a plant with more outputs than inputs it is the norm
        on ``range(G)``, where ``e_k − e_∞ = G (u_∞ − u_k)`` always lies (dense path;
        ``None`` when ``A_u ≠ I`` and ``G`` is wide; on the
        iterative path also when ``A_u ≠ I`` and ``G`` has no stable causal
        inverse — non-minimum phase or singular ``h_r`` — since ``E = G T G⁻¹``
        needs ``G⁻¹``; the verdict then uses ``monotone_bound``).
    frequency_bound : float or None
        ``sup_ω σ_max(T(e^{jω}))``; ``None`` when the plant or an operator is not LTI.
    transient_growth : float
        ``max_{k ≥ 0} ‖E^k‖₂`` (``‖T^k‖₂`` when ``E`` is unavailable); 1 for a
        monotone law, ``inf`` for a divergent one.
    transient_peak : int
        The trial ``k`` at which that maximum occurs.
    transient_exact : bool
        False if the search for the maximum stopped at ``max_power`` trials before
        it was proven, or on the iterative path, whose value is a lower estimate
        attained by actual vectors (see :mod:`ilc.certificates.matrix_free`); then
        ``transient_growth`` is a lower bound.
    converged_error : numpy.ndarray or None
        ``e_∞`` for the reference given (``None`` without a reference, when
        divergent, or on the iterative path when GMRES does not converge).
    verdict : str
        :data:`MONOTONE` (``ρ < 1`` and the error bound ``< 1``), :data:`ASYMPTOTIC`
        (``ρ < 1``, errors may grow first by up to ``transient_growth``) or
        :data:`DIVERGENT` (``ρ ≥ 1``: the error does not converge for every
        initial input).
    method : str
        ``"dense"`` or ``"iterative"``: how the numbers were computed.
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
    def method(self) -> str:
        """``"dense"`` or ``"iterative"``: the path that computed the report."""
        return self._details.get("method", "dense")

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


def convergence(G, law: Law, reference=None, *, disturbance=None, max_power: int = 2000,
                n_freq: int = 2048, method: str = "auto",
                operating_input=None) -> ConvergenceReport:
    """Convergence certificate of ``law`` on the lifted plant ``G``.

    Parameters
    ----------
    G : LiftedSystem, LiftedMatrix or nonlinear trial map
        The (true) plant over one trial.  A nonlinear trial map (with a
        ``linearize(u)`` method, such as :class:`~ilc.NonlinearTrial` and
        :class:`~ilc.ArmTrial`) is linearised along the trial of
        ``operating_input``: the report is then *local*, the rate of the
        learning iteration near that input (a learned fixed point).
    law : Law
        The update law (its operators may use a model that differs from ``G``).
        A nonlinear law (with a ``linearized(trial, u)`` method, such as
        :class:`~ilc.NewtonILC`) is linearised at ``operating_input`` too.
    reference : array_like, optional
        ``y_d`` on the output window ``(ny, N)``; gives ``converged_error``.
    disturbance : array_like, optional
        The trial-invariant ``d`` of ``y = G u + d`` (default 0).
    max_power : int, default 2000
        Most trials searched for the peak of the transient growth.
    n_freq : int, default 2048
        Frequency grid of the frequency bound.
    method : {"auto", "dense", "iterative"}, default "auto"
        ``"dense"``: dense lifted matrices (the reference); ``"iterative"``:
        matrix-free, O(N) per product (:mod:`ilc.certificates.matrix_free`); ``"auto"``: dense
        while ``N * max(nu, ny) <=`` :data:`~ilc.core.lifted.DENSE_AUTO_MAX`.
    operating_input : array_like, optional
        ``(nu, N)``: the input at which a nonlinear ``G`` (and law) is linearised;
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
    """
    if not isinstance(law, Law):
        raise TypeError(f"law must be an ilc update law (UpdateLaw, NormOptimal), got "
                        f"{type(law).__name__}")
    G, law = _local(G, law, operating_input)
    check_lifted(G)
    if method not in CONVERGENCE_METHODS:
        raise ValueError(f"method must be 'auto', 'dense' or 'iterative', got {method!r}")
    if method == "auto":
        method = "dense" if G.lifted_dimension <= DENSE_AUTO_MAX else "iterative"
    r2 = was_1d = None
    if reference is not None:
        r2, was_1d = as_signal(reference, "reference", G.n_outputs, G.N)
        if disturbance is not None:
            d2, _ = as_signal(disturbance, "disturbance", G.n_outputs, G.N)
            r2 = r2 - d2
    bound = law.bind(G)
    if method == "dense":
        parts = _dense_parts(G, bound, max_power)
    else:
        parts = _iterative_parts(G, bound, max_power)
    rho, monotone, error_bound, growth, peak, exact, details = parts
    fb = frequency_bound(G, law, n_freq)

    stable = rho < 1.0
    decisive = error_bound if error_bound is not None else monotone
    verdict = DIVERGENT if not stable else MONOTONE if decisive < 1.0 else ASYMPTOTIC

    e_inf = None
    if r2 is not None and stable:
        if method == "dense":
            T, Be = details["T"], details["Be"]
            rv = r2.T.reshape(-1)
            u_inf = np.linalg.solve(np.eye(T.shape[0]) - T, Be @ rv)
            e2 = (rv - G.matrix @ u_inf).reshape(G.N, G.n_outputs).T
        else:
            e2, details["converged_error_method"] = matrix_free.converged_error_matrix_free(
                G, bound, details["T"], r2)
        e_inf = None if e2 is None else restore_shape(e2, was_1d)
    details.pop("Be", None)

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
        _details=details,
    )


def _local(G, law, operating_input):
    """A nonlinear trial map (and law) linearised at ``operating_input``."""
    nonlinear = callable(getattr(G, "linearize", None))
    if not nonlinear:
        if operating_input is not None:
            raise ValueError("operating_input is only for a nonlinear trial map (with a "
                             f"linearize method); G is a {type(G).__name__}")
        return G, law
    if operating_input is None:
        raise ValueError(f"operating_input must be given to certify the nonlinear trial map "
                         f"{type(G).__name__}: the input at which it is linearised")
    lin = getattr(law, "linearized", None)
    return G.linearize(operating_input), (law if lin is None else lin(G, operating_input))


def _verdict_growth(rho, decisive, transient):
    """``(growth, peak, exact)``: ``inf`` if divergent, 1 if monotone, else ``transient()``."""
    if not rho < 1.0:
        return np.inf, 0, True
    if decisive < 1.0:
        return 1.0, 0, True
    return transient()


def _dense_parts(G, bound, max_power):
    Au, Be = bound.affine()
    Gm = G.matrix
    T = Au - Be @ Gm
    rho = spectral_radius(T, G.n_inputs)
    monotone = float(np.linalg.norm(T, 2))
    block = G.n_outputs
    if Gm.shape[0] > Gm.shape[1]:
        # More outputs than inputs: e_k − e_∞ = G (u_∞ − u_k) stays in range(G).  With
        # G = U R (reduced QR) the error iteration there is R T R⁻¹ in U's coordinates
        # (I − R B_e U when A_u = I), whose 2-norm is that of E on range(G).
        U, R = np.linalg.qr(Gm)
        if bound.input_identity:
            E = np.eye(R.shape[0]) - R @ Be @ U
        else:
            E = sla.solve_triangular(R, (R @ T).T, trans="T").T
        block = 1
    elif bound.input_identity:
        E = np.eye(Gm.shape[0]) - Gm @ Be
    elif Gm.shape[0] == Gm.shape[1]:
        lu = sla.lu_factor(Gm)
        E = sla.lu_solve(lu, (Gm @ T).T, trans=1).T  # (G T) G⁻¹
    else:
        E = None
    error_bound = None if E is None else float(np.linalg.norm(E, 2))
    decisive = error_bound if error_bound is not None else monotone
    growth, peak, exact = _verdict_growth(
        rho, decisive,
        lambda: transient_growth(E if E is not None else T, max_power,
                                 block=block if E is not None else G.n_inputs))
    return rho, monotone, error_bound, growth, peak, exact, {
        "method": "dense", "T": T, "E": E, "Be": Be}


def _iterative_parts(G, bound, max_power):
    T = iteration_operator(G, bound)
    monotone = matrix_free.operator_norm(T)
    rho, rho_how = matrix_free.spectral_radius_matrix_free(G, bound, T, monotone)
    E, e_how = matrix_free.error_operator(G, bound, T)
    error_bound = None if E is None else matrix_free.operator_norm(E)
    decisive = error_bound if error_bound is not None else monotone
    X = E if E is not None else T

    def transient():
        starts = [matrix_free.top_singular_vector(X),
                  np.random.default_rng(1).standard_normal(X.shape[0])]
        return matrix_free.transient_growth_matrix_free(X, max_power, starts)

    growth, peak, exact = _verdict_growth(rho, decisive, transient)
    return rho, monotone, error_bound, growth, peak, exact, {
        "method": "iterative", "T": T, "E": E, "spectral_radius_method": rho_how,
        "error_iteration": e_how}

"""Learning operators ``L`` and Q filters, in lifted form and matrix-free.

Every operator is a small frozen dataclass with one job.  Applied to a trial
it needs the trial's :class:`~ilc.lifted.LiftedSystem` ``G`` (for ``N``, the
sample time, the window's delay and the signal sizes); ``op.bind(G)``
precomputes what the operator needs for that ``G`` once and caches it, so the
per-trial application costs only the application.  For a given ``G`` each
operator offers

* ``op.apply(G, x)``: the matrix-free application to a signal ``(n, N)``;
* ``op.matrix(G)``: its dense lifted matrix (time-major), the reference;
* ``op.frequency_response(G, omega)``: its frequency response ``(n_out, n_in, W)``
  when it is LTI (as ``N`` grows), else ``None``.

Learning operators map the error window ``e`` (``ny`` signals) to an input
correction (``nu`` signals):

* :class:`PType`, :class:`DType`, :class:`PDType`: Arimoto-style P, D and PD
  learning on the shifted window;
* :class:`ModelInverse`: the model-based operator ``L = gain * Ĝ⁻¹`` of a model
  that may differ from the plant;
* :class:`Gradient`: ``L = step * Ĝᵀ``, applied by the adjoint;
* :class:`LTIFilter`: any python-control LTI system, causal or zero-phase.

Q filters map an input to an input: :class:`ZeroPhaseLowPass` (forward–backward
Butterworth) and :class:`LTIFilter`; ``Q=None`` in a law is the identity.
"""

from __future__ import annotations

import numbers
import warnings
import weakref
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

from .lifted import LiftedMatrix, LiftedSystem, _block_toeplitz, _BlockedRecursion
from .signals import DimensionError, IllConditionedWarning, as_array, as_signal, restore_shape

__all__ = [
    "COND_WARN",
    "DType",
    "Gradient",
    "LTIFilter",
    "ModelInverse",
    "Operator",
    "PDType",
    "PType",
    "ZeroPhaseLowPass",
]

#: Condition number of a model's lifted matrix above which :class:`ModelInverse`
#: warns with :class:`~ilc.signals.IllConditionedWarning`.
COND_WARN = 1e10

#: Largest lifted dimension for which a condition number is computed densely.
_COND_DENSE_MAX = 1500


def _lti_frequency_response(plant, omega, dt) -> np.ndarray:
    """``H(e^{j ω dt})`` of a discrete python-control system, ``(ny, nu, W)``."""
    w = omega * dt if plant.dt is True else omega  # python-control takes dt=True as 1
    resp = ct.frequency_response(plant, w)
    return np.asarray(resp.complex).reshape(plant.noutputs, plant.ninputs, len(omega))


_TRIAL_ATTRIBUTES = ("N", "dt", "delay", "n_inputs", "n_outputs")


def _check_lifted(G, name: str = "G"):
    """``G`` must be a lifted map: a LiftedSystem or a LiftedMatrix."""
    if not isinstance(G, LiftedSystem | LiftedMatrix):
        raise TypeError(
            f"{name} must be an ilc.LiftedSystem or ilc.LiftedMatrix, got {type(G).__name__}"
        )
    return G


def _check_trial(G, name: str = "G"):
    """``G`` must describe a trial: ``N``, ``dt``, ``delay``, ``n_inputs``, ``n_outputs``.

    Lifted maps do, and so does any trial map that carries those attributes (such
    as :class:`~ilc.arm_trial.ArmTrial`); operators that need no plant matrix bind
    to any of them.
    """
    if isinstance(G, LiftedSystem | LiftedMatrix):
        return G
    missing = [a for a in _TRIAL_ATTRIBUTES if not hasattr(G, a)]
    if missing:
        raise TypeError(
            f"{name} must be an ilc.LiftedSystem, an ilc.LiftedMatrix or a trial map with the "
            f"attributes {', '.join(_TRIAL_ATTRIBUTES)}; {type(G).__name__} lacks "
            f"{', '.join(missing)}"
        )
    return G


def _trial_shape(G) -> tuple[int, int]:
    return (G.N * G.n_outputs, G.N * G.n_inputs)


class _Bindable:
    """Caches per-``G`` precomputations of a frozen dataclass (not public)."""

    def bind(self, G):
        """Precompute this object for the trial ``G`` (cached per ``G``).

        ``G`` is a :class:`~ilc.LiftedSystem`, a :class:`~ilc.LiftedMatrix` or a
        trial map with ``N``, ``dt``, ``delay``, ``n_inputs`` and ``n_outputs``.
        """
        _check_trial(G)
        cache = self.__dict__.get("_bindings")
        if cache is None:
            cache = weakref.WeakKeyDictionary()
            object.__setattr__(self, "_bindings", cache)
        bound = cache.get(G)
        if bound is None:
            bound = self._bind(G)
            cache[G] = bound
        return bound

    def _bind(self, G):  # pragma: no cover - abstract
        raise NotImplementedError


class _Bound:
    """An operator bound to one lifted system: sizes, apply, matrix, frequency response."""

    n_in: int
    n_out: int
    #: True when ``matrix`` is exactly block lower triangular (a causal operator).
    causal: bool = False

    def apply(self, x: np.ndarray) -> np.ndarray:  # (n_in, N) -> (n_out, N)
        raise NotImplementedError  # pragma: no cover

    def matrix(self) -> np.ndarray:
        raise NotImplementedError  # pragma: no cover

    def frequency_response(self, omega: np.ndarray) -> np.ndarray | None:
        return None


class Operator(_Bindable):
    """Base class of learning operators and Q filters.

    Subclasses implement ``_bind(G)`` returning an object with ``n_in``,
    ``n_out``, ``apply``, ``matrix`` and ``frequency_response``.
    """

    def apply(self, G, x, *, name: str = "x") -> np.ndarray:
        """Apply the operator to a signal ``x`` shaped ``(n_in, N)`` of the trial ``G``.

        A 1-D ``x`` (one signal) gives a 1-D result when the output is one signal.
        """
        b = self.bind(G)
        x2, was_1d = as_signal(x, name, b.n_in, G.N)
        return restore_shape(b.apply(x2), was_1d)

    def matrix(self, G) -> np.ndarray:
        """Dense lifted matrix ``(N*n_out, N*n_in)``, time-major."""
        return self.bind(G).matrix()

    def frequency_response(self, G, omega) -> np.ndarray | None:
        """Frequency response ``(n_out, n_in, len(omega))``, or ``None`` if not LTI."""
        omega = as_array(omega, "omega", ndim=1)
        return self.bind(G).frequency_response(omega)


# -- gains ---------------------------------------------------------------------------


def _gain_value(gain, name: str):
    """Validate a gain at construction: a finite scalar or a finite 2-D matrix."""
    if isinstance(gain, numbers.Number) and not isinstance(gain, bool):
        if isinstance(gain, complex) or not np.isfinite(gain):
            raise ValueError(f"{name} must be a finite real number or matrix, got {gain!r}")
        return float(gain)
    arr = as_array(gain, name, ndim=(0, 2))
    return float(arr) if arr.ndim == 0 else arr


def _gain_matrix(gain, name: str, n_out: int, n_in: int) -> np.ndarray:
    """The gain as an ``(n_out, n_in)`` matrix for a given trial."""
    if np.ndim(gain) == 0:
        if n_out != n_in:
            raise DimensionError(
                f"a scalar {name} needs as many plant inputs as outputs; this plant has "
                f"{n_out} inputs and {n_in} outputs: give {name} as a ({n_out}, {n_in}) matrix"
            )
        return float(gain) * np.eye(n_in)
    gain = np.asarray(gain)
    if gain.shape != (n_out, n_in):
        raise DimensionError(
            f"{name} must have shape ({n_out}, {n_in}) (inputs x outputs) for this plant, "
            f"got {gain.shape}"
        )
    return gain


class _PDBound(_Bound):
    """``Δu(t) = Kp e(t) + Kd (e(t) − e(t−1)) / dt`` on the window, ``e(−1) = 0``."""

    causal = True

    def __init__(self, Kp, Kd, G):
        self.Kp, self.Kd, self.dt, self.N = Kp, Kd, G.dt, G.N
        self.n_out, self.n_in = Kp.shape

    def apply(self, e):
        de = np.diff(e, axis=1, prepend=0.0) / self.dt
        return self.Kp @ e + self.Kd @ de

    def matrix(self):
        N = self.N
        D = (np.eye(N) - np.eye(N, k=-1)) / self.dt
        return np.kron(np.eye(N), self.Kp) + np.kron(D, self.Kd)

    def frequency_response(self, omega):
        d = (1.0 - np.exp(-1j * omega * self.dt)) / self.dt
        return self.Kp[:, :, None] + self.Kd[:, :, None] * d[None, None, :]


@dataclass(frozen=True, eq=False)
class PType(Operator):
    """Arimoto P-type learning: ``Δu(t) = Γ e(t)`` on the shifted window.

    With ``Q = I`` the learning iteration ``I − Γ G`` is lower triangular, so it
    is asymptotically stable iff every eigenvalue of ``I − Γ h_r`` lies inside the
    unit circle (for SISO: ``|1 − Γ h_r| < 1``), however large its transient growth;
    :func:`ilc.gain_interval` gives the interval in closed form.

    Parameters
    ----------
    gain : float or array_like
        ``Γ``: a scalar (square plants) or an ``(nu, ny)`` matrix.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> G = LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 0.1), N=3)
    >>> PType(0.5).apply(G, np.array([1.0, 2.0, 4.0]))
    array([0.5, 1. , 2. ])
    """

    gain: Any = 1.0

    def __post_init__(self):
        object.__setattr__(self, "gain", _gain_value(self.gain, "gain"))

    def _bind(self, G):
        K = _gain_matrix(self.gain, "gain", G.n_inputs, G.n_outputs)
        return _PDBound(K, np.zeros_like(K), G)


@dataclass(frozen=True, eq=False)
class DType(Operator):
    """Arimoto D-type learning: ``Δu(t) = Γ (e(t) − e(t−1)) / dt`` on the shifted window.

    Window index ``t`` is plant time ``r + t``, so with ``r = 1`` this is
    ``Γ (e(τ+1) − e(τ)) / dt`` in plant time ``τ``: the discrete derivative of the
    error that the input ``u(τ)`` influences first.  The error before the window
    is taken as zero (Arimoto's identical initial condition), so the lifted
    operator ``Γ (I − S) / dt`` is causal and the iteration's diagonal is
    ``I − Γ h_r / dt``.

    Parameters
    ----------
    gain : float or array_like
        ``Γ``: a scalar (square plants) or an ``(nu, ny)`` matrix.
    """

    gain: Any = 1.0

    def __post_init__(self):
        object.__setattr__(self, "gain", _gain_value(self.gain, "gain"))

    def _bind(self, G):
        K = _gain_matrix(self.gain, "gain", G.n_inputs, G.n_outputs)
        return _PDBound(np.zeros_like(K), K, G)


@dataclass(frozen=True, eq=False)
class PDType(Operator):
    """PD-type learning: ``Δu(t) = Kp e(t) + Kd (e(t) − e(t−1)) / dt``.

    See :class:`PType` and :class:`DType`; the iteration's diagonal is
    ``I − (Kp + Kd / dt) h_r``.

    Parameters
    ----------
    kp, kd : float or array_like
        Scalars (square plants) or ``(nu, ny)`` matrices.
    """

    kp: Any = 1.0
    kd: Any = 0.0

    def __post_init__(self):
        object.__setattr__(self, "kp", _gain_value(self.kp, "kp"))
        object.__setattr__(self, "kd", _gain_value(self.kd, "kd"))

    def _bind(self, G):
        Kp = _gain_matrix(self.kp, "kp", G.n_inputs, G.n_outputs)
        Kd = _gain_matrix(self.kd, "kd", G.n_inputs, G.n_outputs)
        return _PDBound(Kp, Kd, G)


# -- model-based operators -------------------------------------------------------------


def _lift_model(model, G, name="model"):
    """The model lifted on the window of ``G`` (same N and delay)."""
    if isinstance(model, LiftedMatrix):
        if model.shape != _trial_shape(G):
            raise DimensionError(
                f"{name} has lifted shape {model.shape}, the trial needs {_trial_shape(G)}"
            )
        return model
    if isinstance(G, LiftedSystem):
        return G.lifted_like(model)
    lifted = model if isinstance(model, LiftedSystem) else LiftedSystem(model, G.N, delay=G.delay)
    if lifted.shape != _trial_shape(G):
        raise DimensionError(
            f"{name} has lifted shape {lifted.shape}, the trial needs {_trial_shape(G)}"
        )
    return lifted


def _check_model(model, name="model"):
    if not isinstance(model, LiftedSystem | LiftedMatrix | ct.LTI):
        raise TypeError(
            f"{name} must be a python-control LTI system, an ilc.LiftedSystem or an "
            f"ilc.LiftedMatrix, got {type(model).__name__}"
        )
    return model


def _toeplitz_inverse_markov(h: np.ndarray) -> np.ndarray:
    """Blocks ``g_k`` of the inverse of the block lower-triangular Toeplitz of ``h``."""
    N = h.shape[0]
    h0inv = np.linalg.inv(h[0])
    g = np.empty_like(h)
    g[0] = h0inv
    for k in range(1, N):
        acc = np.einsum("jab,jbc->ac", h[1 : k + 1], g[k - 1 :: -1][:k])
        g[k] = -h0inv @ acc
    return g


class _DenseBound(_Bound):
    def __init__(self, M, n_in, n_out, apply_fn=None, freq_fn=None, causal=False):
        self._M, self.n_in, self.n_out = M, n_in, n_out
        self._apply_fn, self._freq_fn, self.causal = apply_fn, freq_fn, causal

    def apply(self, x):
        if self._apply_fn is not None:
            return self._apply_fn(x)
        N = x.shape[1]
        return (self.matrix() @ x.T.reshape(-1)).reshape(N, self.n_out).T

    def matrix(self):
        if callable(self._M):
            self._M = self._M()
        return self._M

    def frequency_response(self, omega):
        return None if self._freq_fn is None else self._freq_fn(omega)


@dataclass(frozen=True, eq=False)
class ModelInverse(Operator):
    """The model-based operator ``L = gain * Ĝ⁻¹`` (Atkeson et al., 1988).

    The internal model ``Ĝ`` of the controlled system turns the error into a
    command correction; it may differ from the true plant, and the better it is
    the faster learning converges: with the true plant ``G = (1 + δ) Ĝ`` the
    error shrinks by ``|1 − gain (1 + δ)|`` per trial.

    Parameters
    ----------
    model : control.LTI, LiftedSystem or LiftedMatrix
        The model.  An LTI model is lifted on the trial's window (same ``N`` and
        delay as the plant).
    gain : float, default 1
        Learning gain; ``gain = 1`` with an exact model converges in one trial.
    regularization : float, default 0
        ``λ ≥ 0``.  With ``λ > 0`` the Tikhonov-regularised inverse
        ``(ĜᵀĜ + λ I)⁻¹ Ĝᵀ`` is used; with ``λ = 0`` the exact inverse (or the
        Moore–Penrose pseudo-inverse for a non-square model).

    Notes
    -----
    For a square LTI model whose shifted inverse ``(z^r Ĝ(z))⁻¹`` is stable
    (minimum phase) the inverse is applied in O(N) by running the inverse
    system.  Otherwise it is applied through the dense lifted inverse.  A
    non-minimum-phase model makes the lifted matrix ill-conditioned for long
    trials (its inverse grows like ``|z_max|^N``); when the condition number
    exceeds :data:`COND_WARN` an :class:`~ilc.signals.IllConditionedWarning`
    suggests ``regularization``.  The frequency response is ``None`` for the
    unregularised inverse of a non-minimum-phase or time-varying model.
    """

    model: Any
    gain: float = 1.0
    regularization: float = 0.0

    def __post_init__(self):
        _check_model(self.model)
        object.__setattr__(self, "gain", _gain_scalar(self.gain, "gain"))
        lam = _gain_scalar(self.regularization, "regularization")
        if lam < 0:
            raise ValueError(f"regularization must be >= 0, got {lam!r}")
        object.__setattr__(self, "regularization", lam)

    def _bind(self, G):
        Gh = _lift_model(self.model, G)
        n_in, n_out = Gh.n_outputs, Gh.n_inputs
        g, lam = self.gain, self.regularization
        lti = isinstance(Gh, LiftedSystem)

        if lam > 0:
            Gm = Gh.matrix
            n = Gm.shape[1]
            cho = sla.cho_factor(Gm.T @ Gm + lam * np.eye(n))
            N = G.N

            def apply_reg(e):
                rhs = Gh._adjoint2d(e).T.reshape(-1)
                return g * sla.cho_solve(cho, rhs).reshape(N, n_out).T

            def freq_reg(omega):
                H = Gh.frequency_response(omega).transpose(2, 0, 1)
                Hh = H.conj().transpose(0, 2, 1)
                R = np.linalg.solve(Hh @ H + lam * np.eye(n_out), Hh)
                return g * R.transpose(1, 2, 0)

            return _DenseBound(
                lambda: g * sla.cho_solve(cho, Gm.T), n_in, n_out, apply_reg,
                freq_reg if lti else None,
            )

        if n_in != n_out:
            Gm = Gh.matrix
            P = np.linalg.pinv(Gm)
            return _DenseBound(g * P, n_in, n_out)

        if lti:
            h0 = Gh.markov[0]
            if np.linalg.cond(h0) > 1e12:
                _warn_cond(np.inf, "its first Markov parameter h_r is singular")
                return _DenseBound(g * np.linalg.pinv(Gh.matrix), n_in, n_out)
            inv = _inverse_system(Gh)
            poles = np.linalg.eigvals(inv[0]) if inv[0].size else np.zeros(0)
            minimum_phase = poles.size == 0 or np.max(np.abs(poles)) < 1.0

            def matrix():
                return g * _block_toeplitz(_toeplitz_inverse_markov(Gh.markov), Gh.shape)

            if minimum_phase:
                rec = _BlockedRecursion(*inv)

                def freq_inv(omega):
                    H = Gh.frequency_response(omega).transpose(2, 0, 1)
                    return g * np.linalg.inv(H).transpose(1, 2, 0)

                _maybe_warn_dense_cond(Gh)
                return _DenseBound(matrix, n_in, n_out, lambda e: g * rec.run(e), freq_inv,
                                   causal=True)
            M = matrix()
            _maybe_warn_dense_cond(Gh, reason="the model is non-minimum phase")
            return _DenseBound(M, n_in, n_out, causal=True)

        Gm = Gh.matrix
        cond = np.linalg.cond(Gm)
        if cond > COND_WARN:
            _warn_cond(cond, "")
        lu = sla.lu_factor(Gm)
        N = G.N
        return _DenseBound(
            lambda: g * sla.lu_solve(lu, np.eye(Gm.shape[0])), n_in, n_out,
            lambda e: g * sla.lu_solve(lu, e.T.reshape(-1)).reshape(N, n_out).T,
        )


def _gain_scalar(value, name):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


def _warn_cond(cond, reason):
    why = f" ({reason})" if reason else ""
    warnings.warn(
        f"the model's lifted matrix is ill-conditioned (condition number {cond:.3g}){why}; "
        "its inverse amplifies noise and model error: consider ModelInverse(..., "
        "regularization=λ > 0) or a shorter trial",
        IllConditionedWarning,
        stacklevel=5,
    )


def _maybe_warn_dense_cond(Gh, reason=""):
    if max(Gh.shape) <= _COND_DENSE_MAX:
        cond = np.linalg.cond(Gh.matrix)
        if cond > COND_WARN:
            _warn_cond(cond, reason)
    elif reason:
        _warn_cond(np.inf, reason + "; its lifted inverse grows exponentially with N")


def _inverse_system(Gh: LiftedSystem):
    """State-space matrices of ``(z^r Ĝ(z))⁻¹`` (square models with invertible ``h_r``)."""
    A, B, C = Gh._A, Gh._B, Gh._C
    r = Gh.delay
    Cr = C @ np.linalg.matrix_power(A, r)
    h0inv = np.linalg.inv(Gh.markov[0])
    return (A - B @ h0inv @ Cr, B @ h0inv, -h0inv @ Cr, h0inv)


@dataclass(frozen=True, eq=False)
class Gradient(Operator):
    """Gradient (steepest-descent) learning: ``L = step * Ĝᵀ``, applied by the adjoint.

    Each update is a step of size ``step`` along ``−∇ ½‖e‖²`` predicted with the
    model.  With an exact model it is monotone for ``0 < step < 2 / ‖Ĝ‖²``.

    Parameters
    ----------
    model : control.LTI, LiftedSystem or LiftedMatrix
        The model; an LTI model is lifted on the trial's window.
    step : float
        Step size.
    """

    model: Any
    step: float = 1.0

    def __post_init__(self):
        _check_model(self.model)
        object.__setattr__(self, "step", _gain_scalar(self.step, "step"))

    def _bind(self, G):
        Gh = _lift_model(self.model, G)
        s = self.step

        def freq(omega):
            return s * Gh.frequency_response(omega).conj().transpose(1, 0, 2)

        return _DenseBound(
            lambda: s * Gh.matrix.T, Gh.n_outputs, Gh.n_inputs,
            lambda e: s * Gh._adjoint2d(e),
            freq if isinstance(Gh, LiftedSystem) else None,
        )


# -- filters ------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ZeroPhaseLowPass(Operator):
    """Zero-phase low-pass Q filter: forward–backward Butterworth on every signal.

    As the 8 Hz filtering of the learning data in Atkeson et al. (1988): the
    forward and backward passes cancel each other's phase, and the magnitude
    response is ``|H(e^{jω})|²`` of a Butterworth filter of ``order``.  Edges
    use odd padding (:func:`scipy.signal.sosfiltfilt`).

    Parameters
    ----------
    cutoff_hz : float
        Cutoff frequency (Hz) of the Butterworth design; below the Nyquist frequency.
    order : int, default 2
        Butterworth order of each pass.
    """

    cutoff_hz: float
    order: int = 2

    def __post_init__(self):
        c = _gain_scalar(self.cutoff_hz, "cutoff_hz")
        if c <= 0:
            raise ValueError(f"cutoff_hz must be positive, got {c!r}")
        object.__setattr__(self, "cutoff_hz", c)
        if not isinstance(self.order, numbers.Integral) or self.order < 1:
            raise ValueError(f"order must be a positive integer, got {self.order!r}")

    def sos(self, dt: float) -> np.ndarray:
        """Second-order sections of one pass for sample time ``dt``."""
        nyquist = 0.5 / dt
        if self.cutoff_hz >= nyquist:
            raise ValueError(
                f"cutoff_hz = {self.cutoff_hz:g} Hz must be below the Nyquist frequency "
                f"{nyquist:g} Hz of the sample time dt = {dt:g} s"
            )
        return sig.butter(self.order, self.cutoff_hz, fs=1.0 / dt, output="sos")

    def filter(self, x, dt: float) -> np.ndarray:
        """Filter the rows of ``x`` ``(n, N)`` (or a 1-D signal) sampled at ``dt``."""
        x = as_array(x, "x", ndim=(1, 2))
        sos = self.sos(dt)
        N = x.shape[-1]
        default = 3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))
        return sig.sosfiltfilt(sos, x, axis=-1, padlen=min(default, N - 1))

    def _bind(self, G):
        dt, n, N = G.dt, G.n_inputs, G.N
        sos = self.sos(dt)
        this = self

        class _B(_Bound):
            n_in = n_out = n

            def apply(self, x):
                return this.filter(x, dt)

            def matrix(self):
                return np.kron(this.filter(np.eye(N), dt).T, np.eye(n))

            def frequency_response(self, omega):
                _, h = sig.sosfreqz(sos, worN=omega * dt)
                return (np.abs(h) ** 2)[None, None, :] * np.eye(n)[:, :, None]

        return _B()


@dataclass(frozen=True, eq=False)
class LTIFilter(Operator):
    """Any python-control LTI system as an operator (a Q filter or a learning filter).

    Parameters
    ----------
    system : control.LTI
        Discrete-time, with the trial's sample time (or unspecified, ``dt=True``).
    zero_phase : bool, default False
        Filter forward and then backward in time (``J F J F`` with ``J`` the time
        reversal): zero phase, magnitude ``|F|²``; needs a square system.

    Notes
    -----
    The causal filter starts from rest at the first sample of the window and is
    the block lower-triangular Toeplitz matrix of all its Markov parameters
    (including ``h_0 = D``).
    """

    system: Any
    zero_phase: bool = False

    def __post_init__(self):
        if not isinstance(self.system, ct.LTI):
            raise TypeError(f"system must be a python-control LTI system, got "
                            f"{type(self.system).__name__}")
        sys = ct.ss(self.system)
        if not ct.isdtime(sys, strict=True):
            raise ValueError(
                "system must be a discrete-time LTI filter; discretise it first, for example "
                "with control.c2d(system, dt)"
            )
        if self.zero_phase and sys.ninputs != sys.noutputs:
            raise DimensionError(
                f"a zero-phase LTIFilter needs a square system, got {sys.noutputs} outputs and "
                f"{sys.ninputs} inputs"
            )

    def _bind(self, G):
        dt = getattr(self.system, "dt", True)
        if dt is not True and not np.isclose(float(dt), G.dt, rtol=1e-9, atol=0):
            raise ValueError(f"system sample time {float(dt):g} differs from the trial's {G.dt:g}")
        F = LiftedSystem(self.system, G.N, delay=0)
        zp = self.zero_phase

        class _B(_Bound):
            n_in, n_out, causal = F.n_inputs, F.n_outputs, not zp

            def apply(self, x):
                y = F._apply2d(x)
                return F._apply2d(y[:, ::-1])[:, ::-1] if zp else y

            def matrix(self):
                M = F.matrix
                if not zp:
                    return M
                n, N = F.n_inputs, F.N
                J = np.kron(np.eye(N)[::-1], np.eye(n))
                return J @ M @ J @ M

            def frequency_response(self, omega):
                H = _lti_frequency_response(F.plant, omega, G.dt)
                if not zp:
                    return H
                Hc = H.conj().transpose(2, 0, 1)
                return (Hc @ H.transpose(2, 0, 1)).transpose(1, 2, 0)

        return _B()

"""Q filters and LTI operators: zero-phase low-pass and any python-control LTI filter.

Both are applied in O(N) by recursive filtering, and so are their transposes:

* :class:`ZeroPhaseLowPass` is :func:`scipy.signal.sosfiltfilt` with odd
  padding, a linear map ``x ↦ P J A₁ J A₁ E x`` (``E`` the odd extension, ``A₁``
  the forward pass including its initial state ``zi · ext[0]``, ``J`` time
  reversal, ``P`` the truncation).  Its lifted matrix is *not* symmetric near
  the edges; the transpose ``Eᵀ A₁ᵀ J A₁ᵀ J Pᵀ`` is applied term by term, with
  ``A₁ᵀ v = J F J v + e₀ (fᵀ v)`` (``F`` the zero-state filter, ``f`` the response
  to the unit initial state).
* :class:`LTIFilter` (causal): the transpose is the dual system run backward in
  time; the zero-phase ``J F J F`` has the transpose ``Fᵀ J Fᵀ J``.

Both names are re-exported by :mod:`ilc.core.operators`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.signal as sig

from ilc._typing import LTI, ArrayLike
from ilc._validate import (
    DimensionError,
    as_array,
    check_dense,
    choice,
    count,
    discrete_system,
    positive,
)
from ilc.core.lifted import LiftedSystem
from ilc.core.operators.base import Operator, _Bound, lti_frequency_response

__all__ = [
    "ZERO_PHASE_ORDERS",
    "LTIFilter",
    "ZeroPhaseLowPass",
]


#: The pass orders of a zero-phase :class:`LTIFilter`.
ZERO_PHASE_ORDERS = ("forward-backward", "backward-forward")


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

    Notes
    -----
    Application and transpose are O(N) (see the module docstring); the lifted
    matrix is built only on request.
    """

    cutoff_hz: float
    order: int = 2

    def __post_init__(self):
        object.__setattr__(self, "cutoff_hz", positive(self.cutoff_hz, "cutoff_hz"))
        object.__setattr__(self, "order", count(self.order, "order", minimum=1))

    def sos(self, dt: float) -> np.ndarray:
        """Second-order sections of one pass for sample time ``dt``."""
        dt = positive(dt, "dt")
        nyquist = 0.5 / dt
        if self.cutoff_hz >= nyquist:
            raise ValueError(
                f"cutoff_hz = {self.cutoff_hz:g} Hz must be below the Nyquist frequency "
                f"{nyquist:g} Hz of the sample time dt = {dt:g} s"
            )
        return sig.butter(self.order, self.cutoff_hz, fs=1.0 / dt, output="sos")

    @staticmethod
    def _padlen(sos, N: int) -> int:
        default = 3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))
        return min(default, N - 1)

    def filter(self, x: ArrayLike, dt: float) -> np.ndarray:
        """Filter the rows of ``x`` ``(n, N)`` (or a 1-D signal) sampled at ``dt``."""
        x = as_array(x, "x", ndim=(1, 2))
        sos = self.sos(dt)
        return sig.sosfiltfilt(sos, x, axis=-1, padlen=self._padlen(sos, x.shape[-1]))

    def filter_adjoint(self, w: ArrayLike, dt: float) -> np.ndarray:
        """The transpose of :meth:`filter` applied to the rows of ``w`` ``(n, N)``, in O(N)."""
        w = as_array(w, "w", ndim=(1, 2))
        sos = self.sos(dt)
        return _sosfiltfilt_transpose(sos, w, self._padlen(sos, w.shape[-1]))

    def _bind(self, G):
        dt, n, N = G.dt, G.n_inputs, G.N
        sos = self.sos(dt)
        this = self

        class _B(_Bound):
            n_in = n_out = n
            N = G.N
            _f = None

            def apply(self, x):
                # the sections designed once at binding, not per trial
                return sig.sosfiltfilt(sos, x, axis=-1, padlen=this._padlen(sos, x.shape[-1]))

            def apply_adjoint(self, y):
                p = this._padlen(sos, N)
                if self._f is None:
                    self._f = _unit_state_response(sos, N + 2 * p)
                return _sosfiltfilt_transpose(sos, y, p, self._f)

            def matrix(self):
                check_dense((N * n, N * n), "Q-filter matrix")
                return np.kron(this.filter(np.eye(N), dt).T, np.eye(n))

            def frequency_response(self, omega):
                _, h = sig.sosfreqz(sos, worN=omega * dt)
                return (np.abs(h) ** 2)[None, None, :] * np.eye(n)[:, :, None]

        return _B()


def _unit_state_response(sos, M: int) -> np.ndarray:
    """Response ``f`` of the cascade to its initial state ``sosfilt_zi``, up to ``M`` samples.

    It decays geometrically; it is cut where it falls below 1e-250 (the rest
    would only be subnormal numbers, which are slow to multiply).
    """
    f = np.zeros(0)
    L = 1024
    while True:  # grow the horizon until the response has decayed (or M is reached)
        L = min(L, M)
        f = sig.sosfilt(sos, np.zeros(L), zi=sig.sosfilt_zi(sos))[0]
        big = np.flatnonzero(np.abs(f) > 1e-250)
        if L == M or (big.size and big[-1] < L - 1):
            return f[: big[-1] + 1] if big.size else f[:0]
        L *= 4


def _sosfiltfilt_transpose(sos, w: np.ndarray, p: int, f=None) -> np.ndarray:
    """Transpose of ``sosfiltfilt(sos, ·, padtype='odd', padlen=p)`` along the last axis.

    ``f`` is :func:`_unit_state_response` for ``M = N + 2p`` samples (computed if omitted).
    """
    one = w.ndim == 1
    w2 = np.atleast_2d(w)
    n, N = w2.shape
    M = N + 2 * p
    f = _unit_state_response(sos, M) if f is None else f

    fr = np.ascontiguousarray(f[::-1])
    L = len(f)

    def a1_t_reversed(v):  # J (F + f e0ᵀ)ᵀ J v = F v + e_{M-1} (fᵀ J v)
        out = sig.sosfilt(sos, v, axis=-1)
        out[:, -1] += v[:, M - L :] @ fr
        return out

    z = np.zeros((n, M))
    z[:, p : p + N] = w2  # Pᵀ
    z = a1_t_reversed(z)  # J A₁ᵀ J: the transpose of the backward pass
    z = np.ascontiguousarray(z[:, ::-1])
    z = a1_t_reversed(z)[:, ::-1]  # A₁ᵀ = J (J A₁ᵀ J) J: the transpose of the forward pass
    x = z[:, p : p + N].copy()  # Eᵀ
    if p:
        x[:, 0] += 2.0 * z[:, :p].sum(axis=1)
        x[:, p:0:-1] -= z[:, :p]
        x[:, N - 1] += 2.0 * z[:, p + N :].sum(axis=1)
        x[:, N - 2 - np.arange(p)] -= z[:, p + N :]
    return x[0] if one else x


@dataclass(frozen=True, eq=False)
class LTIFilter(Operator):
    """Any python-control LTI system as an operator (a Q filter or a learning filter).

    Parameters
    ----------
    system : control.LTI
        Discrete-time, with the trial's sample time (or unspecified, ``dt=True``).
    zero_phase : {None, "forward-backward", "backward-forward"}, default None
        ``None``: the causal filter ``F``.  ``"forward-backward"``: filter forward,
        then backward in time (``J F J F`` with ``J`` the time reversal);
        ``"backward-forward"``: backward first (``F J F J``).  Both have zero
        phase and magnitude ``|F|²`` and need a square system; they differ at the
        ends of the trial: with a strictly proper ``F`` forward-backward zeroes
        the last sample and backward-forward the first one.  The booleans of
        earlier releases still work for now (``True`` is ``"forward-backward"``,
        ``False`` is ``None``) with a :class:`DeprecationWarning`.

    Notes
    -----
    The causal filter starts from rest at the first sample of the window and is
    the block lower-triangular Toeplitz matrix of all its Markov parameters
    (including ``h_0 = D``).  Application and transpose are O(N) state
    recursions.
    """

    system: LTI
    zero_phase: str | None = None

    def __post_init__(self):
        zp = self.zero_phase
        if isinstance(zp, bool):
            warnings.warn(
                "LTIFilter(zero_phase=True/False) is deprecated: use zero_phase='forward-backward' "
                "(or 'backward-forward') or None", DeprecationWarning, stacklevel=3)
            object.__setattr__(self, "zero_phase", "forward-backward" if zp else None)
        else:
            choice(zp, "zero_phase", (None, *ZERO_PHASE_ORDERS))
        sys = discrete_system(self.system, "system")
        if self.zero_phase is not None and sys.ninputs != sys.noutputs:
            raise DimensionError(
                f"a zero-phase LTIFilter needs a square system, got {sys.noutputs} outputs and "
                f"{sys.ninputs} inputs"
            )

    def _bind(self, G):
        discrete_system(self.system, "system", dt=G.dt, dt_of="the trial")
        F = LiftedSystem(self.system, G.N, delay=0)
        zp = self.zero_phase is not None
        first = self.zero_phase == "backward-forward"  # backward pass first

        class _B(_Bound):
            n_in, n_out, causal, N = F.n_inputs, F.n_outputs, not zp, F.N

            def apply(self, x):
                if first:  # F J F J x
                    return F._apply2d(F._apply2d(x[:, ::-1])[:, ::-1])
                y = F._apply2d(x)
                return F._apply2d(y[:, ::-1])[:, ::-1] if zp else y

            def apply_adjoint(self, y):
                if not zp:
                    return F._adjoint2d(y)
                if first:  # (F J F J)ᵀ = J Fᵀ J Fᵀ
                    return F._adjoint2d(F._adjoint2d(y)[:, ::-1])[:, ::-1]
                return F._adjoint2d(F._adjoint2d(y[:, ::-1])[:, ::-1])

            def matrix(self):
                M = F.matrix
                if not zp:
                    return M
                n, N = F.n_inputs, F.N
                J = np.kron(np.eye(N)[::-1], np.eye(n))
                return M @ J @ M @ J if first else J @ M @ J @ M

            def diagonal(self):
                return None if zp else F.shifted[3]

            def frequency_response(self, omega):
                H = lti_frequency_response(F.plant, omega, G.dt)
                if not zp:
                    return H
                Hc = H.conj().transpose(2, 0, 1)
                return (Hc @ H.transpose(2, 0, 1)).transpose(1, 2, 0)

        return _B()

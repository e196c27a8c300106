"""Signal conventions, lifting, input validation and the package's exceptions.

Signals are arrays shaped ``(n_signals, N)``: rows are signals, columns are
samples, as in python-control.  A 1-D array is accepted for a single signal.
Lifted (super-)vectors are stacked *time-major*::

    v = [s(0); s(1); ...; s(N-1)]      # each s(t) has n_signals entries

Every public function of the package validates its array arguments with the
helpers of this module, so that a wrong shape or a NaN is reported with the
argument's name and the expected shape instead of surfacing deep inside numpy.
"""

from __future__ import annotations

import numbers

import numpy as np

__all__ = [
    "DimensionError",
    "DivergenceWarning",
    "ILCWarning",
    "IllConditionedWarning",
    "NotDiscreteError",
    "as_array",
    "as_signal",
    "lift",
    "restore_shape",
    "unlift",
]


class DimensionError(ValueError):
    """An array argument has the wrong shape."""


class NotDiscreteError(ValueError):
    """A continuous-time system was given where a discrete-time one is needed."""


class ILCWarning(UserWarning):
    """Base class of the package's warnings."""


class IllConditionedWarning(ILCWarning):
    """A matrix that is inverted or factorised is ill-conditioned."""


class DivergenceWarning(ILCWarning):
    """A learning simulation was stopped because its error diverged."""


def _shape_text(shape) -> str:
    parts = [str(s) for s in shape]
    return "(" + parts[0] + ",)" if len(parts) == 1 else "(" + ", ".join(parts) + ")"


def as_array(value, name: str, *, shape=None, ndim=None, finite: bool = True) -> np.ndarray:
    """Convert ``value`` to a float array and check it.

    Parameters
    ----------
    value : array_like
        The argument to check.
    name : str
        The argument's name, used in error messages.
    shape : tuple of (int or None), optional
        The expected shape; ``None`` entries match any length.
    ndim : int or tuple of int, optional
        The allowed numbers of dimensions (ignored when ``shape`` is given).
    finite : bool, default True
        Reject NaN and infinite entries.

    Returns
    -------
    numpy.ndarray
        A float64 array (a new array when a conversion was needed).

    Raises
    ------
    TypeError
        If ``value`` cannot be read as an array of real numbers.
    DimensionError
        If the shape or number of dimensions is not the expected one.
    ValueError
        If ``finite`` and the array holds NaN or infinite entries.
    """
    if np.iscomplexobj(value):
        raise TypeError(f"{name} must be real, got complex values")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}: "
                        f"{exc}") from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s == a for s, a in zip(shape, arr.shape, strict=False)
        )
        if not ok:
            want = _shape_text("any" if s is None else s for s in shape)
            raise DimensionError(f"{name} must have shape {want}, got {_shape_text(arr.shape)}")
    elif ndim is not None:
        allowed = (ndim,) if isinstance(ndim, numbers.Integral) else tuple(ndim)
        if arr.ndim not in allowed:
            raise DimensionError(
                f"{name} must have {' or '.join(map(str, allowed))} dimension(s), "
                f"got shape {_shape_text(arr.shape)}"
            )
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def as_signal(value, name: str, n_signals: int, n_samples: int | None = None):
    """Validate a signal shaped ``(n_signals, N)`` (or ``(N,)`` for one signal).

    Parameters
    ----------
    value : array_like
        The signal.
    name : str
        The argument's name, used in error messages.
    n_signals : int
        The expected number of rows.
    n_samples : int, optional
        The expected number of samples ``N``; any length when omitted.

    Returns
    -------
    signal : numpy.ndarray
        The signal as a float array shaped ``(n_signals, N)``.
    was_1d : bool
        Whether a 1-D array was given (results are then returned 1-D too,
        see :func:`restore_shape`).

    Raises
    ------
    DimensionError
        On a wrong shape; the message gives the expected and the actual shape.
    ValueError
        If the signal holds NaN or infinite values.
    """
    arr = as_array(value, name, ndim=(1, 2), finite=False)
    was_1d = arr.ndim == 1
    want = _shape_text((n_signals, "N" if n_samples is None else n_samples))
    if was_1d:
        if n_signals != 1:
            raise DimensionError(
                f"{name} must have shape {want} ({n_signals} signals), got a 1-D array of "
                f"shape {_shape_text(arr.shape)}; a 1-D array is accepted for one signal only"
            )
        arr = arr[np.newaxis, :]
    if arr.shape[0] != n_signals or (n_samples is not None and arr.shape[1] != n_samples):
        raise DimensionError(f"{name} must have shape {want}, got {_shape_text(arr.shape)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr, was_1d


def restore_shape(signal: np.ndarray, was_1d: bool) -> np.ndarray:
    """Return a single-signal result 1-D when the input was 1-D."""
    return signal[0] if was_1d and signal.shape[0] == 1 else signal


def lift(signal) -> np.ndarray:
    """Stack a signal ``(n, N)`` into its time-major lifted vector ``(N*n,)``.

    Examples
    --------
    >>> lift([[1, 2, 3], [10, 20, 30]])
    array([ 1., 10.,  2., 20.,  3., 30.])
    """
    arr = as_array(signal, "signal", ndim=(1, 2), finite=False)
    if arr.ndim == 1:
        return arr.copy()
    return arr.T.reshape(-1).copy()


def unlift(vector, n_signals: int) -> np.ndarray:
    """Unstack a time-major lifted vector ``(N*n,)`` into a signal ``(n, N)``.

    Examples
    --------
    >>> unlift([1, 10, 2, 20, 3, 30], 2)
    array([[ 1.,  2.,  3.],
           [10., 20., 30.]])
    """
    arr = as_array(vector, "vector", ndim=1, finite=False)
    if n_signals < 1 or arr.size % n_signals:
        raise DimensionError(
            f"vector of length {arr.size} cannot be split into {n_signals} signals"
        )
    return arr.reshape(-1, n_signals).T.copy()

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
import os
import sys

import numpy as np

__all__ = [
    "MAX_DENSE_ELEMENTS",
    "DimensionError",
    "DivergenceWarning",
    "ILCWarning",
    "IllConditionedWarning",
    "NotDiscreteError",
    "as_array",
    "as_signal",
    "check_dense",
    "check_executor",
    "frozen",
    "per_joint",
    "real_scalar",
    "shape_text",
    "user_stacklevel",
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


def shape_text(shape) -> str:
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
            want = shape_text("any" if s is None else s for s in shape)
            raise DimensionError(f"{name} must have shape {want}, got {shape_text(arr.shape)}")
    elif ndim is not None:
        allowed = (ndim,) if isinstance(ndim, numbers.Integral) else tuple(ndim)
        if arr.ndim not in allowed:
            raise DimensionError(
                f"{name} must have {' or '.join(map(str, allowed))} dimension(s), "
                f"got shape {shape_text(arr.shape)}"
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
    want = shape_text((n_signals, "N" if n_samples is None else n_samples))
    if was_1d:
        if n_signals != 1:
            raise DimensionError(
                f"{name} must have shape {want} ({n_signals} signals), got a 1-D array of "
                f"shape {shape_text(arr.shape)}; a 1-D array is accepted for one signal only"
            )
        arr = arr[np.newaxis, :]
    if arr.shape[0] != n_signals or (n_samples is not None and arr.shape[1] != n_samples):
        raise DimensionError(f"{name} must have shape {want}, got {shape_text(arr.shape)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr, was_1d


_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))


def user_stacklevel() -> int:
    """``stacklevel`` for :func:`warnings.warn` that points at the first caller outside ``ilc``.

    Call it directly in the function that warns.
    """
    frame, level = sys._getframe(1), 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(
            _PACKAGE_DIR + os.sep):
        frame, level = frame.f_back, level + 1
    return level


def real_scalar(value, name: str) -> float:
    return float(as_array(value, name, shape=()))


def per_joint(value, name: str, n: int, *, default: float | None = None) -> np.ndarray:
    """A non-negative scalar or ``(n,)`` per-joint coefficient, as an ``(n,)`` array."""
    if value is None and default is not None:
        return np.full(n, default)
    arr = as_array(value, name, ndim=(0, 1))
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        raise DimensionError(f"{name} must be a scalar or have shape {shape_text((n,))}, "
                             f"got {shape_text(arr.shape)}")
    if np.any(arr < 0):
        raise ValueError(f"{name} must be non-negative, got {arr}")
    return arr


def frozen(arr: np.ndarray) -> np.ndarray:
    """A read-only copy (never freezes the caller's array)."""
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


#: Largest number of entries a dense lifted matrix may have (8 bytes each):
#: 2e8 entries are 1.6 GB, a SISO trial of about 14 000 samples.  Beyond it
#: :attr:`LiftedSystem.matrix` and every operator's ``matrix`` raise a
#: :class:`MemoryError` that points to the matrix-free methods (``apply``,
#: ``adjoint``, ``as_linear_operator``) instead of exhausting memory.
MAX_DENSE_ELEMENTS = 200_000_000


def check_dense(shape, what: str = "lifted matrix") -> None:
    """Refuse a dense matrix of ``shape`` with more than :data:`MAX_DENSE_ELEMENTS` entries.

    Parameters
    ----------
    shape : tuple of int
        The matrix's shape.
    what : str
        What the matrix is, for the message.

    Raises
    ------
    MemoryError
        If ``shape[0] * shape[1] > MAX_DENSE_ELEMENTS``; the message points to
        the matrix-free methods.

    Examples
    --------
    >>> check_dense((1000, 1000))
    >>> check_dense((10**6, 10**6))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    MemoryError: the dense lifted matrix would have 1000000 x 1000000 entries, ...
    """
    if int(shape[0]) * int(shape[1]) > MAX_DENSE_ELEMENTS:
        raise MemoryError(
            f"the dense {what} would have {shape[0]} x {shape[1]} entries, more than "
            f"ilc._validate.MAX_DENSE_ELEMENTS = {MAX_DENSE_ELEMENTS}; use the matrix-free "
            "G.apply, G.adjoint or G.as_linear_operator() (operators: op.apply, "
            "op.apply_adjoint; laws: law.iteration_operator; ilc.convergence(..., "
            "method='iterative')) instead"
        )




def check_executor(executor, name: str = "executor"):
    """``None`` (run in this process) or an object with ``submit(fn, *args)``.

    Any :class:`concurrent.futures.Executor` qualifies, and so does a
    ``dask.distributed.Client``; returned futures must have ``result()``.
    """
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise TypeError(f"{name} must be None or a concurrent.futures.Executor (an object with "
                        f"submit(fn, *args), e.g. a dask.distributed.Client), got "
                        f"{type(executor).__name__}")
    return executor

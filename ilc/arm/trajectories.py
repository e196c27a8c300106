"""Quintic (fifth-order) point-to-point trajectories and the seed paper's test motion.

A quintic moves from ``q0`` to ``qf`` in ``duration`` seconds with zero velocity
and acceleration at both ends (Atkeson et al. 1988 learn such a trajectory on a
direct-drive arm).  With ``s = t / duration`` and ``Δ = qf - q0``::

    q   = q0 + Δ (10 s³ - 15 s⁴ + 6 s⁵)
    qd  = Δ / T  (30 s² - 60 s³ + 30 s⁴)         peak  15/8 · Δ/T      at s = 1/2
    qdd = Δ / T² (60 s - 180 s² + 120 s³)        peaks ±10/√3 · Δ/T²   at s = 1/2 ∓ √3/6

:data:`TABLE1` is the paper's Table 1 motion: each joint moves 4 rad in 1.5 s,
peak velocities ±5.0 rad/s and peak accelerations ±10.3 rad/s².
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ilc._typing import ArrayLike
from ilc._validate import all_finite, as_array, check_size, positive, shape_text
from ilc.errors import DimensionError

__all__ = [
    "TABLE1",
    "PointToPoint",
    "quintic",
]


def _end_point(value, name: str) -> np.ndarray:
    arr = as_array(value, name, ndim=(0, 1))
    if arr.ndim == 1 and arr.size == 0:
        raise DimensionError(f"{name} must be a scalar or a non-empty 1-D array, "
                             "got an empty array")
    return arr


def quintic(q0: ArrayLike, qf: ArrayLike, duration: float, t: ArrayLike
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fifth-order point-to-point trajectory with zero boundary velocity and acceleration.

    Parameters
    ----------
    q0, qf : float or array_like of shape (n,)
        Start and end positions; a scalar is broadcast against an ``(n,)`` partner.
    duration : float
        Motion time ``T > 0``.
    t : array_like, shape (M,)
        Sample times; outside ``[0, T]`` the trajectory holds its end points
        (zero velocity and acceleration).

    Returns
    -------
    q, qd, qdd : numpy.ndarray, shape (n, M), or (M,) when q0 and qf are both scalars
        Position, velocity and acceleration.

    Raises
    ------
    ValueError
        If ``duration`` is not positive and finite (or so short that the velocity or
        acceleration overflows), or ``q0``, ``qf`` or ``t`` holds NaN or infinite values.
    DimensionError
        (a ValueError) If ``duration`` is not a scalar, ``t`` is not 1-D, or ``q0``
        and ``qf`` are vectors of different lengths.

    Examples
    --------
    >>> q, qd, qdd = quintic(0.0, 1.0, 2.0, [0.0, 1.0, 2.0, 3.0])
    >>> q
    array([0. , 0.5, 1. , 1. ])
    >>> qd
    array([0.    , 0.9375, 0.    , 0.    ])
    """
    q0, qf = _end_point(q0, "q0"), _end_point(qf, "qf")
    if q0.ndim == 1 and qf.ndim == 1 and q0.shape != qf.shape:
        raise DimensionError(f"q0 and qf must have the same shape, got "
                             f"{shape_text(q0.shape)} and {shape_text(qf.shape)}")
    T = positive(duration, "duration")
    t = as_array(t, "t", ndim=1)
    scalar = q0.ndim == 0 and qf.ndim == 0
    q0, qf = np.broadcast_arrays(np.atleast_1d(q0), np.atleast_1d(qf))
    delta = (qf - q0)[:, None]
    with np.errstate(over="ignore", invalid="ignore"):
        s = np.clip(t / T, 0.0, 1.0)[None, :]
        q = q0[:, None] + delta * (s**3 * (10.0 + s * (-15.0 + 6.0 * s)))
        qd = delta / T * (s**2 * (30.0 + s * (-60.0 + 30.0 * s)))
        qdd = delta / T / T * (s * (60.0 + s * (-180.0 + 120.0 * s)))
    if not (all_finite(q) and all_finite(qd) and all_finite(qdd)):
        raise ValueError(
            f"duration = {T!r} s is too short for a move of {float(np.abs(delta).max()):g}: "
            "its velocity Δ/T or acceleration Δ/T² overflows the floating-point range")
    if scalar:
        return q[0], qd[0], qdd[0]
    return q, qd, qdd


@dataclass(frozen=True)
class PointToPoint:
    """A quintic point-to-point motion of ``n`` joints.

    Parameters
    ----------
    q0, qf : tuple of float
        Start and end joint angles (rad), of one length ``n``.
    duration : float
        Motion time (s).

    Raises
    ------
    ValueError
        If ``duration`` is not positive and finite or an angle is NaN/infinite.
    DimensionError
        If ``q0`` and ``qf`` differ in length, are empty or are not 1-D.

    Examples
    --------
    >>> motion = PointToPoint(q0=(0.0,), qf=(1.0,), duration=1.0)
    >>> motion.peak_velocity
    (1.875,)
    """

    q0: tuple[float, ...]
    qf: tuple[float, ...]
    duration: float

    def __post_init__(self):
        q0 = as_array(self.q0, "q0", ndim=1)
        if q0.size == 0:
            raise DimensionError("q0 must hold one start angle per joint, got an empty "
                                 "sequence (a motion needs at least one joint)")
        qf = as_array(self.qf, "qf", shape=q0.shape)
        object.__setattr__(self, "q0", tuple(float(v) for v in q0))
        object.__setattr__(self, "qf", tuple(float(v) for v in qf))
        object.__setattr__(self, "duration", positive(self.duration, "duration"))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.q0)

    @property
    def peak_velocity(self) -> tuple[float, ...]:
        """Closed-form signed peak velocities ``15/8 · Δ/T`` per joint."""
        return tuple(15 / 8 * (b - a) / self.duration for a, b in zip(self.q0, self.qf,
                                                                         strict=True))

    @property
    def peak_acceleration(self) -> tuple[float, ...]:
        """Closed-form peak accelerations ``10/√3 · Δ/T²`` (first, accelerating, phase)."""
        return tuple(10 / math.sqrt(3) * (b - a) / self.duration**2
                     for a, b in zip(self.q0, self.qf, strict=True))

    def sample(self, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Sample the motion at ``t_k = k dt``, ``k = 0..N`` with ``N = round(duration / dt)``.

        The ``N + 1`` samples include both end points.  For an
        :class:`ilc.arm.trial.ArmTrial` of length ``N`` use samples ``0..N-1`` as the
        reference of the feedback (``q[:, :-1]``, ``qd[:, :-1]``) and samples
        ``1..N`` as the desired output window (``np.vstack([q[:, 1:], qd[:, 1:]])``),
        which is where the trial's measured outputs live.  When ``duration`` is not
        a multiple of ``dt`` the last sample is ``N dt``, clipped to the end point.

        Parameters
        ----------
        dt : float, default 1e-3
            Sample time, positive and at most ``duration``.

        Returns
        -------
        t : numpy.ndarray, shape (N+1,)
        q, qd, qdd : numpy.ndarray, shape (n, N+1)

        Raises
        ------
        ValueError
            If ``dt`` is not positive and finite or exceeds ``duration``.
        MemoryError
            If ``dt`` is so small that the samples would exceed
            :data:`~ilc._validate.MAX_DENSE_ELEMENTS` entries.

        Examples
        --------
        >>> t, q, qd, qdd = TABLE1.sample(dt=1e-3)
        >>> t.shape, q.shape
        ((1501,), (2, 1501))
        >>> q[:, 0], q[:, -1]
        (array([0.5, 5. ]), array([4.5, 1. ]))
        """
        step = positive(dt, "dt")
        if step > self.duration:
            raise ValueError(f"dt = {step} exceeds the duration {self.duration}")
        N = round(self.duration / step)
        check_size((N + 1) * (1 + 3 * self.n), "the sampled motion", "dt", dt, too="small")
        t = step * np.arange(N + 1)
        q, qd, qdd = quintic(np.array(self.q0), np.array(self.qf), self.duration, t)
        return t, q, qd, qdd


#: The test trajectory of Atkeson et al. (1988), Table 1: both joints move 4 rad
#: (joint 1 from 0.5 to 4.5 rad, joint 2 from 5.0 to 1.0 rad) in 1.5 s.
TABLE1 = PointToPoint(q0=(0.5, 5.0), qf=(4.5, 1.0), duration=1.5)

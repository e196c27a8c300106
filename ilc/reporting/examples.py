"""Built-in example plants and references.

The default linear example is a motor driving a load through a flexible
coupling, under PD feedback on the motor angle (the feedback controller that
learning does not modify, as in Atkeson et al. 1988); the learned signal is
the feedforward torque and the output is the motor angle.  The *true* plant and
the *model* differ in their physical parameters, so every model-based
operator learns with model error.

:func:`motion_stage` is the precision-motion counterpart: a two-mass stage with a
lightly damped 400 Hz resonance under PD feedback, sampled at 10 kHz, whose
anti-resonance zeros sit on the unit circle and whose sampling zero is near −1.
Its lifted plant is ill-conditioned (condition number about 5e5 on 1000 samples),
the case where a model inverse needs a zero-phase Q filter.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import control as ct
import numpy as np

from ilc._validate import choice, instance, non_negative, positive, real_scalar

__all__ = [
    "MODEL_PARAMETERS",
    "ServoParameters",
    "StageParameters",
    "flexible_servo",
    "model_parameters",
    "motion_stage",
]


@dataclass(frozen=True)
class ServoParameters:
    """Physical parameters of the flexible servo (SI units).

    Attributes
    ----------
    J_motor, J_load : float
        Motor and load inertias (kg m²).
    stiffness, damping : float
        Coupling stiffness (N m/rad) and damping (N m s/rad).
    friction : float
        Viscous friction at the motor (N m s/rad).
    kp, kd : float
        PD feedback gains on the motor angle (N m/rad, N m s/rad).

    Raises
    ------
    TypeError
        If a parameter is not a real number.
    ValueError
        If an inertia or the stiffness is not positive and finite, or the damping,
        friction or a gain is negative or not finite.
    """

    J_motor: float = 0.01
    J_load: float = 0.02
    stiffness: float = 50.0
    damping: float = 0.05
    friction: float = 0.02
    kp: float = 2.0
    kd: float = 0.2

    def __post_init__(self):
        for name in ("J_motor", "J_load", "stiffness"):  # divided by, or a zero mode
            object.__setattr__(self, name, positive(getattr(self, name), name))
        for name in ("damping", "friction", "kp", "kd"):
            object.__setattr__(self, name, non_negative(getattr(self, name), name))


def model_parameters(error: float, params: ServoParameters | None = None) -> ServoParameters:
    """Servo parameters as a model with relative ``error`` believes them.

    The load inertia, coupling damping and friction are ``error`` low and the
    coupling stiffness ``error`` high (the feedback gains are known exactly).

    Examples
    --------
    >>> model_parameters(0.5).J_load
    0.01
    """
    error = real_scalar(error, "error")
    if not (0.0 <= error < 1.0):
        raise ValueError(f"error must be in [0, 1), got {error!r}")
    p = ServoParameters() if params is None else instance(params, "params", ServoParameters)
    return replace(p, J_load=p.J_load * (1 - error), stiffness=p.stiffness * (1 + error),
                   damping=p.damping * (1 - error), friction=p.friction * (1 - error))


#: Parameters of the model used by the model-based operators in the default
#: example: 30 % error (:func:`model_parameters`).
MODEL_PARAMETERS = model_parameters(0.3)


def flexible_servo(dt: float = 1e-3, params: ServoParameters | None = None, *,
                   output: str = "motor") -> ct.StateSpace:
    """Closed-loop flexible servo from feedforward torque to an angle, discretised by ZOH.

    Parameters
    ----------
    dt : float, default 1e-3
        Sample time (s).
    params : ServoParameters, optional
        Physical parameters; the defaults of :class:`ServoParameters`.
    output : {"motor", "load"}
        The measured angle.  The motor angle (collocated) gives a minimum-phase
        sampled plant; the load angle has a sampling zero outside the unit
        circle (non-minimum phase).

    Returns
    -------
    control.StateSpace
        States: motor angle and velocity, load angle and velocity.

    Raises
    ------
    TypeError
        If ``dt`` is not a real number or ``params`` not a :class:`ServoParameters`.
    ValueError
        If ``dt`` is not positive and finite or ``output`` is unknown.

    Examples
    --------
    >>> flexible_servo(dt=1e-3).dt
    0.001
    """
    dt = positive(dt, "dt")
    choice(output, "output", ("motor", "load"))
    p = ServoParameters() if params is None else instance(params, "params", ServoParameters)
    J1, J2, k, c, b = p.J_motor, p.J_load, p.stiffness, p.damping, p.friction
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-(k + p.kp) / J1, -(c + b + p.kd) / J1, k / J1, c / J1],
        [0.0, 0.0, 0.0, 1.0],
        [k / J2, c / J2, -k / J2, -c / J2],
    ])
    B = np.array([[0.0], [1.0 / J1], [0.0], [0.0]])
    rows = {"motor": [[1.0, 0.0, 0.0, 0.0]], "load": [[0.0, 0.0, 1.0, 0.0]]}
    sys = ct.ss(A, B, np.array(rows[output]), 0.0)
    return ct.c2d(sys, dt, method="zoh")


@dataclass(frozen=True)
class StageParameters:
    """Physical parameters of the two-mass motion stage (SI units).

    The defaults give a resonance of 399 Hz (``√(k (m₁ + m₂) / (m₁ m₂)) / 2π``) and an
    anti-resonance of 326 Hz (``√(k / m₂) / 2π``), with an undamped coupling, under a
    PD loop of about 40 Hz bandwidth.

    Attributes
    ----------
    m_motor, m_load : float
        Motor (actuated, measured) and load masses (kg).
    stiffness, damping : float
        Coupling stiffness (N/m) and damping (N s/m); with no damping the
        anti-resonance zeros of the sampled plant lie on the unit circle.
    kp, kd : float
        PD feedback gains on the motor position (N/m, N s/m).

    Raises
    ------
    ValueError
        If a mass or the stiffness is not positive and finite, or the damping or a
        gain is negative or not finite.
    """

    m_motor: float = 1.0
    m_load: float = 0.5
    stiffness: float = 2.1e6
    damping: float = 0.0
    kp: float = 9.5e4
    kd: float = 530.0

    def __post_init__(self):
        for name in ("m_motor", "m_load", "stiffness"):  # divided by, or a zero mode
            object.__setattr__(self, name, positive(getattr(self, name), name))
        for name in ("damping", "kp", "kd"):
            object.__setattr__(self, name, non_negative(getattr(self, name), name))


def motion_stage(dt: float = 1e-4, params: StageParameters | None = None) -> ct.StateSpace:
    """Closed-loop two-mass motion stage from feedforward force to motor position (ZOH).

    The process sensitivity ``P / (1 + P C)`` of the stage under PD feedback ``C``:
    fourth order, a lightly damped resonance near 400 Hz, the anti-resonance zeros
    on the unit circle (undamped coupling) and the sampling zero near −1.

    Parameters
    ----------
    dt : float, default 1e-4
        Sample time (s).
    params : StageParameters, optional
        Physical parameters; the defaults of :class:`StageParameters`.

    Returns
    -------
    control.StateSpace
        States: motor position and velocity, load position and velocity.

    Raises
    ------
    ValueError
        If ``dt`` is not a positive finite number.
    TypeError
        If ``params`` is not a :class:`StageParameters`.

    Examples
    --------
    The zeros' radii and the frequencies of the lightly damped poles (Hz):

    >>> import numpy as np, control as ct
    >>> stage = motion_stage()
    >>> [round(float(r), 4) for r in sorted(np.abs(ct.zeros(stage)))]
    [0.9825, 1.0, 1.0]
    >>> p = ct.poles(stage)
    >>> hz = np.abs(np.angle(p)).max() / (2 * np.pi * stage.dt)
    >>> round(float(hz)), round(float(np.abs(p).max()), 4)
    (398, 0.9912)
    """
    dt = positive(dt, "dt")
    p = StageParameters() if params is None else instance(params, "params", StageParameters)
    m1, m2, k, c, kp, kd = p.m_motor, p.m_load, p.stiffness, p.damping, p.kp, p.kd
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-(k + kp) / m1, -(c + kd) / m1, k / m1, c / m1],
        [0.0, 0.0, 0.0, 1.0],
        [k / m2, c / m2, -k / m2, -c / m2],
    ])
    B = np.array([[0.0], [1.0 / m1], [0.0], [0.0]])
    sys = ct.ss(A, B, np.array([[1.0, 0.0, 0.0, 0.0]]), 0.0)
    return ct.c2d(sys, dt, method="zoh")

"""The pendulum swing-up: the standard example of nonlinear learning, with and without feedback.

:func:`pendulum_swing_up`: a torque-driven pendulum with gravity and viscous friction,

    m l² θ̈ = τ − b θ̇ − m g l sin θ,      τ = u + k_p (θ_d − θ) + k_d (θ̇_d − θ̇),

integrated by forward Euler at 500 Hz, swings from hanging (0) to upright (π)
and back in 4 s along ``θ_d(t) = π (1 − cos(2π t / T)) / 2``, ``T = 4`` s.  The learned
feedforward ``u`` rides on a PD loop, which holds the unstable upright position
near the reference whatever the model's error.  The model's mass is 1 % and its
friction 5 % off the plant's.

:func:`open_loop_swing_up`: the swing-up of gILC's tutorials, without feedback:
the torque is the learned input itself, and the pendulum is held upright for
a second open loop.  There a 1 % model error makes the model's input throw the
plant off the top; only a law that corrects its model along the measured
trajectory (the input correction, :mod:`~ilc.nonlinear.correction`) learns it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ilc._validate import count, positive
from ilc.nonlinear.trial import NonlinearTrial

__all__ = [
    "OPEN_LOOP_PENDULUM",
    "PENDULUM",
    "PendulumSwingUp",
    "open_loop_swing_up",
    "pendulum_swing_up",
]

#: The plant's parameters: mass (kg), length (m), viscous friction (N m s/rad),
#: gravity (m/s²), PD gains (N m/rad, N m s/rad).
PENDULUM = {"mass": 0.38, "length": 0.5, "friction": 0.05, "gravity": 9.81, "kp": 4.0,
            "kd": 0.4}


@dataclass(frozen=True, eq=False)
class PendulumSwingUp:
    """A swing-up setting: plant, model, reference and the time axis.

    Attributes
    ----------
    plant, model : NonlinearTrial
        The true pendulum and the model (mass and friction off).
    reference : numpy.ndarray, shape (N,)
        ``θ_d`` on the output window (samples ``2..N+1``: the angle has delay 2).
    t : numpy.ndarray, shape (N,)
        Times of the output window (s).
    N, dt : int, float
    """

    plant: NonlinearTrial
    model: NonlinearTrial
    reference: np.ndarray
    t: np.ndarray
    N: int
    dt: float


def _trial(mass, length, friction, gravity, kp, kd, theta_d, omega_d, N, dt):
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("p", 2)
    tau = u + kp * (p[0] - x[0]) + kd * (p[1] - x[1])
    acc = (tau - friction * x[1] - mass * gravity * length * ca.sin(x[0])) / (mass * length**2)
    f = ca.Function("pendulum", [x, u, p], [ca.vertcat(x[0] + dt * x[1], x[1] + dt * acc)],
                    ["x", "u", "p"], ["x_next"])
    h = ca.Function("angle", [x, u, p], [x[0]], ["x", "u", "p"], ["theta"])
    return NonlinearTrial(f, h, [0.0, 0.0], N, dt, parameters=np.vstack([theta_d, omega_d]))


def pendulum_swing_up(duration: float = 4.0, rate: float = 500.0, *, mass_error: float = 0.01,
                      friction_error: float = 0.05, **plant) -> PendulumSwingUp:
    """The swing-up 0 → π → 0 of the module docstring.

    Parameters
    ----------
    duration : float, default 4.0
        Length of the motion (s).
    rate : float, default 500.0
        Sample rate (Hz); ``N = duration * rate``.
    mass_error, friction_error : float, default 0.01, 0.05
        Relative errors of the model's mass and friction.
    **plant
        Overrides of :data:`PENDULUM`.

    Returns
    -------
    PendulumSwingUp

    Raises
    ------
    TypeError
        On an unknown plant parameter.
    ValueError
        If ``duration`` or ``rate`` is not positive.

    Examples
    --------
    >>> setting = pendulum_swing_up()
    >>> setting.N, setting.dt, setting.plant.delay
    (2000, 0.002, 2)
    """
    unknown = sorted(set(plant) - set(PENDULUM))
    if unknown:
        raise TypeError(f"pendulum_swing_up got unknown parameter(s) {unknown}; allowed: "
                        f"{sorted(PENDULUM)}")
    if not (duration > 0 and rate > 0):
        raise ValueError(f"duration and rate must be positive, got {duration}, {rate}")
    P = {**PENDULUM, **plant}
    dt, N = 1.0 / rate, round(duration * rate)
    t = np.arange(N + 2) * dt
    theta = np.pi / 2 * (1 - np.cos(2 * np.pi * t / duration))
    omega = np.pi**2 / duration * np.sin(2 * np.pi * t / duration)
    true = _trial(**P, theta_d=theta[:N], omega_d=omega[:N], N=N, dt=dt)
    M = {**P, "mass": P["mass"] * (1 + mass_error),
         "friction": P["friction"] * (1 + friction_error)}
    model = _trial(**M, theta_d=theta[:N], omega_d=omega[:N], N=N, dt=dt)
    return PendulumSwingUp(plant=true, model=model, reference=theta[2:], t=t[2:], N=N, dt=dt)


#: The open-loop pendulum's parameters: inertia about the centre of mass (kg m²), mass
#: (kg), length to the centre of mass (m), viscous friction (N m s/rad), gravity (m/s²).
OPEN_LOOP_PENDULUM = {"inertia": 0.006, "mass": 0.5, "length": 0.3, "friction": 0.1,
                      "gravity": 9.81}


def _open_loop_trial(inertia, mass, length, friction, gravity, N, dt):
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    J = inertia + mass * length**2  # about the pivot
    acc = (u - friction * x[1] - mass * gravity * length * ca.sin(x[0])) / J
    f = ca.Function("pendulum", [x, u], [ca.vertcat(x[0] + dt * x[1], x[1] + dt * acc)],
                    ["x", "u"], ["x_next"])
    h = ca.Function("angle", [x, u], [x[0]], ["x", "u"], ["theta"])
    return NonlinearTrial(f, h, [0.0, 0.0], N, dt)


def _trapezoid_motion(rest, ramp, move, hold):
    """The angle of a trapezoidal velocity profile 0 → π → 0, sampled (peak exactly π)."""
    top = float(ramp)
    pieces = [np.zeros(rest), np.linspace(0.0, top, ramp), np.full(move, top),
              np.linspace(top, 0.0, ramp), np.zeros(hold), np.linspace(0.0, -top, ramp),
              np.full(move, -top), np.linspace(-top, 0.0, ramp), np.zeros(rest)]
    angle = np.cumsum(np.concatenate(pieces))
    return np.pi * angle / angle.max()


def open_loop_swing_up(rest: int = 190, ramp: int = 30, move: int = 500, hold: int = 500, *,
                       rate: float = 500.0, mass_error: float = -0.01,
                       friction_error: float = 0.05, **plant) -> PendulumSwingUp:
    """A swing-up without feedback: the torque drives the pendulum directly.

    The pendulum of :data:`OPEN_LOOP_PENDULUM` (``(I + m l²) θ̈ = u − b θ̇ − m g l sin θ``,
    forward Euler at ``rate``) rests hanging, swings to upright along a
    trapezoidal velocity profile (``ramp`` samples of constant acceleration,
    ``move`` of constant velocity, ``ramp`` of deceleration), is *held upright*
    for ``hold`` samples, swings back the same way and rests: the setting of
    gILC's pendulum tutorials (Volckaert, KU Leuven; 2000 samples at 500 Hz).
    Upright is unstable and nothing stabilises it: the model's errors (mass
    1 % low, friction 5 % high by default) move the open-loop motion off the top,
    and an input that is right for the model leaves the plant far off.

    The reference has ``2 (rest + 2 ramp + move) + hold`` samples from time 0;
    the angle responds to the torque two samples later, so the trial has
    ``N = samples − 2`` inputs and its output window is the reference from sample
    2 on (the first two samples are the initial rest, the same on every trial:
    the window's error norm is that of the whole motion).

    Parameters
    ----------
    rest, ramp, move, hold : int, default 190, 30, 500, 500
        Samples at rest (before and after), of each acceleration, of each
        constant-velocity stretch, and upright.
    rate : float, default 500.0
        Sample rate (Hz).
    mass_error, friction_error : float, default -0.01, 0.05
        Relative errors of the model's mass and friction.
    **plant
        Overrides of :data:`OPEN_LOOP_PENDULUM`.

    Returns
    -------
    PendulumSwingUp
        ``reference`` and ``t`` on the output window (samples ``2..``).

    Raises
    ------
    TypeError
        On an unknown plant parameter, or a non-integer sample count.
    ValueError
        If ``rest < 2``, ``ramp < 2``, ``move < 0`` or ``hold < 0``, or ``rate`` is
        not positive.

    Examples
    --------
    >>> setting = open_loop_swing_up()
    >>> setting.N, setting.dt, setting.plant.delay, bool(np.isclose(setting.reference.max(), np.pi))
    (1998, 0.002, 2, True)
    """
    unknown = sorted(set(plant) - set(OPEN_LOOP_PENDULUM))
    if unknown:
        raise TypeError(f"open_loop_swing_up got unknown parameter(s) {unknown}; allowed: "
                        f"{sorted(OPEN_LOOP_PENDULUM)}")
    rest, ramp = count(rest, "rest", minimum=2), count(ramp, "ramp", minimum=2)
    move, hold = count(move, "move"), count(hold, "hold")
    rate = positive(rate, "rate")
    P = {**OPEN_LOOP_PENDULUM, **plant}
    angle = _trapezoid_motion(rest, ramp, move, hold)
    dt, N = 1.0 / rate, angle.size - 2
    M = {**P, "mass": P["mass"] * (1 + mass_error),
         "friction": P["friction"] * (1 + friction_error)}
    return PendulumSwingUp(plant=_open_loop_trial(**P, N=N, dt=dt),
                           model=_open_loop_trial(**M, N=N, dt=dt), reference=angle[2:],
                           t=np.arange(2, N + 2) * dt, N=N, dt=dt)

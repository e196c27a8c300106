"""The pendulum swing-up: the standard example of nonlinear learning.

A torque-driven pendulum with gravity and viscous friction,

    m l² θ̈ = τ − b θ̇ − m g l sin θ,      τ = u + k_p (θ_d − θ) + k_d (θ̇_d − θ̇),

integrated by forward Euler at 500 Hz, swings from hanging (0) to upright (π)
and back in 4 s along ``θ_d(t) = π (1 − cos(2π t / T)) / 2``, ``T = 4`` s.  The learned
feedforward ``u`` rides on a PD loop: the upright position is unstable, and
without feedback a 1 % model error makes the open-loop motion fall off the top
(the learning problem is then ill-posed for any law).  The model's mass is 1 %
and its friction 5 % off the plant's.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ilc.nonlinear.trial import NonlinearTrial

__all__ = [
    "PENDULUM",
    "PendulumSwingUp",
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

"""Benchmark one Table-1 trial of :class:`ilc.arm.trial.ArmTrial` against SciPy.

Runs the paper's test motion (``ilc.arm.trajectories.TABLE1``, N = 1500 samples at
dt = 1 ms) on :func:`ilc.arm.model.direct_drive_arm` under the default digital PD
feedback, with the inverse-dynamics model's torques as feedforward, three ways:

* ``ArmTrial``: one CasADi ``mapaccum`` call, one RK4 step per sample;
* ``solve_ivp``: a plain-numpy closed-form model of the same closed loop (textbook
  two-link equations, PD on the sampled state, zero-order-hold torque), integrated
  interval by interval with ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10), the
  accurate reference;
* the same numpy model stepped with a hand-written RK4 loop (like for like).

It prints the best-of-``--repeats`` wall times, their ratios, the largest state
difference to the ``solve_ivp`` reference, and the time of ``trial.jacobian(u)``
(dense, 6000 x 3000) and of ``trial.jvp`` / ``trial.vjp``.

Usage, from the repository root (``ilc`` installed, or on ``PYTHONPATH``)::

    python analysis/bench_arm.py [--repeats 5]
    PYTHONPATH=. python analysis/bench_arm.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

from ilc.arm.model import DEFAULT_KD, DEFAULT_KP, DIRECT_DRIVE_PARAMETERS, direct_drive_arm
from ilc.arm.trajectories import TABLE1
from ilc.arm.trial import ArmTrial

__all__ = ["best_time", "main", "numpy_rate", "simulate_numpy_rk4", "simulate_solve_ivp"]


def numpy_rate(x, tau, p=DIRECT_DRIVE_PARAMETERS):
    """State derivative of the two-link arm from the textbook closed form (plain numpy)."""
    (l1, _), (m1, m2), (c1, c2), (i1, i2), g = (p["lengths"], p["masses"], p["com"],
                                                p["inertias"], p["gravity"])
    q1, q2, w1, w2 = x
    cos2, sin2 = np.cos(q2), np.sin(q2)
    m11 = m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2) + i1 + i2
    m12 = m2 * (c2**2 + l1 * c2 * cos2) + i2
    m22 = m2 * c2**2 + i2
    h = -m2 * l1 * c2 * sin2
    g2 = m2 * c2 * g * np.cos(q1 + q2)
    b1 = h * (2 * w1 * w2 + w2**2) + (m1 * c1 + m2 * l1) * g * np.cos(q1) + g2
    b2 = -h * w1**2 + g2
    r1, r2 = tau[0] - b1, tau[1] - b2
    det = m11 * m22 - m12**2
    return np.array([w1, w2, (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det])


def _feedback(x, u_t, q_ref_t, qd_ref_t, kp, kd):
    return u_t + kp * (q_ref_t - x[:2]) + kd * (qd_ref_t - x[2:])


def simulate_solve_ivp(x0, u, q_ref, qd_ref, kp, kd, dt):
    """Closed loop with ZOH torque, ``solve_ivp`` on each sample interval; states (4, N+1)."""
    x, states = np.array(x0, float), [np.array(x0, float)]
    for t in range(u.shape[1]):
        tau = _feedback(x, u[:, t], q_ref[:, t], qd_ref[:, t], kp, kd)
        sol = solve_ivp(lambda _s, z, tau=tau: numpy_rate(z, tau), (0.0, dt), x,
                        method="DOP853", rtol=1e-10, atol=1e-12)
        x = sol.y[:, -1]
        states.append(x)
    return np.array(states).T


def simulate_numpy_rk4(x0, u, q_ref, qd_ref, kp, kd, dt):
    """The same closed loop with one hand-written RK4 step per sample; states (4, N+1)."""
    x, states = np.array(x0, float), [np.array(x0, float)]
    for t in range(u.shape[1]):
        tau = _feedback(x, u[:, t], q_ref[:, t], qd_ref[:, t], kp, kd)
        k1 = numpy_rate(x, tau)
        k2 = numpy_rate(x + dt / 2 * k1, tau)
        k3 = numpy_rate(x + dt / 2 * k2, tau)
        k4 = numpy_rate(x + dt * k3, tau)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(x)
    return np.array(states).T


def best_time(fn, repeats):
    """Best wall time (``time.perf_counter``) of ``repeats`` calls and the last result."""
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main(argv=None):
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repeats per timing (best of)")
    args = parser.parse_args(argv)

    dt = 1e-3
    _, q, qd, qdd = TABLE1.sample(dt)
    N = q.shape[1] - 1
    q_ref, qd_ref = q[:, :N], qd[:, :N]
    arm = direct_drive_arm()
    u = arm.inverse_dynamics(q_ref, qd_ref, qdd[:, :N])
    kp, kd = np.array(DEFAULT_KP), np.array(DEFAULT_KD)

    t_build, trial = best_time(lambda: ArmTrial(arm, q_ref, qd_ref, kp=kp, kd=kd, dt=dt),
                               args.repeats)
    t_trial, run = best_time(lambda: trial.run(u), args.repeats)
    casadi_states = np.vstack([run.q, run.qd])
    t_ivp, ivp_states = best_time(
        lambda: simulate_solve_ivp(trial.x0, u, q_ref, qd_ref, kp, kd, dt),
        max(1, min(args.repeats, 3)))
    t_rk4, rk4_states = best_time(
        lambda: simulate_numpy_rk4(trial.x0, u, q_ref, qd_ref, kp, kd, dt), args.repeats)
    t_jac, J = best_time(lambda: trial.jacobian(u), args.repeats)
    v, w = np.ones((2, N)), np.ones((4, N))
    t_jvp, _ = best_time(lambda: trial.jvp(u, v), args.repeats)
    t_vjp, _ = best_time(lambda: trial.vjp(u, w), args.repeats)

    diff_ivp = np.abs(casadi_states - ivp_states)
    diff_rk4 = np.abs(casadi_states - rk4_states)
    tracking = np.abs(run.q[:, 1:] - q[:, 1:]).max()
    print(f"Table-1 trial: N = {N}, dt = {dt * 1e3:g} ms, RK4 (1 step/sample), "
          f"n = {arm.n} links, best of {args.repeats}")
    print(f"  ArmTrial construction        {t_build * 1e3:10.2f} ms")
    print(f"  ArmTrial.run(u)              {t_trial * 1e3:10.2f} ms")
    print(f"  numpy RK4 loop               {t_rk4 * 1e3:10.2f} ms   "
          f"ratio {t_rk4 / t_trial:7.1f} x   max |state diff| {diff_rk4.max():.2e}")
    print(f"  scipy solve_ivp (DOP853)     {t_ivp * 1e3:10.2f} ms   "
          f"ratio {t_ivp / t_trial:7.1f} x   max |state diff| {diff_ivp.max():.2e}"
          f"  (q {diff_ivp[:2].max():.2e} rad, qd {diff_ivp[2:].max():.2e} rad/s)")
    print(f"  trial.jacobian(u) {J.shape}  {t_jac * 1e3:8.2f} ms")
    print(f"  trial.jvp(u, v)              {t_jvp * 1e3:10.2f} ms")
    print(f"  trial.vjp(u, w)              {t_vjp * 1e3:10.2f} ms")
    print(f"  tracking error with model feedforward: max |q - q_d| = {tracking:.2e} rad")


if __name__ == "__main__":
    main()

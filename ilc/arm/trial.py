"""Trials of the planar arm under digital PD feedback: the trial map and its Jacobian.

:class:`ArmTrial` closes independent digital PD loops around a
:class:`~ilc.arm.model.PlanarArm` and maps a feedforward torque sequence to the
measured joint states of one trial: the plant that a learning law refines its
command on.  The whole trial is one CasADi ``mapaccum`` call; its Jacobian
along a trial (the lifted, time-varying linearization) comes from CasADi
automatic differentiation.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import casadi as ca
import numpy as np

from ilc._typing import ArrayLike, Seed
from ilc._validate import (
    as_array,
    as_signal,
    boolean,
    count,
    freeze_fields,
    frozen,
    instance,
    per_joint,
    positive,
)
from ilc._validate import seed as check_seed
from ilc.arm.model import PlanarArm
from ilc.errors import DivergenceError
from ilc.nonlinear.trial import NonlinearTrial, integrate

__all__ = [
    "STATE_LIMIT",
    "ArmRun",
    "ArmTrial",
]

#: A trial whose joint angles or velocities (rad, rad/s) leave ``[-STATE_LIMIT,
#: STATE_LIMIT]`` (or become NaN) has diverged: the integrator's step was too
#: large for the dynamics, and :class:`ArmTrial` raises :class:`~ilc.DivergenceError`.
STATE_LIMIT = 1e8


@dataclass(frozen=True, eq=False)
class ArmRun:
    """The record of one arm trial (see :meth:`ArmTrial.run`).

    Attributes
    ----------
    t : numpy.ndarray, shape (N+1,)
        Sample times ``0, dt, ..., N dt``.
    q, qd : numpy.ndarray, shape (n, N+1)
        True joint angles and velocities at samples ``0..N``.
    q_meas, qd_meas : numpy.ndarray, shape (n, N+1)
        Measured (noisy) angles and velocities at samples ``0..N``; the feedback
        uses samples ``0..N-1``.
    tau_ff, tau_fb, tau : numpy.ndarray, shape (n, N)
        Feedforward, feedback and applied (``tau_ff + tau_fb``) torques, held over
        ``[t dt, (t+1) dt)``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_meas: np.ndarray
    qd_meas: np.ndarray
    tau_ff: np.ndarray
    tau_fb: np.ndarray
    tau: np.ndarray

    def __post_init__(self):
        freeze_fields(self)


class ArmTrial(NonlinearTrial):
    """One trial of the arm under digital PD feedback: feedforward torques -> joint states.

    At sample ``t = 0..N-1`` the controller reads the measured ``q(t)``, ``qd(t)``
    (true state plus optional Gaussian sensor noise) and applies
    ``tau(t) = u(t) + kp (q_ref(t) - q_meas(t)) + kd (qd_ref(t) - qd_meas(t))``,
    held over ``[t dt, (t+1) dt]`` and integrated by ``substeps`` RK4 steps.  The
    whole trial is one call of a CasADi ``mapaccum`` over a one-sample step: an
    :class:`~ilc.NonlinearTrial` of the closed loop whose time-varying parameters
    are the references and the measurement noise (its protocol, ``jvp``, ``vjp``,
    ``jacobian`` and ``linearize``, applies noise-free).

    Parameters
    ----------
    arm : PlanarArm
        The arm (its dynamics include its friction).
    q_ref, qd_ref : array_like, shape (n, N)
        Reference angles and velocities at samples ``0..N-1``; ``N`` is the trial length.
    kp, kd : float or array_like of shape (n,)
        Non-negative PD gains (per joint).
    dt : float, default 1e-3
        Sample time (s).
    q0, qd0 : array_like of shape (n,), optional
        Initial state; defaults ``q_ref[:, 0]``, ``qd_ref[:, 0]``.
    noise : float or array_like of shape (2n,), optional
        Standard deviation of the measurement noise of each channel (rows
        q_1..q_n, qd_1..qd_n); none when omitted.
    seed : None, int or numpy.random.Generator, optional
        Seed of the trial's ``numpy.random.default_rng``; successive trials draw
        new noise, the same seed gives the same sequence.
    substeps : int, default 1
        RK4 steps per sample.

    Attributes
    ----------
    arm, N, dt, n_inputs (= n), n_outputs (= 2n), delay (= 1, detected)
    functions : mapping of str to casadi.Function
        ``closed_loop_step``, ``closed_loop_step_jacobian``, ``closed_loop_trial``:
        the :class:`~ilc.NonlinearTrial` functions (``p = [q_ref; qd_ref; noise]``);
        ``step`` (x, u, q_ref, qd_ref, noise -> x_next, tau_fb), ``step_jacobian``
        (same inputs -> A = dx_next/dx, B = dx_next/du), ``step_jacobian_map`` (its
        ``map(N)``) and ``trial`` (the step's ``mapaccum(N)``: x = x(0) and the (., N)
        columns u, q_ref, qd_ref, noise -> x_next = states at samples 1..N, tau_fb).

    Raises
    ------
    TypeError
        If ``arm`` is not a PlanarArm or ``substeps`` not an integer.
    DimensionError
        If ``q_ref``, ``qd_ref``, ``q0``, ``qd0``, ``kp``, ``kd`` or ``noise`` has the
        wrong shape.
    ValueError
        On NaN/infinite values, ``dt <= 0``, negative gains or noise, ``substeps < 1``.

    Examples
    --------
    >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
    >>> trial = ArmTrial(arm, np.zeros((1, 5)), np.zeros((1, 5)), kp=0.0, kd=0.0, dt=0.1)
    >>> trial(np.full((1, 5), 0.25)).round(12)  # free inertia 0.25: qdd = 1
    array([[0.005, 0.02 , 0.045, 0.08 , 0.125],
           [0.1  , 0.2  , 0.3  , 0.4  , 0.5  ]])

    Linearized along a trial it is an LTV system whose output is the measured state:
    delay 1, and its lifted matrix is :meth:`jacobian`, applied without forming it.

    >>> G = trial.linearize(np.zeros((1, 5)))
    >>> G.N, G.delay, bool(np.allclose(G.matrix, trial.jacobian(np.zeros((1, 5)))))
    (5, 1, True)
    """

    def __init__(self, arm: PlanarArm, q_ref: ArrayLike, qd_ref: ArrayLike, *, kp: ArrayLike,
                 kd: ArrayLike, dt: float = 1e-3, q0: ArrayLike | None = None,
                 qd0: ArrayLike | None = None, noise: ArrayLike | None = None,
                 seed: Seed = None, substeps: int = 1):
        instance(arm, "arm", PlanarArm)
        n = arm.n
        self.arm = arm
        self._q_ref = frozen(as_signal(q_ref, "q_ref", n)[0])
        N = self._q_ref.shape[1]
        self._qd_ref = frozen(as_signal(qd_ref, "qd_ref", n, N)[0])
        dt = positive(dt, "dt")
        self.kp, self.kd = frozen(per_joint(kp, "kp", n)), frozen(per_joint(kd, "kd", n))
        substeps = count(substeps, "substeps", minimum=1)
        q0 = self._q_ref[:, 0] if q0 is None else as_array(q0, "q0", shape=(n,))
        qd0 = self._qd_ref[:, 0] if qd0 is None else as_array(qd0, "qd0", shape=(n,))
        self.noise = None if noise is None else frozen(per_joint(noise, "noise", 2 * n))
        self._rng = np.random.default_rng(check_seed(seed))
        self._no_noise = np.zeros((2 * n, N))
        legacy, closed_loop = self._closed_loop(n, dt, int(substeps), N)
        super().__init__(closed_loop, None, np.concatenate([q0, qd0]), N, dt,
                         parameters=np.vstack([self._q_ref, self._qd_ref, self._no_noise]),
                         substeps=int(substeps))
        own = {f"closed_loop_{k}": v for k, v in self.functions.items()}
        self.functions = MappingProxyType({**legacy, **own})

    @property
    def q_ref(self) -> np.ndarray:
        """Reference angles ``(n, N)`` (read-only)."""
        return self._q_ref

    @property
    def qd_ref(self) -> np.ndarray:
        """Reference velocities ``(n, N)`` (read-only)."""
        return self._qd_ref

    def __repr__(self) -> str:
        return (f"ArmTrial(n={self.n_inputs}, N={self.N}, dt={self.dt}, kp={self.kp.tolist()}, "
                f"kd={self.kd.tolist()}, substeps={self.substeps}, "
                f"noise={None if self.noise is None else self.noise.tolist()})")

    def _closed_loop(self, n, dt, substeps, N):
        """The closed-loop step: the arm's functions and the NonlinearTrial's ``f(x, u, p)``."""
        fd = self.arm.functions["forward_dynamics"]
        x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", n)
        qr, qdr, w = ca.SX.sym("q_ref", n), ca.SX.sym("qd_ref", n), ca.SX.sym("noise", 2 * n)
        meas = x + w
        tau_fb = ca.DM(self.kp) * (qr - meas[:n]) + ca.DM(self.kd) * (qdr - meas[n:])
        tau = u + tau_fb
        xn = integrate(lambda s: ca.vertcat(s[n:], fd(s[:n], s[n:], tau)), x, dt, substeps)
        names = ["x", "u", "q_ref", "qd_ref", "noise"]
        step = ca.Function("arm_step", [x, u, qr, qdr, w], [xn, tau_fb], names,
                           ["x_next", "tau_fb"])
        step_jac = ca.Function("arm_step_jacobian", [x, u, qr, qdr, w],
                               [ca.jacobian(xn, x), ca.jacobian(xn, u)], names, ["A", "B"])
        legacy = {"step": step, "step_jacobian": step_jac, "trial": step.mapaccum("arm_trial", N),
                  "step_jacobian_map": step_jac.map(N)}
        f = ca.Function("arm_closed_loop", [x, u, ca.vertcat(qr, qdr, w)], [xn],
                        ["x", "u", "p"], ["x_next"])
        return legacy, f

    def _draw(self, noise: bool) -> np.ndarray:
        if not boolean(noise, "noise") or self.noise is None:
            return np.zeros((2 * self.n_inputs, self.N + 1))
        return self.noise[:, None] * self._rng.standard_normal((2 * self.n_inputs, self.N + 1))

    def _simulate(self, u, w):
        """States at samples ``1..N`` and feedback torques of the noise ``w`` ``(2n, N)``."""
        n = self.n_inputs
        _, X = self._evaluate(u, np.vstack([self._q_ref, self._qd_ref, w]))
        X = np.asarray(X)
        self._check_states(X)
        meas = np.hstack([self.x0[:, None], X[:, :-1]]) + w
        tau_fb = self.kp[:, None] * (self._q_ref - meas[:n]) + self.kd[:, None] * (
            self._qd_ref - meas[n:])
        return X, tau_fb

    def _check_states(self, X, what: str = "the arm's integration") -> None:
        """Raise :class:`DivergenceError` if a state of ``X`` (``(2n, N)``) left the state
        limit: the integration step is too large for the arm's dynamics."""
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(X) <= STATE_LIMIT).all(axis=0)
        if bad.any():
            k = int(np.argmax(bad)) + 1
            h = self.dt / self.substeps
            raise DivergenceError(
                f"{what} diverged at sample {k} of {self.N} (a joint state beyond "
                f"{STATE_LIMIT:g} or not finite): the RK4 step h = dt / substeps = {h:g} s "
                f"(dt = {self.dt:g} s, substeps = {self.substeps}) is too large for the arm's "
                "dynamics and the PD gains; use a smaller dt or more substeps (or smaller "
                "torques)")

    def _step_jacobians(self, u2, P=None):
        # the Jacobians along a diverged integration are NaN or astronomically large
        self._check_states(self._evaluate(u2, P)[1], "the trial at the linearization point")
        return super()._step_jacobians(u2, P)

    def _products(self, u2, P=None):
        self._check_states(self._evaluate(u2, P)[1], "the trial at the linearization point")
        return super()._products(u2, P)

    def __call__(self, u, noise=True):
        """Run a trial and return the measured outputs at samples ``1..N``.

        Parameters
        ----------
        u : array_like, shape (n, N)
            Feedforward torques at samples ``0..N-1``.
        noise : bool, default True
            Add the configured measurement noise (a fresh draw); ``False`` runs noise-free.

        Returns
        -------
        numpy.ndarray, shape (2n, N)
            Rows ``q_1..q_n, qd_1..qd_n`` measured at samples ``1..N``.

        Raises
        ------
        DimensionError
            If ``u`` is not shaped ``(n, N)``.
        ValueError
            If ``u`` contains NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
        >>> trial = ArmTrial(arm, np.zeros((1, 3)), np.zeros((1, 3)), kp=0.0, kd=0.0)
        >>> trial(np.full((1, 3), 0.25)).shape
        (2, 3)
        """
        u, _ = self._inputs(u)
        w = self._draw(noise)
        X, _ = self._simulate(u, w[:, :-1])
        return X + w[:, 1:]

    def run(self, u: ArrayLike, noise: bool = True) -> ArmRun:
        """Run a trial and return its full record (states, measurements, torques).

        Parameters
        ----------
        u : array_like, shape (n, N)
            Feedforward torques at samples ``0..N-1``.
        noise : bool, default True
            Add the configured measurement noise; ``False`` runs noise-free.

        Returns
        -------
        ArmRun

        Raises
        ------
        DimensionError
            If ``u`` is not shaped ``(n, N)``.
        ValueError
            If ``u`` contains NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
        >>> trial = ArmTrial(arm, np.ones((1, 3)), np.zeros((1, 3)), kp=2.0, kd=0.0, q0=[0.0])
        >>> trial.run(np.zeros((1, 3))).tau_fb[:, 0]  # kp * (q_ref - q)
        array([2.])
        """
        u, _ = self._inputs(u)
        n, w = self.n_inputs, self._draw(noise)
        X, tau_fb = self._simulate(u, w[:, :-1])
        states = np.hstack([self.x0[:, None], X])
        meas = states + w
        return ArmRun(t=self.dt * np.arange(self.N + 1), q=states[:n], qd=states[n:],
                      q_meas=meas[:n], qd_meas=meas[n:], tau_ff=u.copy(), tau_fb=tau_fb,
                      tau=u + tau_fb)

    def step_jacobians(self, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Closed-loop step Jacobians along the noise-free trajectory of ``u``.

        Parameters
        ----------
        u : array_like, shape (n, N)
            Feedforward torques.

        Returns
        -------
        A : numpy.ndarray, shape (N, 2n, 2n)
            ``dx(t+1)/dx(t)`` at ``t = 0..N-1``, feedback included.
        B : numpy.ndarray, shape (N, 2n, n)
            ``dx(t+1)/du(t)``.

        Raises
        ------
        DimensionError
            If ``u`` is not shaped ``(n, N)``.
        ValueError
            If ``u`` contains NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
        >>> trial = ArmTrial(arm, np.zeros((1, 3)), np.zeros((1, 3)), kp=0.0, kd=0.0, dt=0.1)
        >>> A, B = trial.step_jacobians(np.zeros((1, 3)))
        >>> A[0].round(12) + 0.0  # a double integrator with inertia 0.25
        array([[1. , 0.1],
               [0. , 1. ]])
        >>> B[0].round(12)
        array([[0.02],
               [0.4 ]])
        >>> trial.jacobian(np.zeros((1, 2 + 1)))[:2, :1].round(12)  # the same first block
        array([[0.02],
               [0.4 ]])
        """
        A, B, _, _ = super().step_jacobians(u)
        return A[: self.N], B[: self.N]

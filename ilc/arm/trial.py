"""Trials of the planar arm under digital PD feedback: the trial map and its Jacobian.

:class:`ArmTrial` closes independent digital PD loops around a
:class:`~ilc.arm.model.PlanarArm` and maps a feedforward torque sequence to the
measured joint states of one trial: the plant that a learning law refines its
command on.  The whole trial is one CasADi ``mapaccum`` call; its Jacobian
along a trial (the lifted, time-varying linearisation) comes from CasADi
automatic differentiation.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np

from ilc._typing import ArrayLike, Seed
from ilc._validate import (
    DivergenceError,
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
from ilc.core.time_varying import LTVSystem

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


class ArmTrial:
    """One trial of the arm under digital PD feedback: feedforward torques -> joint states.

    At sample ``t = 0..N-1`` the controller reads the measured ``q(t)``, ``qd(t)``
    (true state plus optional Gaussian sensor noise) and applies
    ``tau(t) = u(t) + kp (q_ref(t) - q_meas(t)) + kd (qd_ref(t) - qd_meas(t))``,
    held over ``[t dt, (t+1) dt]`` and integrated by ``substeps`` RK4 steps.  The
    whole trial is one call of a CasADi ``mapaccum`` over a one-sample step.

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
    arm, N, dt, n_inputs (= n), n_outputs (= 2n), delay (= 1)
    functions : mapping of str to casadi.Function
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
    """

    delay = 1

    def __init__(self, arm: PlanarArm, q_ref: ArrayLike, qd_ref: ArrayLike, *, kp: ArrayLike,
                 kd: ArrayLike, dt: float = 1e-3, q0: ArrayLike | None = None,
                 qd0: ArrayLike | None = None, noise: ArrayLike | None = None,
                 seed: Seed = None, substeps: int = 1):
        instance(arm, "arm", PlanarArm)
        n = arm.n
        self.arm, self.n_inputs, self.n_outputs = arm, n, 2 * n
        self._q_ref = frozen(as_signal(q_ref, "q_ref", n)[0])
        self.N = N = self._q_ref.shape[1]
        self._qd_ref = frozen(as_signal(qd_ref, "qd_ref", n, N)[0])
        self.dt = positive(dt, "dt")
        self.kp, self.kd = frozen(per_joint(kp, "kp", n)), frozen(per_joint(kd, "kd", n))
        self.substeps = count(substeps, "substeps", minimum=1)
        q0 = self._q_ref[:, 0] if q0 is None else as_array(q0, "q0", shape=(n,))
        qd0 = self._qd_ref[:, 0] if qd0 is None else as_array(qd0, "qd0", shape=(n,))
        self.x0 = frozen(np.concatenate([q0, qd0]))
        self.noise = None if noise is None else frozen(per_joint(noise, "noise", 2 * n))
        self._rng = np.random.default_rng(check_seed(seed))
        self._no_noise = np.zeros((2 * n, N))
        self.functions = MappingProxyType(self._build())
        self._forward: Any = None
        self._reverse: Any = None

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

    def _build(self) -> dict[str, ca.Function]:
        n, fd = self.n_inputs, self.arm.functions["forward_dynamics"]
        x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", n)
        qr, qdr, w = ca.SX.sym("q_ref", n), ca.SX.sym("qd_ref", n), ca.SX.sym("noise", 2 * n)
        meas = x + w
        tau_fb = ca.DM(self.kp) * (qr - meas[:n]) + ca.DM(self.kd) * (qdr - meas[n:])
        tau = u + tau_fb

        def rate(state):
            return ca.vertcat(state[n:], fd(state[:n], state[n:], tau))

        h, xn = self.dt / self.substeps, x
        for _ in range(self.substeps):
            k1 = rate(xn)
            k2 = rate(xn + h / 2 * k1)
            k3 = rate(xn + h / 2 * k2)
            k4 = rate(xn + h * k3)
            xn = xn + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        names = ["x", "u", "q_ref", "qd_ref", "noise"]
        step = ca.Function("arm_step", [x, u, qr, qdr, w], [xn, tau_fb], names,
                           ["x_next", "tau_fb"])
        step_jac = ca.Function("arm_step_jacobian", [x, u, qr, qdr, w],
                               [ca.jacobian(xn, x), ca.jacobian(xn, u)], names, ["A", "B"])
        trial = step.mapaccum("arm_trial", self.N)
        return {"step": step, "step_jacobian": step_jac, "trial": trial,
                "step_jacobian_map": step_jac.map(self.N)}

    def _inputs(self, u: ArrayLike) -> np.ndarray:
        u, _ = as_signal(u, "u", self.n_inputs, self.N)
        return u

    def _draw(self, noise: bool) -> np.ndarray:
        if not boolean(noise, "noise") or self.noise is None:
            return np.zeros((2 * self.n_inputs, self.N + 1))
        return self.noise[:, None] * self._rng.standard_normal((2 * self.n_inputs, self.N + 1))

    def _simulate(self, u, w):
        X, tau_fb = self.functions["trial"](self.x0, u, self._q_ref, self._qd_ref, w)
        X, tau_fb = np.array(X), np.array(tau_fb)
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(X) <= STATE_LIMIT).all(axis=0)
        if bad.any():
            k = int(np.argmax(bad)) + 1
            h = self.dt / self.substeps
            raise DivergenceError(
                f"the arm's integration diverged at sample {k} of {self.N} (a joint state "
                f"beyond {STATE_LIMIT:g} or not finite): the RK4 step h = dt / substeps = {h:g} s "
                "is too large for the arm's dynamics and the PD gains; use a smaller dt or more "
                "substeps (or smaller torques)")
        return X, tau_fb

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
        u = self._inputs(u)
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
        u = self._inputs(u)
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
        """
        u = self._inputs(u)
        n, m, N = self.n_inputs, self.n_outputs, self.N
        X, _ = self._simulate(u, self._no_noise)
        states = np.hstack([self.x0[:, None], X[:, :-1]])
        A, B = self.functions["step_jacobian_map"](states, u, self._q_ref, self._qd_ref,
                                                   self._no_noise)
        A = np.array(A).reshape(m, N, m).transpose(1, 0, 2)
        B = np.array(B).reshape(m, N, n).transpose(1, 0, 2)
        return A, B

    def jacobian(self, u: ArrayLike) -> np.ndarray:
        """Lifted Jacobian of the noise-free output window with respect to ``u``.

        Row block ``i`` is output sample ``i+1``, column block ``j`` input sample
        ``j`` (time-major); block ``(i, j)`` is ``A_i ... A_{j+1} B_j`` (see
        :meth:`step_jacobians`) for ``j <= i`` and zero above the diagonal.

        Parameters
        ----------
        u : array_like, shape (n, N)
            Feedforward torques (the linearisation point).

        Returns
        -------
        numpy.ndarray, shape (N*2n, N*n)
            Block lower-triangular matrix.

        Raises
        ------
        DimensionError
            If ``u`` is not shaped ``(n, N)``.
        ValueError
            If ``u`` contains NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
        >>> trial = ArmTrial(arm, np.zeros((1, 2)), np.zeros((1, 2)), kp=0.0, kd=0.0, dt=0.1)
        >>> trial.jacobian(np.zeros((1, 2))).round(12)
        array([[0.02, 0.  ],
               [0.4 , 0.  ],
               [0.06, 0.02],
               [0.4 , 0.4 ]])
        """
        A, B = self.step_jacobians(u)
        n, m, N = self.n_inputs, self.n_outputs, self.N
        G = np.zeros((N, m, N, n))
        G[0, :, 0, :] = B[0]
        for i in range(1, N):
            G[i, :, :i, :] = np.einsum("ab,bjc->ajc", A[i], G[i - 1, :, :i, :])
            G[i, :, i, :] = B[i]
        return G.reshape(N * m, N * n)

    def linearised(self, u: ArrayLike) -> LTVSystem:
        """The trial map linearised along the noise-free trajectory of ``u``, as an LTV system.

        The step Jacobians (:meth:`step_jacobians`) with the measured state as
        output: ``x(t+1) = A_t x(t) + B_t u(t)``, ``y(t) = x(t)`` over ``N + 1``
        samples, so the window is ``y(1..N)`` (delay 1) and the lifted matrix is
        :meth:`jacobian`, applied in O(N) without forming it.

        Parameters
        ----------
        u : array_like, shape (n, N)
            Feedforward torques (the linearisation point).

        Returns
        -------
        LTVSystem
            ``N`` samples, ``n`` inputs, ``2n`` outputs, delay 1.

        Raises
        ------
        DimensionError
            If ``u`` is not shaped ``(n, N)``.
        ValueError
            If ``u`` contains NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
        >>> trial = ArmTrial(arm, np.zeros((1, 2)), np.zeros((1, 2)), kp=0.0, kd=0.0, dt=0.1)
        >>> G = trial.linearised(np.zeros((1, 2)))
        >>> G.N, G.delay, bool(np.allclose(G.matrix, trial.jacobian(np.zeros((1, 2)))))
        (2, 1, True)
        """
        A, B = self.step_jacobians(u)
        n, m, N = self.n_inputs, self.n_outputs, self.N
        # the last sample's step does not reach the window y(1..N): identity, no input
        A = np.concatenate([A, np.eye(m)[None]])
        B = np.concatenate([B, np.zeros((1, m, n))])
        C = np.broadcast_to(np.eye(m), (N + 1, m, m))
        D = np.zeros((N + 1, m, n))
        return LTVSystem(A, B, C, D, self.dt, delay=1)

    def jvp(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Jacobian-vector product ``J(u) v`` by CasADi forward mode, no dense matrix.

        Parameters
        ----------
        u : array_like, shape (n, N)
            Linearisation point.
        v : array_like, shape (n, N)
            Input direction.

        Returns
        -------
        numpy.ndarray, shape (2n, N)
            Directional derivative of the noise-free output window.

        Raises
        ------
        DimensionError
            If ``u`` or ``v`` is not shaped ``(n, N)``.
        ValueError
            If ``u`` or ``v`` contains NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
        >>> trial = ArmTrial(arm, np.zeros((1, 2)), np.zeros((1, 2)), kp=0.0, kd=0.0, dt=0.1)
        >>> trial.jvp(np.zeros((1, 2)), [[1.0, 0.0]]).round(12)
        array([[0.02, 0.06],
               [0.4 , 0.4 ]])
        """
        u = self._inputs(u)
        v, _ = as_signal(v, "v", self.n_inputs, self.N)
        if self._forward is None:
            self._forward = self.functions["trial"].forward(1)
        args = [self.x0, u, self._q_ref, self._qd_ref, self._no_noise]
        outputs = self._simulate(u, self._no_noise)
        seeds = [np.zeros(2 * self.n_inputs), v, 0 * u, 0 * u, self._no_noise]
        return np.array(self._forward(*args, *outputs, *seeds)[0])

    def vjp(self, u: ArrayLike, w: ArrayLike) -> np.ndarray:
        """Vector-Jacobian product ``J(u)^T w`` by CasADi reverse mode, no dense matrix.

        Parameters
        ----------
        u : array_like, shape (n, N)
            Linearisation point.
        w : array_like, shape (2n, N)
            Cotangent of the output window.

        Returns
        -------
        numpy.ndarray, shape (n, N)

        Raises
        ------
        DimensionError
            If ``u`` is not shaped ``(n, N)`` or ``w`` not ``(2n, N)``.
        ValueError
            If ``u`` or ``w`` contains NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
        >>> trial = ArmTrial(arm, np.zeros((1, 2)), np.zeros((1, 2)), kp=0.0, kd=0.0, dt=0.1)
        >>> trial.vjp(np.zeros((1, 2)), [[0.0, 1.0], [0.0, 0.0]]).round(12)
        array([[0.06, 0.02]])
        """
        u = self._inputs(u)
        w, _ = as_signal(w, "w", self.n_outputs, self.N)
        if self._reverse is None:
            self._reverse = self.functions["trial"].reverse(1)
        args = [self.x0, u, self._q_ref, self._qd_ref, self._no_noise]
        outputs = self._simulate(u, self._no_noise)
        return np.array(self._reverse(*args, *outputs, w, 0 * u)[1])

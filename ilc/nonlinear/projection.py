"""The feedback projection of a Newton step onto the model's trajectories.

A Gauss–Newton step ``(Δu, δx)`` is a direction for the linearized model.
Along the straight line ``u + α Δu`` the nonlinear model drifts away from
``x̄ + α δx`` wherever the trial is unstable (a pendulum held upright without
feedback multiplies a deviation by e⁵ in one second): the cost along that
line has a narrow valley and a line search accepts only tiny steps.  The
*projection operator* of Hauser's trajectory-optimisation Newton method
(J. Hauser, "A projection operator approach to the optimization of trajectory
functionals", IFAC World Congress 2002) runs the model instead with a
time-varying feedback around the linearized prediction,

    u_α(t) = u(t) + α Δu(t) + K_t (x̂(t) − x̄(t) − α δx(t)),
    x̂(t+1) = f̂(x̂(t), u_α(t) + c(t)),      x̂(0) = x0,

and takes ``u_α`` as the next input: the model's response to it is exactly
``x̂``, so the predicted error along the curve is the model's own, and the
curve is tangent to the straight line at ``α = 0`` (the feedback acts on a
second-order difference), so the Gauss–Newton step stays a descent direction
and the local behaviour of the law is unchanged.  The gains ``K_t`` are the
time-varying LQR gains of the step's own quadratic model (the outputs' error
weighted as in the step, the damping as input weight), from one backward
Riccati recursion: O(N).  With box bounds the projected input is saturated.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = [
    "Projection",
]


class Projection:
    """Feedback gains and projected roll-outs of one model trial (module docstring).

    Parameters
    ----------
    model : NonlinearTrial
        The model; its step function is run with the feedback in one CasADi
        ``mapaccum`` over the ``N + r`` samples of a trial.
    """

    def __init__(self, model):
        self.model = model
        nx, nu, n_p = model.n_states, model.n_inputs, model.parameters.shape[0]
        self.T = T = model.N + model.delay
        x, o, K = ca.SX.sym("x", nx), ca.SX.sym("o", nu), ca.SX.sym("K", nu * nx)
        lo, hi, c, p = ca.SX.sym("lo", nu), ca.SX.sym("hi", nu), ca.SX.sym("c", nu), \
            ca.SX.sym("p", n_p)
        u = ca.fmin(ca.fmax(o + ca.mtimes(ca.reshape(K, nu, nx), x), lo), hi)
        xn, y = model._step_fn(x, u + c, p)
        step = ca.Function("projected_step", [x, o, K, lo, hi, c, p], [xn, u, y],
                           ["x", "o", "K", "lo", "hi", "c", "p"], ["x_next", "u", "y"])
        self._rollout = step.mapaccum("projected_trial", T)
        self._riccati = None
        P = model.parameters
        r = model.delay
        self._P = np.hstack([P, np.repeat(P[:, -1:], r, axis=1)]) if r else P

    def gains(self, A, B, C, D, lam, weight=1e-9):
        """The LQR gains ``K_t`` (``(N, nu, nx)``) of the step's quadratic model.

        Stage ``t`` weighs the output error ``C_t δx + D_t δu`` (samples of the
        window, ``t >= r``) and ``λ ‖δu‖²``; ``weight · mean‖C‖²`` on the states
        keeps the recursion regular where the outputs do not see them.  One
        backward Riccati recursion, compiled (a CasADi ``mapaccum``).
        """
        m = self.model
        N, r, nx, nu = m.N, m.delay, m.n_states, m.n_inputs
        T = self.T
        if self._riccati is None:
            self._riccati = _riccati_recursion(nx, nu, m.n_outputs).mapaccum("riccati", T)
        cw = weight * max(float(np.mean(np.sum(C**2, axis=(1, 2)))), 1e-300)
        t = np.arange(T)
        flags = np.vstack([t >= r, t < N]).astype(float)

        def vec(M):  # (T, p, q) -> column-major vec per column, time reversed
            return M.transpose(0, 2, 1).reshape(T, -1).T[:, ::-1]

        _, K = self._riccati(np.zeros(nx * nx), vec(A), vec(B), vec(C), vec(D),
                             flags[:, ::-1], lam, cw)
        K = np.array(K)[:, ::-1][:, :N]  # forward time, the stages with an input
        return K.T.reshape(N, nx, nu).transpose(0, 2, 1)

    def rollout(self, u, du, xbar, dx, K, alpha, offset=None, input_bounds=None):
        """The projected input ``u_α`` and the model's output window for it.

        Parameters
        ----------
        u, du : numpy.ndarray, shape (nu, N)
            The feedforward input the model was linearized at (without the
            correction) and the step.
        xbar, dx : numpy.ndarray, shape (nx, T)
            The model's states along the linearization and their linear response
            to the step, samples ``0..T-1``.
        K : numpy.ndarray, shape (N, nu, nx)
            The gains (:meth:`gains`).
        alpha : float
            The step length.
        offset : numpy.ndarray, shape (nu, N), optional
            The input correction ``c`` added to the model's input.
        input_bounds : tuple of numpy.ndarray, optional
            ``(lo, hi)`` on ``u_α``, each ``(nu, N)``.

        Returns
        -------
        u_alpha : numpy.ndarray, shape (nu, N)
        y : numpy.ndarray, shape (ny, N)
            The model's output window for ``u_α + c``.
        """
        m = self.model
        N, T, nu, nx = m.N, self.T, m.n_inputs, m.n_states
        o = np.zeros((nu, T))
        target = xbar[:, :N] + alpha * dx[:, :N]
        o[:, :N] = u + alpha * du - np.einsum("tij,jt->it", K, target)
        Kf = np.zeros((nu * nx, T))
        Kf[:, :N] = K.transpose(0, 2, 1).reshape(N, nu * nx).T  # column-major vec of K_t
        lo, hi = np.zeros((nu, T)), np.zeros((nu, T))  # the padded inputs stay zero
        if input_bounds is None:
            lo[:, :N], hi[:, :N] = -np.inf, np.inf
        else:
            lo[:, :N], hi[:, :N] = input_bounds
        c = np.zeros((nu, T))
        if offset is not None:
            c[:, :N] = offset
        _, U, Y = self._rollout(m.x0, o, Kf, lo, hi, c, self._P)
        return np.array(U)[:, :N], np.array(Y)[:, m.delay:]


def _riccati_recursion(nx, nu, ny):
    """One backward step ``P_{t+1} -> P_t`` of the LQR recursion and the gain ``K_t``.

    Stage weights: ``cw I + w CᵀC`` on the state, ``λ I + w DᵀD`` on the input,
    ``w CᵀD`` across (``w`` = 1 on the output window); a stage without an input
    (after ``N``) has ``B = 0`` and ``K = 0``.
    """
    P = ca.SX.sym("P", nx * nx)
    A, B = ca.SX.sym("A", nx * nx), ca.SX.sym("B", nx * nu)
    C, D = ca.SX.sym("C", ny * nx), ca.SX.sym("D", ny * nu)
    flags, lam, cw = ca.SX.sym("flags", 2), ca.SX.sym("lam"), ca.SX.sym("cw")
    Pm = ca.reshape(P, nx, nx)
    Am, Cm, Dm = ca.reshape(A, nx, nx), ca.reshape(C, ny, nx), ca.reshape(D, ny, nu)
    w, has_u = flags[0], flags[1]
    Bm = has_u * ca.reshape(B, nx, nu)
    Q = cw * ca.SX.eye(nx) + w * ca.mtimes(Cm.T, Cm)
    R = (lam + 1 - has_u) * ca.SX.eye(nu) + w * has_u * ca.mtimes(Dm.T, Dm)
    S = w * has_u * ca.mtimes(Cm.T, Dm)
    H = R + ca.mtimes([Bm.T, Pm, Bm])
    H = (H + H.T) / 2
    H = H + 1e-14 * ca.trace(H) * ca.SX.eye(nu)
    G = ca.mtimes([Bm.T, Pm, Am]) + S.T
    K = -ca.solve(H, G)
    Pn = Q + ca.mtimes([Am.T, Pm, Am]) + ca.mtimes(G.T, K)
    Pn = (Pn + Pn.T) / 2
    return ca.Function("riccati_step", [P, A, B, C, D, flags, lam, cw], [ca.vec(Pn), ca.vec(K)],
                       ["P", "A", "B", "C", "D", "flags", "lam", "cw"], ["P_prev", "K"])

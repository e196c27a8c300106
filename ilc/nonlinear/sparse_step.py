"""The damped Gauss–Newton step as a sparse problem in the states, solved directly in O(N).

With the model's step Jacobians ``A_t, B_t, C_t, D_t`` along a trial, the step
``min ‖e − δy‖² + λ ‖Δu‖²`` with ``δx(t+1) = A_t δx(t) + B_t Δu(t)``,
``δy(t) = C_t δx(t) + D_t Δu(t)`` (``δx(0) = 0``) is a quadratic programme whose
variables ``z = [Δu; δx]`` have a banded Hessian and banded constraints: its
KKT system is solved by a sparse LU in O(N) (the dense normal equations
``ĴᵀĴ + λI`` cost O(N³)); with box bounds on the input a primal-dual active
set method solves a few such systems, each with the active inputs fixed, and
IPOPT the sparse QP when the active set does not settle.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = [
    "gauss_newton_step",
]


def _block_diag(blocks):
    return sp.block_diag(list(blocks), format="csr") if len(blocks) else None


def _structure(A, B, C, D, N, r):
    """Sparse ``M`` (``δy = M z``) and ``Eq`` (``Eq z = 0``, the dynamics) of ``z = [Δu; δx]``.

    ``δx`` holds the states ``1..T-1`` (``T = N + r`` samples), ``Δu`` the inputs ``0..N-1``.
    """
    T, nx, nu, ny = A.shape[0], A.shape[1], B.shape[2], C.shape[1]
    nz_u, nz_x = N * nu, (T - 1) * nx
    # outputs of the window: samples t = r..T-1
    rows = [t - r for t in range(r, T)]
    Cx = sp.lil_matrix((N * ny, nz_x))
    Du = sp.lil_matrix((N * ny, nz_u))
    for i, t in enumerate(range(r, T)):
        if t >= 1:
            Cx[i * ny:(i + 1) * ny, (t - 1) * nx:t * nx] = C[t]
        if t < N:
            Du[i * ny:(i + 1) * ny, t * nu:(t + 1) * nu] = D[t]
    del rows
    M = sp.hstack([Du.tocsr(), Cx.tocsr()], format="csr")
    # dynamics: δx(t+1) − A_t δx(t) − B_t Δu(t) = 0, t = 0..T-2
    Ex = sp.lil_matrix((nz_x, nz_x))
    Eu = sp.lil_matrix((nz_x, nz_u))
    for t in range(T - 1):
        Ex[t * nx:(t + 1) * nx, t * nx:(t + 1) * nx] = np.eye(nx)
        if t >= 1:
            Ex[t * nx:(t + 1) * nx, (t - 1) * nx:t * nx] = -A[t]
        if t < N:
            Eu[t * nx:(t + 1) * nx, t * nu:(t + 1) * nu] = -B[t]
    Eq = sp.hstack([Eu.tocsr(), Ex.tocsr()], format="csr")
    return M, Eq, nz_u


def gauss_newton_step(A, B, C, D, e, lam, box=None, *, tol=1e-12):
    """``argmin ‖e − J Δu‖² + λ ‖Δu‖²`` (within ``box``) for the LTV ``J`` of the step Jacobians.

    Parameters
    ----------
    A, B, C, D : numpy.ndarray
        ``(T, nx, nx)``, ``(T, nx, nu)``, ``(T, ny, nx)``, ``(T, ny, nu)`` over the
        ``T = N + r`` samples of a trial (as :meth:`~ilc.NonlinearTrial.step_jacobians`).
    e : numpy.ndarray, shape (ny, N)
        The error on the output window.
    lam : float
        ``λ >= 0`` (``λ > 0`` or ``J`` of full column rank).
    box : tuple of numpy.ndarray, optional
        ``(lo, hi)`` on ``Δu``, each ``(nu, N)``.
    tol : float, default 1e-12
        Unused by the direct solves (kept for a common signature).

    Returns
    -------
    step : numpy.ndarray, shape (nu, N)
    iterations : int
        Sparse KKT solves (1 without bounds).
    """
    N = e.shape[1]
    T, nu = B.shape[0], B.shape[2]
    r = T - N
    M, Eq, nz_u = _structure(A, B, C, D, N, r)
    nz = M.shape[1]
    reg = sp.diags(np.r_[np.full(nz_u, lam), np.zeros(nz - nz_u)])
    H = (M.T @ M + reg).tocsc()
    g = M.T @ e.T.reshape(-1)
    if box is None:
        K = sp.bmat([[H, Eq.T], [Eq, None]], format="csc")
        sol = spla.spsolve(K, np.r_[g, np.zeros(Eq.shape[0])])
        return sol[:nz_u].reshape(N, nu).T, 1
    lo, hi = (b.T.reshape(-1) for b in box)
    z, its = _active_set(H, Eq, g, nz_u, lo, hi)
    if its < 0:  # the active set did not settle: an interior point method, robust
        z, its = _interior_point(H, Eq, g, nz_u, lo, hi, tol)
    return np.clip(z[:nz_u], lo, hi).reshape(N, nu).T, its


def _dm(S) -> ca.DM:
    S = S.tocsc()
    S.sort_indices()
    sparsity = ca.Sparsity(S.shape[0], S.shape[1], S.indptr.tolist(), S.indices.tolist())
    return ca.DM(sparsity, S.data.tolist())


def _interior_point(H, Eq, g, nz_u, lo, hi, tol):
    """The bounded step by IPOPT on the sparse QP (O(N) per iteration)."""
    nz = H.shape[0]
    z = ca.SX.sym("z", nz)
    Hd, Ed = _dm(H), _dm(Eq)
    nlp = {"x": z, "f": 0.5 * ca.bilin(Hd, z, z) - ca.dot(ca.DM(g), z), "g": ca.mtimes(Ed, z)}
    solver = ca.nlpsol("gauss_newton_step", "ipopt", nlp, {
        "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
        "ipopt.tol": max(tol, 1e-14), "ipopt.hessian_constant": "yes",
        "ipopt.jac_c_constant": "yes", "ipopt.jac_d_constant": "yes"})
    big = 1e20
    lbx = np.r_[np.clip(lo, -big, big), np.full(nz - nz_u, -big)]
    ubx = np.r_[np.clip(hi, -big, big), np.full(nz - nz_u, big)]
    out = solver(x0=np.zeros(nz), lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    return np.array(out["x"]).ravel(), int(solver.stats().get("iter_count", 0))


def _kkt(H, Eq, g, nz_u, fixed, values):
    """Solve the equality-constrained QP with ``Δu[fixed] = values``; gradient residual too."""
    nz = H.shape[0]
    F = sp.csr_matrix((np.ones(fixed.size), (np.arange(fixed.size), fixed)),
                      shape=(fixed.size, nz))
    Acon = sp.vstack([Eq, F], format="csc")
    K = sp.bmat([[H, Acon.T], [Acon, None]], format="csc")
    sol = spla.spsolve(K, np.r_[g, np.zeros(Eq.shape[0]), values])
    z = sol[:nz]
    mu = sol[nz + Eq.shape[0]:]  # multipliers of the fixed components
    return z, mu


def _active_set(H, Eq, g, nz_u, lo, hi, max_iter=100):
    """Primal-dual active set (Hintermüller, Ito & Kunisch 2002) on the box ``lo ≤ Δu ≤ hi``.

    Each iteration is one sparse KKT solve; it stops when the active set repeats,
    which for this strictly convex QP is the exact minimiser.  The method is not
    globally convergent for every QP: ``-1`` iterations say it did not settle.
    """
    c = 1.0 / max(float(H.diagonal()[:nz_u].max()), 1e-300)  # multipliers to input units
    at_lo = np.zeros(nz_u, bool)
    at_hi = np.zeros(nz_u, bool)
    z = mu_full = None
    for k in range(1, max_iter + 1):
        fixed = np.flatnonzero(at_lo | at_hi)
        values = np.where(at_lo, lo, hi)[fixed]
        z, mu = _kkt(H, Eq, g, nz_u, fixed, values)
        mu_full = np.zeros(nz_u)
        mu_full[fixed] = c * mu  # > 0 at an active upper bound, < 0 at a lower one
        u = z[:nz_u]
        new_hi = (u + mu_full > hi) & np.isfinite(hi)
        new_lo = (u + mu_full < lo) & np.isfinite(lo)
        if np.array_equal(new_hi, at_hi) and np.array_equal(new_lo, at_lo):
            return z, k
        at_hi, at_lo = new_hi, new_lo & ~new_hi
    return z, -1

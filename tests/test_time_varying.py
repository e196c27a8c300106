"""Time-varying lifted plants: O(N) apply/adjoint against a dense build and a time-stepping loop."""

import control as ct
import numpy as np
import pytest

import ilc
from ilc.core.time_varying import LTVSystem


def _random_ltv(T, nx, nu, ny, *, seed, strictly_proper=True):
    rng = np.random.default_rng(seed)
    A = 0.6 * rng.standard_normal((T, nx, nx)) / np.sqrt(nx)
    B = rng.standard_normal((T, nx, nu))
    C = rng.standard_normal((T, ny, nx))
    D = np.zeros((T, ny, nu)) if strictly_proper else rng.standard_normal((T, ny, nu))
    return A, B, C, D


def _loop(A, B, C, D, u_plant, x0=None):
    """Plain time stepping over plant time: y(t) = C_t x + D_t u, x <- A_t x + B_t u."""
    T, nx = A.shape[:2]
    x = np.zeros(nx) if x0 is None else np.array(x0, dtype=float)
    ys = []
    for t in range(T):
        ys.append(C[t] @ x + D[t] @ u_plant[:, t])
        x = A[t] @ x + B[t] @ u_plant[:, t]
    return np.array(ys).T


def _dense_by_loop(G, A, B, C, D):
    """Lifted matrix column by column from the time-stepping loop (independent of G)."""
    T, nu = A.shape[0], B.shape[2]
    N, r = G.N, G.delay
    cols = []
    for j in range(N * nu):
        up = np.zeros((nu, T))
        up[j % nu, j // nu] = 1.0
        cols.append(_loop(A, B, C, D, up)[:, r:].T.reshape(-1))
    return np.array(cols).T


@pytest.mark.parametrize("proper", [True, False])
@pytest.mark.parametrize("dims", [(1, 1, 1), (3, 2, 2), (4, 1, 3)])
def test_apply_adjoint_against_dense_and_loop(dims, proper):
    nx, nu, ny = dims
    T = 150  # more than one block of the blocked recursion
    A, B, C, D = _random_ltv(T, nx, nu, ny, seed=sum(dims), strictly_proper=proper)
    G = LTVSystem(A, B, C, D, dt=0.01)
    assert G.delay == (1 if proper else 0)
    assert T - G.delay == G.N
    rng = np.random.default_rng(1)
    u = rng.standard_normal((nu, G.N))
    e = rng.standard_normal((ny, G.N))
    up = np.zeros((nu, T))
    up[:, : G.N] = u
    y_loop = _loop(A, B, C, D, up)[:, G.delay:]
    np.testing.assert_allclose(G.apply(u).reshape(ny, -1), y_loop, atol=1e-10)
    M = G.matrix
    np.testing.assert_allclose(M, _dense_by_loop(G, A, B, C, D)[:, :], atol=1e-10)
    np.testing.assert_allclose(G.apply(u).reshape(ny, -1), (M @ u.T.reshape(-1)).reshape(-1, ny).T,
                               atol=1e-10)
    np.testing.assert_allclose(G.adjoint(e).reshape(nu, -1),
                               (M.T @ e.T.reshape(-1)).reshape(-1, nu).T, atol=1e-10)
    diag = G.diagonal
    idx = np.arange(G.N)
    np.testing.assert_allclose(diag, M.reshape(G.N, ny, G.N, nu)[idx, :, idx, :])
    op = G.as_linear_operator()
    v = rng.standard_normal(G.N * nu)
    w = rng.standard_normal(G.N * ny)
    assert w @ op.matvec(v) == pytest.approx(v @ op.rmatvec(w), rel=1e-10)


def test_constant_matrices_equal_the_lti_lift():
    plant = ct.ss([[0.9, 0.2], [0.0, 0.7]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0, 0.05)
    N = 40
    G = ilc.LiftedSystem(plant, N)
    assert G.delay == 2
    T = N + 2
    A, B, C, D = (np.broadcast_to(np.asarray(m, float), (T, *np.shape(m)))
                  for m in (plant.A, plant.B, plant.C, plant.D))
    Gt = ilc.LiftedSystem.time_varying(A, B, C, D, 0.05)
    assert isinstance(Gt, ilc.LTVSystem)
    assert (Gt.N, Gt.delay, Gt.n_inputs, Gt.n_outputs, Gt.dt) == (N, 2, 1, 1, 0.05)
    np.testing.assert_allclose(Gt.matrix, G.matrix, atol=1e-13)
    u = np.sin(np.arange(N))
    np.testing.assert_allclose(Gt.apply(u), G.apply(u), atol=1e-12)
    np.testing.assert_allclose(Gt.adjoint(u), G.adjoint(u), atol=1e-12)
    x0 = np.array([1.0, -0.5])
    np.testing.assert_allclose(Gt.free_response(x0), G.free_response(x0), atol=1e-12)
    assert Gt.frequency_response(np.array([0.1])) is None
    np.testing.assert_allclose(Gt.time, G.time)
    assert repr(Gt).startswith("LTVSystem(N=40, dt=0.05, delay=2")


def test_free_response_uses_x0_and_the_loop():
    A, B, C, D = _random_ltv(30, 2, 1, 1, seed=3)
    x0 = np.array([0.3, -1.0])
    G = LTVSystem(A, B, C, D, 0.1, x0=x0)
    np.testing.assert_allclose(G.free_response()[0],
                               _loop(A, B, C, D, np.zeros((1, 30)), x0)[0, 1:], atol=1e-12)
    np.testing.assert_allclose(G.free_response(np.zeros(2)), 0.0)


def test_delay_is_detected_per_sample():
    T = 12
    A = np.tile(np.array([[0.0, 1.0], [0.0, 0.0]]), (T, 1, 1))  # shift register: h(s+2, s) ≠ 0
    B = np.tile(np.array([[0.0], [1.0]]), (T, 1, 1))
    C = np.tile(np.array([[1.0, 0.0]]), (T, 1, 1))
    C[7] = 0.0  # no output at plant sample 7: input sample 5 never reaches at delay 2
    D = np.zeros((T, 1, 1))
    G = LTVSystem(A, B, C, D, 1.0)
    assert G.delay == 2 and G.N == 10
    assert G.diagonal[5, 0, 0] == 0.0
    assert np.count_nonzero(G.diagonal) == 9
    forced = LTVSystem(A, B, C, D, 1.0, delay=3)
    assert forced.N == 9 and not np.any(forced.diagonal)


def _smooth_ltv(T):
    """A well-conditioned SISO LTV plant: diagonal blocks about 1, decaying tails."""
    t = np.arange(T)
    A = np.zeros((T, 2, 2))
    A[:, 0, 0], A[:, 0, 1], A[:, 1, 1] = 0.5 + 0.3 * np.sin(0.2 * t), 0.1, 0.6
    B = np.tile(np.array([[1.0], [0.5]]), (T, 1, 1))
    C = np.zeros((T, 1, 2))
    C[:, 0, 0], C[:, 0, 1] = 1.0 + 0.3 * np.cos(0.1 * t), 0.2
    return A, B, C, np.zeros((T, 1, 1))


def test_laws_and_certificates_on_a_time_varying_plant():
    G = LTVSystem(*_smooth_ltv(61), 0.01)
    r = np.sin(np.linspace(0, 3, G.N))
    for law in (ilc.UpdateLaw(ilc.ModelInverse(G)), ilc.NormOptimal(G, change_weight=1e-3)):
        res = ilc.simulate(G, law, r, 3)
        assert res.error_norms[-1] < 1e-3 * res.error_norms[0]
    law = ilc.UpdateLaw(ilc.Gradient(G, 0.5 / np.linalg.norm(G.matrix, 2) ** 2))
    dense = ilc.convergence(G, law, method="dense")
    free = ilc.convergence(G, law, method="iterative")
    assert dense.monotone_bound < 1
    assert free.monotone_bound == pytest.approx(dense.monotone_bound, rel=1e-6)
    assert free.spectral_radius == pytest.approx(dense.spectral_radius, rel=1e-6)
    assert free.verdict == dense.verdict == "monotone"
    # causal P-type: the spectral radius from the per-sample diagonal blocks
    p = ilc.UpdateLaw(ilc.PType(0.1))
    rho = ilc.convergence(G, p, method="iterative").spectral_radius
    assert rho == pytest.approx(np.max(np.abs(1 - 0.1 * G.diagonal[:, 0, 0])), rel=1e-12)


def test_arm_linearization_is_time_varying():
    from ilc.tasks.trajectory import linearized_trials

    true, model = linearized_trials(8)
    assert isinstance(model, ilc.LTVSystem)
    assert isinstance(true, ilc.LTVSystem) and (true.N, true.delay) == (8, 1)
    arm = ilc.PlanarArm([1.0, 0.8], [1.0, 0.7], [0.5, 0.4], [0.05, 0.03], gravity=9.81)
    q = np.tile(np.array([[0.1], [0.3]]), (1, 6))
    trial = ilc.ArmTrial(arm, q, np.zeros((2, 6)), kp=20.0, kd=2.0, dt=0.01)
    u = np.full((2, 6), 0.4)
    G = trial.linearize(u)
    np.testing.assert_allclose(G.matrix, trial.jacobian(u), atol=1e-12)
    v = np.linspace(-1, 1, 12).reshape(2, 6)
    np.testing.assert_allclose(G.apply(v), trial.jvp(u, v), atol=1e-10)
    w = np.linspace(0, 1, 24).reshape(4, 6)
    np.testing.assert_allclose(G.adjoint(w), trial.vjp(u, w), atol=1e-10)


def test_errors_name_the_argument():
    A, B, C, D = _random_ltv(5, 2, 1, 1, seed=0)
    with pytest.raises(ilc.DimensionError, match=r"B_t must have shape \(5, 2, 1\)"):
        LTVSystem(A, B[:4], C, D, 0.1)
    with pytest.raises(ilc.DimensionError, match=r"A_t must have shape \(T, nx, nx\)"):
        LTVSystem(A[:, :, :1], B, C, D, 0.1)
    with pytest.raises(ValueError, match="dt must be positive and finite"):
        LTVSystem(A, B, C, D, 0.0)
    with pytest.raises(ValueError, match=r"delay must be an integer in \[0, 4\]"):
        LTVSystem(A, B, C, D, 0.1, delay=5)
    with pytest.raises(ValueError, match="no input reaches the output"):
        LTVSystem(A, np.zeros_like(B), C, D, 0.1)
    with pytest.raises(ilc.DimensionError, match="x0"):
        LTVSystem(A, B, C, D, 0.1, x0=[1.0])
    G = LTVSystem(A, B, C, D, 0.1)
    with pytest.raises(ilc.DimensionError, match="u"):
        G.apply(np.ones(3))
    big = LTVSystem(np.ones((15001, 1, 1)), np.ones((15001, 1, 1)), np.ones((15001, 1, 1)),
                    np.zeros((15001, 1, 1)), 1.0)
    with pytest.raises(MemoryError, match="apply"):
        _ = big.matrix
    y = big.apply(np.ones(15000))  # O(N): a ramp
    assert y[-1] == pytest.approx(15000.0)

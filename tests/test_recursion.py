"""The compiled state recursion against the numpy fallback, the dense matrix and a plain loop."""

import numpy as np
import pytest

from ilc.core.recursion import BlockedRecursion, block_toeplitz, compiled, time_varying_recursion


def _non_normal(rng, n, nu, ny):
    # stable, eigenvector condition number ~1e8: powers of A grow by 1e3 before decaying
    A = np.diag(np.linspace(0.3, 0.9, n)) + np.triu(20.0 * rng.uniform(0.5, 1, (n, n)), 1)
    return A, rng.normal(size=(n, nu)), rng.normal(size=(ny, n)), rng.normal(size=(ny, nu))


def _loop(A, B, C, D, u, x0):
    x, ys = x0.copy(), []
    for t in range(u.shape[1]):
        ys.append(C @ x + D @ u[:, t])
        x = A @ x + B @ u[:, t]
    return np.array(ys).T, x


@pytest.mark.parametrize(("n", "nu", "ny"), [(1, 1, 1), (4, 1, 1), (3, 2, 2), (9, 4, 4)])
def test_compiled_and_blocked_recursions_match_the_loop_and_the_dense_matrix(n, nu, ny):
    rng = np.random.default_rng(n)
    A, B, C, D = _non_normal(rng, n, nu, ny)
    T = 150  # not a multiple of the fallback's block
    u, x0 = rng.normal(size=(nu, T)), rng.normal(size=n)
    rec = BlockedRecursion(A, B, C, D)
    y_ref, x_ref = _loop(A, B, C, D, u, x0)
    scale = np.abs(y_ref).max()
    markov = np.empty((T, ny, nu))
    markov[0], P = D, B
    for k in range(1, T):
        markov[k], P = C @ P, A @ P
    dense = (block_toeplitz(markov, (T * ny, T * nu)) @ u.T.reshape(-1)).reshape(T, ny).T
    assert np.abs(rec.run(u) - dense).max() <= 1e-13 * np.abs(dense).max()
    runs = [rec.run_blocked]
    if compiled():
        runs.append(rec.run_compiled)
    for run in runs:
        y, x = run(u, x0, final_state=True)
        assert np.abs(y - y_ref).max() <= 1e-13 * scale
        assert np.abs(x - x_ref).max() <= 1e-13 * np.abs(x_ref).max()
        back = run(u, x0, reverse=True)
        expected = _loop(A, B, C, D, u[:, ::-1], x0)[0][:, ::-1]
        assert np.abs(back - expected).max() <= 1e-13 * np.abs(expected).max()


def test_compiled_recursions_are_in_use_when_numba_is_installed():
    pytest.importorskip("numba")
    assert compiled()


def test_time_varying_recursion_without_a_fallback_is_the_plain_loop():
    rng = np.random.default_rng(2)
    Phi, v, s0 = 0.5 * rng.normal(size=(30, 3, 3)), rng.normal(size=(30, 3)), rng.normal(size=3)
    s, ref = s0, [s0]
    for t in range(30):
        s = Phi[t] @ s + v[t]
        ref.append(s)
    np.testing.assert_allclose(time_varying_recursion(Phi, v, s0), np.array(ref), rtol=1e-13)

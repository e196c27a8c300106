"""Model-free ILC, operators from user data, NormOptimal's step and the zero-phase pass order."""

import warnings

import control as ct
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import ilc

SISO = ct.ss([[0.9, 0.2], [0.0, 0.7]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0, 0.05)
MIMO = ct.ss([[0.8, 0.1], [0.0, 0.5]], [[1.0, 0.5], [0.2, 1.0]],
             [[1.0, 0.0], [0.3, 1.0], [0.0, 0.4]], 0.0, 0.05)  # 3 outputs, 2 inputs


@pytest.mark.parametrize("plant", [SISO, MIMO], ids=["siso", "mimo"])
def test_model_free_equals_gradient_with_the_true_adjoint(plant):
    G = ilc.LiftedSystem(plant, 40)
    rng = np.random.default_rng(0)
    u = rng.standard_normal((G.n_inputs, 40))
    e = rng.standard_normal((G.n_outputs, 40))
    d = rng.standard_normal((G.n_outputs, 40))  # cancels: experiments are differences
    law = ilc.ModelFree(0.3, perturbation=0.1)
    calls = []

    def experiment(v):
        calls.append(v)
        return G.apply(v) + d

    got = law.update(G, u, e, experiment=experiment)
    grad = ilc.UpdateLaw(ilc.Gradient(G, 0.3))
    np.testing.assert_allclose(got, grad.update(G, u, e), atol=1e-10)
    assert len(calls) == 1 + G.n_inputs * G.n_outputs  # y_k, then one per channel pair
    Au, Be = law.affine_form(G).matrices()
    np.testing.assert_allclose(Be, grad.affine_form(G).matrices()[1], atol=1e-12)
    np.testing.assert_array_equal(Au, np.eye(40 * G.n_inputs))
    T, Tg = law.iteration_operator(G), grad.iteration_operator(G)
    v = rng.standard_normal(40 * G.n_inputs)
    np.testing.assert_allclose(T.rmatvec(v), Tg.rmatvec(v), atol=1e-12)
    np.testing.assert_allclose(T.matvec(v), Tg.matvec(v), atol=1e-12)


def test_simulate_runs_and_counts_the_experiments():
    G = ilc.LiftedSystem(MIMO, 30)
    step = 1.0 / np.linalg.norm(G.matrix, 2) ** 2
    r = np.ones((3, 30))
    res = ilc.simulate(G, ilc.ModelFree(step), r, trials=4)
    ref = ilc.simulate(G, ilc.UpdateLaw(ilc.Gradient(G, step)), r, trials=4)
    assert res.experiments == 5 + 4 * 6 and ref.experiments == 5
    np.testing.assert_allclose(res.error_norms, ref.error_norms, rtol=1e-10)
    assert np.all(np.diff(res.error_norms) < 0)
    rep = ilc.convergence(G, ilc.ModelFree(step))
    assert rep.monotone_bound == pytest.approx(ilc.convergence(
        G, ilc.UpdateLaw(ilc.Gradient(G, step))).monotone_bound, rel=1e-8)


def test_model_free_on_a_time_varying_plant_measures_the_reversed_plant():
    T = 31
    t = np.arange(T)
    A = (0.5 + 0.3 * np.sin(0.3 * t)).reshape(T, 1, 1)
    G = ilc.LTVSystem(A, np.ones((T, 1, 1)), np.ones((T, 1, 1)), np.zeros((T, 1, 1)), 0.1)
    J = np.eye(G.N)[::-1]
    _, Be = ilc.ModelFree(1.0).affine_form(G).matrices()
    np.testing.assert_allclose(Be, J @ G.matrix @ J, atol=1e-12)
    assert not np.allclose(Be, G.matrix.T)
    B = ilc.ModelFree(1.0).bind(G)
    w = np.random.default_rng(2).standard_normal((1, G.N))
    np.testing.assert_allclose(B.apply_be_adjoint(w)[0], Be.T @ w[0], atol=1e-12)


def test_model_free_errors():
    G = ilc.LiftedSystem(SISO, 10)
    with pytest.raises(TypeError, match="give experiment="):
        ilc.ModelFree(0.1).update(G, np.zeros(10), np.ones(10))
    with pytest.raises(TypeError, match="run the law with ilc.simulate"):
        ilc.ModelFree(0.1).bind(G).update(np.zeros((1, 10)), np.ones((1, 10)))
    with pytest.raises(ValueError, match="step must be positive and finite"):
        ilc.ModelFree(0.0)
    with pytest.raises(ValueError, match="perturbation must be positive and finite"):
        ilc.ModelFree(0.1, perturbation=-1)
    with pytest.raises(ValueError, match=r"experiment returned an output of shape \(3,\)"):
        ilc.ModelFree(0.1).update(G, np.zeros(10), np.ones(10), experiment=lambda v: np.ones(3))
    assert repr(ilc.ModelFree(0.1)) == "ModelFree(step=0.1, perturbation=1)"


# -- operators from user data ---------------------------------------------------------------
def test_user_operators_match_the_built_in_ones():
    G = ilc.LiftedSystem(MIMO, 25)
    s = 0.2
    grad = ilc.UpdateLaw(ilc.Gradient(G, s))
    M = s * G.matrix.T
    forms = {
        "matrix": ilc.UserOperator(M),
        "sparse": ilc.UserOperator(sp.csr_matrix(M)),
        "linear operator": ilc.UserOperator(s * G.as_linear_operator().T),
        "callables": ilc.UserOperator((lambda e: s * G.adjoint(e), lambda w: s * G.apply(w))),
        "apply only": ilc.UserOperator((lambda e: s * G.adjoint(e), None)),
    }
    ref = ilc.convergence(G, grad, method="dense")
    rng = np.random.default_rng(0)
    e = rng.standard_normal((3, 25))
    for name, L in forms.items():
        law = ilc.UpdateLaw(L)
        np.testing.assert_allclose(law.update(G, np.zeros((2, 25)), e),
                                   grad.update(G, np.zeros((2, 25)), e), atol=1e-12,
                                   err_msg=name)
        rep = ilc.convergence(G, law, method="iterative")
        assert rep.monotone_bound == pytest.approx(ref.monotone_bound, rel=1e-6), name
    assert ilc.UserOperator(0.5 * np.eye(50)).bind(ilc.LiftedSystem(SISO, 50)).causal
    Q = ilc.UserOperator(np.eye(25 * 2), causal=True)  # a Q filter (inputs to inputs)
    law = ilc.UpdateLaw(ilc.PType(np.full((2, 3), 0.1)), Q=Q)
    assert ilc.convergence(G, law).spectral_radius == pytest.approx(
        ilc.convergence(G, ilc.UpdateLaw(ilc.PType(np.full((2, 3), 0.1)))).spectral_radius)


def test_user_operator_errors():
    G = ilc.LiftedSystem(SISO, 10)
    with pytest.raises(ilc.DimensionError, match=r"operator has shape \(7, 10\)"):
        ilc.UserOperator(np.ones((7, 10))).bind(G)
    with pytest.raises(ilc.DimensionError, match="n_in = 1 for N = 10, but n_in = 2"):
        ilc.UserOperator(np.eye(10), n_in=2).bind(G)
    with pytest.raises(ValueError, match="not block lower triangular"):
        ilc.UserOperator(np.ones((10, 10)), causal=True).bind(G)
    with pytest.raises(TypeError, match="must come with its adjoint"):
        ilc.UserOperator(lambda e: e)
    with pytest.raises(TypeError, match=r"\(apply, adjoint\) callables"):
        ilc.UserOperator((1.0, 2.0))
    with pytest.raises(ilc.DimensionError, match=r"apply returned shape \(2, 10\)"):
        ilc.UpdateLaw(ilc.UserOperator((lambda e: np.ones((2, 10)), None))).update(
            G, np.zeros(10), np.ones(10))
    assert repr(ilc.UserOperator(spla.aslinearoperator(np.eye(10)))).startswith("UserOperator(")


# -- NormOptimal step --------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["riccati", "dense"])
def test_norm_optimal_step(method):
    G = ilc.LiftedSystem(SISO, 30)
    rng = np.random.default_rng(1)
    u, e = rng.standard_normal(30), rng.standard_normal(30)
    full = ilc.NormOptimal(G, input_weight=0.1, method=method)
    half = ilc.NormOptimal(G, input_weight=0.1, method=method, step=0.5)
    np.testing.assert_allclose(half.update(G, u, e), u + 0.5 * (full.update(G, u, e) - u),
                               atol=1e-12)
    Au, Be = half.affine_form(G).matrices()
    np.testing.assert_allclose(Au @ u + Be @ e, half.update(G, u, e), atol=1e-10)
    T = half.iteration_operator(G)
    Td = half.iteration_matrix(G)
    np.testing.assert_allclose(T.rmatvec(u), Td.T @ u, atol=1e-10)
    with pytest.raises(ValueError, match="step must be positive and finite"):
        ilc.NormOptimal(G, step=0)


# -- pass order of zero-phase filters -------------------------------------------------------------
def test_zero_phase_pass_orders():
    G = ilc.LiftedSystem(SISO, 20)
    F = ct.ss(0.6, 1.0, 0.4, 0.0, 0.05)  # strictly proper
    fb = ilc.LTIFilter(F, zero_phase="forward-backward")
    bf = ilc.LTIFilter(F, zero_phase="backward-forward")
    x = np.random.default_rng(3).standard_normal(20)
    M = ilc.LiftedSystem(F, 20, delay=0).matrix
    J = np.eye(20)[::-1]
    np.testing.assert_allclose(fb.matrix(G), J @ M @ J @ M, atol=1e-14)
    np.testing.assert_allclose(bf.matrix(G), M @ J @ M @ J, atol=1e-14)
    assert fb.apply(G, x)[-1] == 0.0 and bf.apply(G, x)[0] == 0.0
    for op in (fb, bf):
        np.testing.assert_allclose(op.apply(G, x), op.matrix(G) @ x, atol=1e-12)
        np.testing.assert_allclose(op.apply_adjoint(G, x), op.matrix(G).T @ x, atol=1e-12)
    np.testing.assert_allclose(bf.frequency_response(G, [1.0]), fb.frequency_response(G, [1.0]))
    with pytest.raises(TypeError, match="zero_phase must be one of None, 'forward-backward', "
                       "'backward-forward', got bool True"):
        ilc.LTIFilter(F, zero_phase=True)  # the booleans of earlier releases are gone
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert ilc.LTIFilter(F).zero_phase is None
    with pytest.raises(ValueError, match="zero_phase must be one of None, 'forward-backward'"):
        ilc.LTIFilter(F, zero_phase="both")

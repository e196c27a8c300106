import control as ct
import numpy as np
import pytest
from conftest import random_plant

import ilc
from ilc.core.laws.norm_optimal import NormOptimal
from ilc.core.laws.update import UpdateLaw
from ilc.core.lifted import LiftedSystem
from ilc.core.operators.arimoto import PType
from ilc.core.operators.filters import ZeroPhaseLowPass
from ilc.core.operators.model import ModelInverse
from ilc.errors import DimensionError


def test_update_law_is_q_of_u_plus_l_e(rng):
    plant = random_plant(rng, n_outputs=2, n_inputs=2)
    G = LiftedSystem(plant, 30)
    L, Q = PType(np.array([[0.5, 0.1], [0.0, 0.4]])), ZeroPhaseLowPass(10.0)
    law = UpdateLaw(L, Q)
    u, e = rng.normal(size=(2, 30)), rng.normal(size=(2, 30))
    expected = Q.matrix(G) @ (ilc.lift(u) + L.matrix(G) @ ilc.lift(e))
    np.testing.assert_allclose(ilc.lift(law.update(G, u, e)), expected, rtol=1e-10, atol=1e-12)
    Au, Be = law.affine_form(G).matrices()
    np.testing.assert_allclose(Au @ ilc.lift(u) + Be @ ilc.lift(e), expected, rtol=1e-10,
                               atol=1e-12)
    np.testing.assert_allclose(law.iteration_matrix(G), Au - Be @ G.matrix)


def test_precomputation_is_cached_per_lifted_system(rng, monkeypatch):
    plant = random_plant(rng)
    G1, G2 = LiftedSystem(plant, 20), LiftedSystem(plant, 25)
    law = UpdateLaw(ModelInverse(plant))
    calls = []
    original = ModelInverse._bind
    monkeypatch.setattr(ModelInverse, "_bind", lambda self, G: calls.append(G) or original(self, G))
    for _ in range(5):
        law.update(G1, np.zeros(20), np.ones(20))
    law.update(G2, np.zeros(25), np.ones(25))
    assert calls == [G1, G2]


def test_norm_optimal_minimises_its_cost(rng):
    """The update equals the least-squares minimiser of the stacked cost (independent solve)."""
    plant = random_plant(rng, n_outputs=2, n_inputs=2)
    model = random_plant(rng, n_outputs=2, n_inputs=2)
    N = 15
    G = LiftedSystem(plant, N)
    We = np.array([[2.0, 0.3], [0.3, 1.0]])
    law = NormOptimal(model, error_weight=We, input_weight=0.1, change_weight=0.5)
    u, e = rng.normal(size=(2, N)), rng.normal(size=(2, N))
    Gh = LiftedSystem(model, N, delay=G.delay).matrix
    R = np.kron(np.eye(N), np.linalg.cholesky(We).T)  # ‖x‖²_We = ‖R x‖²
    I = np.eye(2 * N)
    # minimise ‖R (e − Ĝ Δ)‖² + 0.5 ‖Δ‖² + 0.1 ‖u + Δ‖² over Δ
    Amat = np.vstack([R @ Gh, np.sqrt(0.5) * I, np.sqrt(0.1) * I])
    b = np.concatenate([R @ ilc.lift(e), np.zeros(2 * N), -np.sqrt(0.1) * ilc.lift(u)])
    delta = np.linalg.lstsq(Amat, b, rcond=None)[0]
    np.testing.assert_allclose(ilc.lift(law.update(G, u, e)), ilc.lift(u) + delta, rtol=1e-8,
                               atol=1e-10)
    Au, Be = law.affine_form(G).matrices()
    np.testing.assert_allclose(Au @ ilc.lift(u) + Be @ ilc.lift(e), ilc.lift(u) + delta,
                               rtol=1e-8, atol=1e-10)


def test_norm_optimal_with_exact_model_and_small_change_weight_converges_fast(rng):
    plant = random_plant(rng)
    G = LiftedSystem(plant, 40)
    res = ilc.simulate(G, NormOptimal(plant, change_weight=1e-8), np.ones(40), 3)
    assert res.error_norms[1] < 1e-5 * res.error_norms[0]


def test_law_errors():
    G = LiftedSystem(ct.ss(0.5, 1, 1, 0, 0.01), 10)
    with pytest.raises(TypeError, match="L must be an ilc learning operator"):
        UpdateLaw(0.5)
    with pytest.raises(TypeError, match="Q must be None, an ilc operator"):
        UpdateLaw(PType(1.0), Q="lowpass")
    G2 = LiftedSystem(ct.ss(0.5, [[1.0, 1.0]], [[1.0], [1.0]], np.zeros((2, 2)), 0.01), 10)
    with pytest.raises(DimensionError, match="Q must map the 2 inputs to themselves"):
        UpdateLaw(PType(1.0), Q=ct.ss(0.5, 1, 1, 0, 0.01)).update(G2, np.zeros((2, 10)),
                                                                  np.zeros((2, 10)))
    square = ilc.LTIFilter(ct.ss(0.5, [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]], 0.01))
    with pytest.raises(DimensionError, match="L maps 2 error signals to 1 inputs"):
        UpdateLaw(square).update(G2, np.zeros((2, 10)), np.zeros((2, 10)))
    law = UpdateLaw(PType(1.0))
    with pytest.raises(DimensionError, match=r"u must have shape \(1, 10\)"):
        law.update(G, np.zeros(11), np.zeros(10))
    with pytest.raises(DimensionError, match=r"e must have shape \(1, 10\)"):
        law.update(G, np.zeros(10), np.zeros((2, 10)))
    with pytest.raises(ValueError, match="e contains NaN"):
        law.update(G, np.zeros(10), np.full(10, np.nan))
    with pytest.raises(ValueError, match="input_weight must be non-negative and finite"):
        NormOptimal(ct.ss(0.5, 1, 1, 0, 0.01), input_weight=-1.0)
    with pytest.raises(ValueError, match="error_weight must be symmetric positive semi-definite"):
        NormOptimal(ct.ss(0.5, 1, 1, 0, 0.01), error_weight=[[1.0, 2.0], [0.0, 1.0]]).bind(G2)
    with pytest.raises(DimensionError, match=r"change_weight must have shape \(1, 1\)"):
        NormOptimal(ct.ss(0.5, 1, 1, 0, 0.01), change_weight=np.eye(2)).bind(G)
    singular = ct.ss(0.5, [[1.0, 1.0]], [[1.0], [1.0]], np.zeros((2, 2)), 0.01)  # rank-1 h_r
    with pytest.raises(ValueError, match="no unique minimiser"):
        NormOptimal(singular, change_weight=0.0).bind(G2)
    with pytest.raises(TypeError, match="model must be a python-control LTI system"):
        NormOptimal([1, 2])

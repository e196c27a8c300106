"""Constrained norm-optimal ILC: bounds hold on every trial, inactive bounds give NormOptimal."""

import control as ct
import numpy as np
import pytest

import ilc
from ilc.core.laws.constrained import SOLVER_TOLERANCE, _ConstrainedBound

TOL = 10 * SOLVER_TOLERANCE

PLANT = ct.ss([[0.9, 0.2], [0.0, 0.7]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0, 0.05)
MIMO = ct.ss([[0.8, 0.1], [0.0, 0.5]], [[1.0, 0.2], [0.1, 1.0]], [[1.0, 0.0], [0.3, 1.0]],
             0.0, 0.05)


def _signals(G, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.standard_normal((G.n_inputs, G.N)), rng.standard_normal((G.n_outputs, G.N)))


@pytest.mark.parametrize("kind", ["siso", "mimo", "ltv", "matrix"])
def test_inactive_bounds_give_norm_optimal(kind):
    N = 20 if kind == "matrix" else 40
    G = ilc.LiftedSystem(MIMO, N) if kind == "mimo" else ilc.LiftedSystem(PLANT, N)
    model = G
    if kind == "ltv":
        T = N + G.delay
        model = ilc.LiftedSystem.time_varying(
            *(np.broadcast_to(np.asarray(m, float), (T, *np.shape(m)))
              for m in (PLANT.A, PLANT.B, PLANT.C, PLANT.D)), 0.05)
    elif kind == "matrix":
        model = ilc.LiftedMatrix(G.matrix, 1, 1, 0.05, delay=G.delay)
    u, e = _signals(G)
    weights = {"change_weight": 0.1, "input_weight": 0.01}
    ref = ilc.NormOptimal(G, **weights, step=0.7).update(G, u, e)
    big = (-1e6, 1e6)
    S = ct.ss(0.5, np.ones((1, G.n_inputs)), 1.0, 0.0, 0.05)
    law = ilc.ConstrainedNormOptimal(model, **weights, step=0.7, input_bounds=big,
                                     rate_bounds=big, output_bounds=big,
                                     constrained_outputs=[(S, *big)])
    got = law.update(G, u, e, reference=np.zeros((G.n_outputs, N)))
    np.testing.assert_allclose(got, ref, atol=1e-8 * np.abs(ref).max())


def test_qpoases_and_the_condensed_qp_agree_with_the_sparse_qp():
    G = ilc.LiftedSystem(PLANT, 30)
    r = ilc.smooth_step(30, 0.05)
    e = r.copy()
    u = np.zeros(30)
    kw = {"change_weight": 1e-3, "input_bounds": (-0.1, 0.12), "rate_bounds": (-0.03, 0.03),
          "output_bounds": (None, 0.7)}
    sparse = ilc.ConstrainedNormOptimal(G, **kw).update(G, u, e, reference=r)
    qpoases = ilc.ConstrainedNormOptimal(G, **kw, solver="qpoases").update(G, u, e, reference=r)
    law = ilc.ConstrainedNormOptimal(G, **kw)
    condensed = _ConstrainedBound(law, G, condensed=True)
    assert condensed.nw == 30 and _ConstrainedBound(law, G).nw > 30
    condensed.set_reference(r[None])
    dense = condensed.update(u[None], e[None])[0]
    assert np.max(sparse) == pytest.approx(0.12, abs=TOL)  # the bound is active
    np.testing.assert_allclose(qpoases, sparse, atol=1e-6)
    np.testing.assert_allclose(dense, sparse, atol=1e-6)


@pytest.fixture(scope="module")
def bounded_run():
    N = 60
    G = ilc.LiftedSystem(PLANT, N)
    r = 0.9 * ilc.smooth_step(N, 0.05, fraction=0.3)
    lo_u = np.full((1, N), -0.05)
    S = ct.ss(0.6, 1.0, 0.5, 1.0, 0.05)  # an actuator signal z = S u
    law = ilc.ConstrainedNormOptimal(G, change_weight=1e-4, input_bounds=(lo_u, 0.14),
                                     rate_bounds=(-0.02, 0.02), output_bounds=(-0.01, 0.85),
                                     constrained_outputs=[(S, -0.1, 0.3)])
    res = ilc.simulate(G, law, r, trials=4)
    return G, S, res


def test_every_bound_holds_on_every_trial(bounded_run):
    G, S, res = bounded_run
    Sl = ilc.LiftedSystem(S, G.N, delay=0)
    for u, y in zip(res.inputs[1:], res.outputs[1:], strict=True):
        assert u.min() >= -0.05 - TOL and u.max() <= 0.14 + TOL
        assert np.abs(np.diff(u)).max() <= 0.02 + TOL
        assert y.min() >= -0.01 - TOL and y.max() <= 0.85 + TOL
        z = Sl.apply(u[0])
        assert z.min() >= -0.1 - TOL and z.max() <= 0.3 + TOL
    assert res.outputs[-1].max() == pytest.approx(0.85, abs=1e-4)  # the output bound is active


def test_the_cost_decreases_monotonically_with_an_exact_model(bounded_run):
    _, _, res = bounded_run
    # u_k is feasible, so u_{k+1} = u_k is: the error cannot grow (Wd small)
    assert np.all(np.diff(res.error_norms) <= 1e-6 * res.error_norms[0])
    assert res.error_norms[-1] < 0.8 * res.error_norms[0]


def test_constrained_output_with_the_reference_as_input():
    N = 30
    G = ilc.LiftedSystem(PLANT, N)
    r = 0.5 * np.ones(N)
    S = ct.ss([], [], [], [[1.0, 2.0]], 0.05)  # z = u + 2 r (static)
    law = ilc.ConstrainedNormOptimal(G, change_weight=1e-6, constrained_outputs=[(S, None, 1.05)])
    u = law.update(G, np.zeros(N), r - 0.0, reference=r)
    assert (u + 2 * r).max() == pytest.approx(1.05, abs=TOL)
    offset = np.full((1, N), 1.0)
    law = ilc.ConstrainedNormOptimal(G, change_weight=1e-6,
                                     constrained_outputs=[(ct.ss([], [], [], 1.0, 0.05), None,
                                                           1.05, offset)])
    assert law.update(G, np.zeros(N), r).max() == pytest.approx(0.05, abs=TOL)


def test_infeasible_bounds_are_named():
    G = ilc.LiftedSystem(PLANT, 20)
    law = ilc.ConstrainedNormOptimal(G, input_bounds=(-0.01, 0.01), output_bounds=(0.5, None))
    with pytest.raises(ilc.InfeasibleError, match="input_bounds, output_bounds cannot all hold"):
        law.update(G, np.zeros(20), np.ones(20), reference=np.ones(20))
    dead = ct.ss(0.5, 0.0, 1.0, 0.0, 0.05)  # the input never reaches z; z = offset = 2
    law = ilc.ConstrainedNormOptimal(
        G, constrained_outputs=[(dead, None, 1.0, np.full((1, 20), 2.0))])
    with pytest.raises(ilc.InfeasibleError,
                       match=r"constrained_outputs\[0\] cannot be met by any input"):
        law.update(G, np.zeros(20), np.ones(20))


def test_errors_name_the_argument():
    G = ilc.LiftedSystem(PLANT, 10)
    with pytest.raises(ValueError, match="input_bounds has lower bound 1 above upper bound 0"):
        ilc.ConstrainedNormOptimal(G, input_bounds=(1.0, 0.0)).bind(G)
    with pytest.raises(ValueError,
                       match="solver must be one of 'hpipm', 'osqp', 'qpoases', got 'gurobi'"):
        ilc.ConstrainedNormOptimal(G, solver="gurobi")
    with pytest.raises(ValueError, match=r"step must be a number in \(0, 1\]"):
        ilc.ConstrainedNormOptimal(G, step=1.5)
    with pytest.raises(TypeError, match="rate_bounds must be a pair"):
        ilc.ConstrainedNormOptimal(G, rate_bounds=0.1)
    with pytest.raises(TypeError, match=r"constrained_outputs\[0\] must be \(system, lo, hi\)"):
        ilc.ConstrainedNormOptimal(G, constrained_outputs=[(PLANT, 1.0)])
    with pytest.raises(TypeError, match=r"constrained_outputs\[0\]: the system must be a discrete"):
        ilc.ConstrainedNormOptimal(G, constrained_outputs=[(np.eye(1), 0, 1)])
    with pytest.raises(ilc.DimensionError, match="must have 1 inputs .* or 2"):
        ilc.ConstrainedNormOptimal(
            G, constrained_outputs=[(ct.ss([], [], [], [[1.0, 1.0, 1.0]], 0.05), 0, 1)]).bind(G)
    with pytest.raises(ilc.DimensionError, match=r"output_bounds \(upper bound\) must have shape"):
        ilc.ConstrainedNormOptimal(G, output_bounds=(0.0, np.ones(3))).bind(G)
    law = ilc.ConstrainedNormOptimal(G, output_bounds=(None, 1.0))
    with pytest.raises(ValueError, match="output_bounds need the reference"):
        law.update(G, np.zeros(10), np.ones(10))
    with pytest.raises(TypeError, match="not an affine law"):
        ilc.convergence(G, law)
    assert repr(law) == "ConstrainedNormOptimal(bounds=[output_bounds], step=1, solver='hpipm')"

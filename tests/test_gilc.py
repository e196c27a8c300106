"""The swing-up of gILC's tutorials, without feedback: the nonlinear laws' defaults learn it.

The setting is :func:`ilc.nonlinear.open_loop_swing_up`; ``analysis/bench_gilc.py`` runs
both tutorials in full and writes ``analysis/results/bench_gilc.md``.  Here the default
:class:`~ilc.OptimalNonlinearILC` runs the full unconstrained tutorial against gILC's
norms, and the other claims run on the same motion sampled at 100 Hz (N = 398), which
shows the same picture (a second held upright open loop) at a fifth of the cost.
"""

import importlib.util
import json
import pathlib
import warnings

import numpy as np
import pytest
import scipy.optimize as sopt

import ilc
from ilc.core.signals import lift
from ilc.nonlinear import open_loop_swing_up, pendulum_swing_up
from ilc.nonlinear.sparse_step import _ipopt, _structure, gauss_newton_step

_ROOT = pathlib.Path(__file__).parents[1]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_gilc",
                                                  _ROOT / "analysis" / "bench_gilc.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _model_optimal(setting, **kwargs):
    """gILC's first trial: the tracking NLP on the model (the default law's first update
    on the model itself, from zero)."""
    law = ilc.OptimalNonlinearILC(setting.model, **kwargs)
    return ilc.simulate(setting.model, law, setting.reference, 1).inputs[-1]


@pytest.fixture(scope="module")
def coarse():
    setting = open_loop_swing_up(38, 6, 100, 100, rate=100.0)
    return setting, _model_optimal(setting)


def _run(setting, law, trials, start, on="plant"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ilc.DivergenceWarning)
        return ilc.simulate(setting.plant if on == "plant" else setting.model, law,
                            setting.reference, trials, initial_input=start)


def test_open_loop_swing_up_errors():
    with pytest.raises(ValueError, match="rest must be an integer >= 2, got 1"):
        open_loop_swing_up(rest=1)
    with pytest.raises(TypeError, match="ramp must be an integer, got float 2.5"):
        open_loop_swing_up(ramp=2.5)
    with pytest.raises(ValueError, match="rate must be positive and finite, got 0.0"):
        open_loop_swing_up(rate=0.0)
    with pytest.raises(TypeError, match=r"unknown parameter\(s\) \['stiffness'\]"):
        open_loop_swing_up(stiffness=1.0)


def test_default_optimal_law_matches_gilc_on_its_tutorial(bench):
    setting = open_loop_swing_up()
    u_model = _model_optimal(setting)
    assert np.linalg.norm(setting.model(u_model) - setting.reference) < 1e-8
    res = ilc.simulate(setting.plant, ilc.OptimalNonlinearILC(setting.model),
                       setting.reference, 4, initial_input=u_model)  # the reference: simulate's
    np.testing.assert_allclose(res.error_norms, bench.GILC["unbounded"]["error_norms"],
                               rtol=bench.RTOL_GILC)


def test_output_correction_learns_under_feedback_not_open_loop(coarse):
    setting, u_model = coarse
    default = _run(setting, ilc.OptimalNonlinearILC(setting.model), 4, u_model).error_norms
    output = _run(setting, ilc.OptimalNonlinearILC(setting.model, correction="output"), 4,
                  u_model).error_norms
    assert np.all(np.diff(default) < 0) and default[-1] < 1e-4 * default[0]
    assert np.any(np.diff(output) > 0) and output[-1] > 0.1 * output[0]
    # under PD feedback (the model's trajectory stays near the plant's) both corrections learn
    pd = pendulum_swing_up(duration=0.2)
    u_pd = _model_optimal(pd)
    for correction in ("input", "output"):
        norms = _run(pd, ilc.OptimalNonlinearILC(pd.model, correction=correction), 2,
                     u_pd).error_norms
        assert norms[-1] < 1e-3 * norms[0], correction


def test_newton_from_zero_on_the_model_decreases_every_trial(coarse):
    setting, _ = coarse
    law = ilc.NewtonILC(setting.model)
    res = _run(setting, law, 6, None, on="model")
    norms = res.error_norms
    k = int(np.argmax(norms < 1e-9))
    assert norms[k] < 1e-9 and k <= 6
    assert np.all(np.diff(norms[:k + 1]) < 0)
    # on the model the predicted error is the next trial's error
    predicted = [r.predicted_error for r in res.log]
    np.testing.assert_allclose(predicted[:k], norms[1:k + 1], rtol=1e-6, atol=1e-12)
    assert all(r.step_length > 0 for r in res.log[:k])
    # without the correction and the globalisation the first step throws the model off
    old = ilc.NewtonILC(setting.model, correction="output", globalization="none")
    assert _run(setting, old, 1, None, on="model").error_norms[1] > 10 * norms[0]


def test_newton_learns_the_open_loop_swing_up_from_the_model_optimal_input(coarse):
    setting, u_model = coarse
    norms = _run(setting, ilc.NewtonILC(setting.model), 4, u_model).error_norms
    assert np.all(np.diff(norms) < 0) and norms[-1] < 1e-4 * norms[0]
    output = _run(setting, ilc.NewtonILC(setting.model, correction="output"), 4,
                  u_model).error_norms
    assert output[-1] > 0.1 * output[0]


def test_bounded_newton_holds_the_bound_and_learns(coarse):
    setting, u_model = coarse
    bound = 2.0
    assert np.abs(u_model).max() > 1.2 * bound  # the bound is active
    law = ilc.NewtonILC(setting.model, input_bounds=(-bound, bound))
    res = _run(setting, law, 3, np.clip(u_model, -bound, bound))
    assert np.all(np.abs(res.inputs) <= bound + 1e-12)
    assert np.abs(res.inputs[-1]).max() > bound - 1e-6
    assert res.error_norms[-1] < 0.01 * res.error_norms[0]
    assert all(r.predicted_error < r.model_error for r in res.log)  # on the model


def test_bounded_step_interior_point_against_two_other_solvers():
    rng = np.random.default_rng(5)
    N, r, nx = 25, 1, 2
    T = N + r
    A = np.eye(nx) + 0.2 * rng.standard_normal((T, nx, nx))  # unstable in places
    B, C = rng.standard_normal((T, nx, 1)), rng.standard_normal((T, 1, nx))
    D = np.zeros((T, 1, 1))
    e = 3 * rng.standard_normal((1, N))
    J = ilc.LTVSystem(A, B, C, D, 0.1, delay=r).matrix
    lam = 1e-6 * np.linalg.norm(J, 2) ** 2
    lo, hi = -0.3 - 0.1 * rng.random((1, N)), 0.3 * np.ones((1, N))
    lo[0, 3] = -np.inf  # one side unbounded
    step, its = gauss_newton_step(A, B, C, D, e, lam, (lo, hi))
    assert its < 80 and np.all(step >= lo) and np.all(step <= hi)
    assert np.sum((step <= lo + 1e-9) | (step >= hi - 1e-9)) >= 3  # bounds active

    def cost(d):
        return np.sum((lift(e) - J @ lift(d)) ** 2) + lam * np.sum(d**2)

    # a dense bounded-variable least squares (scipy's BVLS, an active-set method)
    dense = sopt.lsq_linear(np.vstack([J, np.sqrt(lam) * np.eye(N)]),
                            np.r_[lift(e), np.zeros(N)], bounds=(lo.ravel(), hi.ravel()),
                            method="bvls", tol=1e-14).x
    M, Eq, nz_u = _structure(A, B, C, D, N, r)
    import scipy.sparse as sp
    H = (M.T @ M + sp.diags(np.r_[np.full(nz_u, lam), np.zeros(M.shape[1] - nz_u)])).tocsc()
    by_ipopt = _ipopt(H, Eq, M.T @ lift(e), nz_u, lo.ravel(), hi.ravel(), 1e-12)[0][:nz_u]
    for other in (dense, by_ipopt):
        assert abs(cost(step) - cost(other[None])) <= 1e-8 * cost(other[None])
        np.testing.assert_allclose(step.ravel(), other, atol=1e-5)


def test_learner_gives_the_reference_to_the_law(coarse):
    setting, u_model = coarse
    r = setting.reference
    res = _run(setting, ilc.OptimalNonlinearILC(setting.model), 1, u_model)
    learner = ilc.Learner(ilc.OptimalNonlinearILC(setting.model), reference=r, dt=setting.dt,
                          delay=2, initial_input=u_model)
    raw = np.r_[0.0, 0.0, setting.plant(u_model[0])]  # the angle at rest for two samples
    np.testing.assert_allclose(learner.next_input(raw), res.inputs[1, 0], rtol=1e-7,
                               atol=1e-9)


def test_the_benchmark_file_states_what_its_numbers_show(bench):
    results = _ROOT / "analysis" / "results"
    data = json.loads((results / "bench_gilc.json").read_text())
    assert (results / "bench_gilc.md").read_text() == bench.render(data)
    assert data["gilc"] == bench.GILC and data["rtol_gilc"] == bench.RTOL_GILC
    assert bench.deviation_from_gilc(data) <= bench.RTOL_GILC
    rows = data["rows"]

    def norms(prefix, tutorial="unbounded", target="plant"):
        return np.array(bench._row(data, prefix, tutorial, target)["error_norms"])

    newton, zero = norms("NewtonILC(model)  [default"), norms("NewtonILC(model), from", "unbounded",
                                                              "model")
    assert np.all(np.diff(newton) < 0) and newton[-1] < 1e-3 * newton[0]
    assert np.all(np.diff(zero) < 0)
    assert norms("NewtonILC, unglobalised, from zero", target="model")[1] > 10 * zero[0]
    assert norms("OptimalNonlinearILC(model, correction='output')")[-1] > 0.1 * newton[0]
    bound = data["bound"]
    for name, row in rows.items():
        if row["tutorial"] == "bounded":
            assert row["max_input"] <= bound + 1e-9, name
            assert row["error_norms"][-1] < 0.01 * row["error_norms"][0], name

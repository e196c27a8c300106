import math
import warnings

import control as ct
import numpy as np
import pandas as pd
import pytest

import ilc
from ilc.core.signals import smooth_step
from ilc.reporting.comparison import (
    CERTIFICATE_COLUMNS,
    arimoto_gain,
    compare,
    default_laws,
    frequency_curves,
    q_cutoff,
)
from ilc.reporting.examples import flexible_servo, model_parameters
from ilc.reporting.markdown import to_markdown


@pytest.fixture(scope="module")
def comparison():
    return compare(N=80, trials=8)


@pytest.fixture(scope="module")
def table(comparison):
    return comparison.to_frame()


def test_rows_and_columns(table):
    assert isinstance(table, pd.DataFrame)
    names = list(table.index)
    for prefix in ("P-type", "D-type", "PD-type", "model inverse (exact)",
                   "model inverse (10 % error)", "model inverse (50 % error)", "gradient",
                   "norm-optimal"):
        assert any(n.startswith(prefix) for n in names), prefix
    assert any(n.endswith("+ Q") for n in names)
    assert set(CERTIFICATE_COLUMNS) <= set(table.columns)
    assert {"trials_to_tolerance", "final_error", "worst_error", "noise_gain"} <= set(table.columns)


def test_certificate_columns_agree_with_convergence(comparison, table):
    G, laws = comparison.lifted, comparison.laws
    for name, law in laws.items():
        rep = ilc.convergence(G, law, np.tile(smooth_step(G.N, G.dt), (1, 1)))
        for col in CERTIFICATE_COLUMNS:
            a, b = table.loc[name, col], getattr(rep, col)
            if isinstance(b, str) or b is None:
                assert a == b or (b is None and (a is None or math.isnan(a)))
            else:
                assert a == pytest.approx(b, rel=1e-12), (name, col)


def test_simulation_columns_agree_with_simulate(comparison, table):
    G, laws = comparison.lifted, comparison.laws
    ref = smooth_step(G.N, G.dt)
    for name, law in laws.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ilc.DivergenceWarning)
            res = ilc.simulate(G, law, ref, 8)
            noisy = ilc.simulate(G, law, ref, 8, noise=1e-4, seed=0)
        np.testing.assert_allclose(comparison.runs[name].error_norms, res.error_norms)
        np.testing.assert_array_equal(comparison.noisy_runs[name].errors, noisy.errors)
        if not (res.diverged or noisy.diverged):  # the noise gain, by hand
            tail = noisy.true_errors[-2:] - res.true_errors[-1]
            assert table.loc[name, "noise_gain"] == pytest.approx(
                np.sqrt(np.mean(tail ** 2)) / 1e-4, rel=1e-12)
        assert table.loc[name, "diverged"] == res.diverged
        if not res.diverged:
            assert table.loc[name, "final_error"] == pytest.approx(
                res.error_norms[-1] / res.error_norms[0])
            assert table.loc[name, "worst_error"] == pytest.approx(
                res.error_norms.max() / res.error_norms[0])
            hit = table.loc[name, "trials_to_tolerance"]
            assert (hit is None or math.isnan(hit)) == (res.first_below(1e-3) is None)


def test_better_models_learn_faster(table):
    t = table["trials_to_tolerance"]
    assert t["model inverse (exact)"] == 1
    assert t["model inverse (exact)"] <= t["model inverse (10 % error)"] \
        <= t["model inverse (50 % error)"]


def test_user_plant_model_and_laws():
    plant = ct.c2d(ct.tf([40.0], [1.0, 4.0, 40.0]), 0.01)
    model = ct.c2d(ct.tf([50.0], [1.0, 5.0, 45.0]), 0.01)
    df = compare(plant, model, N=50, trials=4).to_frame()
    assert "model inverse (model)" in df.index and "model inverse (exact)" in df.index
    laws = {"mine": ilc.UpdateLaw(ilc.ModelInverse(model, gain=0.5))}
    mine = compare(ilc.LiftedSystem(plant, 40), laws=laws, trials=3)
    assert list(mine.laws) == ["mine"] and mine.gain_rules == {"mine": "given"}
    md = mine.to_markdown()
    assert md.splitlines()[0].startswith("| law | verdict |") and "| mine |" in md
    assert to_markdown(mine) == md and to_markdown(mine.to_frame(), ["verdict"]) \
        == mine.to_markdown(["verdict"])
    with pytest.raises(TypeError, match=r"model\['bad'\] must be a python-control LTI system"):
        compare(plant, {"bad": "model"}, N=20)
    with pytest.raises(ilc.NotDiscreteError, match="^model is a continuous-time system"):
        compare(plant, ct.tf([1.0], [1.0, 1.0]), N=20)
    with pytest.raises(ValueError, match="model has sample time dt = 0.02, but the plant"):
        compare(plant, ct.c2d(ct.tf([1.0], [1.0, 1.0]), 0.02), N=20)
    with pytest.raises(ilc.DimensionError, match="default laws of compare need a square plant"):
        compare(ct.ss(0.5, 1.0, [[1.0], [2.0]], 0.0, 0.01), N=20)
    with pytest.raises(ilc.DimensionError, match=r"reference must have shape \(1, 40\)"):
        compare(ilc.LiftedSystem(plant, 40), laws=laws, reference=np.ones(3))


def test_gain_and_cutoff_rules():
    G = ilc.LiftedSystem(flexible_servo(), 60)
    gi = ilc.gain_interval(G, "d")
    assert arimoto_gain(G, "d") == (gi.best_gain if gi.monotone else sum(gi.asymptotic) / 2)
    worst = flexible_servo(params=model_parameters(0.5))
    fc = q_cutoff(G, worst)
    w = 2 * np.pi * np.array([0.99 * fc, fc])
    Hm = G.lifted_like(worst).frequency_response(w)[0, 0]
    s = np.abs(1 - G.frequency_response(w)[0, 0] / Hm)
    assert s[0] < 1 <= s[1] * (1 + 1e-3)
    assert q_cutoff(G, G.plant) is None  # the exact model never stops reducing the error
    laws = default_laws(G, {"exact": G.plant, "50 %": worst}, cutoff_hz=5.0)
    curves = frequency_curves(G, laws, np.array([1.0, 10.0]))
    assert curves["model inverse (exact)"] == pytest.approx([0, 0], abs=1e-12)


def test_a_spectral_radius_is_printed_to_the_digits_its_certificate_knows():
    from ilc.reporting.markdown import format_known

    assert format_known(0.7617562840949563, 1e-12) == "0.762"
    assert format_known(0.7617562840949563, 4e-3) == "≈0.76"
    assert format_known(0.7617562840949563, 0.04) == "≈0.8"
    assert format_known(0.7559530521319116, 1.2e4) == "unknown (ill-conditioned)"
    assert format_known(2.5e-16, 4.4e-15) == "≈0" and format_known(0.5, None) == "0.5"
    # two values the tolerance cannot tell apart (1 and 2 BLAS threads) print alike
    assert format_known(0.7617562840949563, 0.01) == format_known(0.7559530521319116, 0.01) \
        == "≈0.76"
    table = pd.DataFrame({"spectral_radius": [0.7617562840949563]}, index=["D + Q"])
    assert "| D + Q | unknown (ill-conditioned) |" in to_markdown(table,
                                                                  accuracy={"D + Q": 1.2e4})
    assert "| D + Q | 0.762 |" in to_markdown(table)  # no accuracy given: 3 digits


def test_the_servo_findings_are_the_tables_numbers(comparison, table):
    """What the report's sentences state, read again from the table by hand."""
    from ilc.reporting.study import LinearStudy

    f = LinearStudy(comparison, np.array([1.0]), {}, 8).findings
    t = table["trials_to_tolerance"]
    for m in ("exact", "10 % error", "50 % error"):
        assert f.model_trials[m] == t[f"model inverse ({m})"]
    assert f.better_model_faster == bool(t["model inverse (exact)"]
                                         <= t["model inverse (10 % error)"]
                                         <= t["model inverse (50 % error)"])
    assert f.p_type.startswith("P-type") and not f.p_type.endswith("+ Q")
    for key in ("spectral_radius", "transient_growth", "final_error", "diverged"):
        assert f.p_row[key] == table.loc[f.p_type, key]
    assert f.filtered["frequency_bound"] == table.loc["model inverse (50 % error) + Q",
                                                      "frequency_bound"]
    reached = t[~table["diverged"]].dropna()
    assert f.fastest == (reached.idxmin(), int(reached.min())) == comparison.fastest

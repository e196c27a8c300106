"""The trial-by-trial learner: same inputs as simulate, safety limits, certificates, errors."""

import pickle
import re
from pathlib import Path

import control as ct
import numpy as np
import pytest

import ilc
from ilc import DimensionError, SafetyLimits, UnsafeUpdateError

DT, N = 0.01, 30
PLANT = ct.c2d(ct.tf([40.0], [1.0, 4.0, 40.0]), DT)
MODEL = ct.c2d(ct.tf([50.0], [1.0, 5.0, 45.0]), DT)
REF = np.sin(np.linspace(0, np.pi, N))


def machine(G, d=0.0):
    """The plant in plant time: N + delay samples of output for an input (nu, N)."""
    def run(u):
        u2 = np.atleast_2d(u)
        y = G.apply(u2) + d
        return np.concatenate([np.zeros((G.n_outputs, G.delay)), y], axis=1)
    return run


def campaign(learner, run, trials):
    u = learner.first_input()
    for _ in range(trials):
        u = learner.next_input(run(u))
    return u


@pytest.mark.parametrize("law", [
    ilc.UpdateLaw(ilc.PDType(0.5, 0.002)),
    ilc.UpdateLaw(ilc.ModelInverse(MODEL, gain=0.8), Q=ilc.ZeroPhaseLowPass(20.0)),
    ilc.NormOptimal(MODEL, change_weight=0.1),
], ids=["PD", "model-inverse+Q", "norm-optimal"])
def test_fifty_trials_through_the_learner_give_simulates_inputs(law):
    G = ilc.LiftedSystem(PLANT, N)
    d = 0.1 * np.cos(np.linspace(0, 1, N))
    res = ilc.simulate(G, law, REF, trials=50, disturbance=d)
    learner = ilc.Learner(law, reference=REF, dt=DT)
    assert (learner.N, learner.delay, learner.measured_samples) == (N, 1, N + 1)
    campaign(learner, machine(G, d), 51)              # trials 0 .. 50, as simulate runs
    h = learner.history
    assert np.array_equal(h.inputs, res.inputs)       # bit for bit
    assert np.array_equal(h.errors, res.errors)
    np.testing.assert_allclose(h.error_norms, res.error_norms, rtol=1e-14)
    nxt = law.update(G, res.inputs[-1][0], res.errors[-1][0])
    assert np.array_equal(learner.pending_input, nxt)


def test_a_time_domain_machine_under_the_learner_agrees_with_the_lifted_simulation():
    law = ilc.UpdateLaw(ilc.ModelInverse(MODEL, gain=0.8))
    G = ilc.LiftedSystem(PLANT, N)
    res = ilc.simulate(G, law, REF, trials=20)
    learner = ilc.Learner(law, reference=REF)        # N, dt and delay from the law's model
    t = np.arange(N + 1) * DT
    campaign(learner, lambda u: ct.forced_response(PLANT, t, np.append(u, 0.0)).outputs, 21)
    np.testing.assert_allclose(learner.history.inputs, res.inputs, rtol=1e-9, atol=1e-12)
    assert learner.history.error_norms[-1] < 1e-3 * learner.history.error_norms[0]


def test_mimo_learner_and_certificate():
    rng = np.random.default_rng(2)
    P = ct.ss(np.diag([0.9, 0.7]), np.eye(2) + 0.1 * rng.normal(size=(2, 2)), np.eye(2),
              np.zeros((2, 2)), DT)
    law = ilc.UpdateLaw(ilc.PType(0.6 * np.eye(2)))
    G = ilc.LiftedSystem(P, N)
    ref = np.vstack([REF, -REF])
    learner = ilc.Learner(law, plant=P, reference=ref)
    campaign(learner, machine(G), 11)
    res = ilc.simulate(G, law, ref, trials=10)
    assert np.array_equal(learner.history.inputs, res.inputs)
    rep, cert = ilc.convergence(G, law, ref), learner.certificate()
    assert (cert.verdict, cert.spectral_radius) == (rep.verdict, rep.spectral_radius)
    ratios = res.error_norms[1:] / res.error_norms[:-1]
    assert np.all(ratios <= cert.error_monotone_bound * (1 + 1e-9))
    assert learner.pending_input.shape == (2, N)


def test_refused_input_limits_are_raised_recorded_and_the_last_safe_input_offered(tmp_path):
    G = ilc.LiftedSystem(PLANT, N)
    run = machine(G)
    law = ilc.UpdateLaw(ilc.PType(0.5))
    learner = ilc.Learner(law, reference=REF, dt=DT, limits=SafetyLimits(change=0.55),
                          record=tmp_path / "r.h5")
    u1 = learner.next_input(run(learner.first_input()))
    with pytest.raises(UnsafeUpdateError, match=r"change: \|u_next − u\| reaches") as exc:
        for _ in range(8):                             # the changes grow from the 5th trial
            learner.next_input(run(learner.pending_input))
    k = exc.value.trial
    assert k == 5
    assert np.array_equal(exc.value.last_safe_input, learner.history.inputs[k, 0])
    assert np.array_equal(learner.pending_input, exc.value.last_safe_input)
    assert np.max(np.abs(exc.value.proposed_input - learner.history.inputs[k, 0])) > 0.55
    assert learner.refused == [(k, exc.value.reason)]
    rec = ilc.read_record(tmp_path / "r.h5")
    assert rec.status[k] == 1 and rec.reasons[k] == exc.value.reason
    assert rec.refused == [(k, exc.value.reason)] and np.array_equal(rec.next_inputs[0, 0], u1)
    np.testing.assert_array_equal(rec.proposed_inputs[k], exc.value.proposed_input)


@pytest.mark.parametrize(("limits", "message"), [
    (SafetyLimits(amplitude=0.2), r"amplitude: \|u\| reaches [\d.]+ on input 0 at sample \d+, "
                                  "the limit is 0.2"),
    (SafetyLimits(rate=[1.0]), r"rate: \|Δu/dt\| reaches"),
])
def test_amplitude_and_rate_limits(limits, message):
    learner = ilc.Learner(ilc.UpdateLaw(ilc.PType(0.5)), reference=REF, dt=DT, limits=limits)
    run = machine(ilc.LiftedSystem(PLANT, N))
    with pytest.raises(UnsafeUpdateError, match=message):
        for _ in range(20):
            learner.next_input(run(learner.pending_input))


def test_an_error_that_grew_is_refused_and_learning_resumes_from_the_last_safe_input():
    G = ilc.LiftedSystem(PLANT, N)
    run = machine(G)
    learner = ilc.Learner(ilc.UpdateLaw(ilc.PType(0.5)), reference=REF, dt=DT,
                          limits=SafetyLimits(error_growth=2.0))
    u0 = learner.first_input()
    u1 = learner.next_input(run(u0))
    bumped = run(u1)
    bumped[0, 5:] += 5.0                               # a bad trial: a knock on the machine
    with pytest.raises(UnsafeUpdateError, match="error growth: the error norm") as exc:
        learner.next_input(bumped)
    assert exc.value.proposed_input is None and exc.value.trial == 1
    assert np.array_equal(learner.pending_input, u0)   # the input of the last good trial
    u = learner.next_input(run(learner.pending_input))  # learning continues from there
    assert np.array_equal(u, u1) and learner.trials == 3


def test_a_non_finite_proposal_is_refused():
    learner = ilc.Learner(ilc.UpdateLaw(ilc.PType(1e308)), reference=10 * REF, dt=DT)
    with pytest.raises(UnsafeUpdateError, match="not finite"):
        learner.next_input(machine(ilc.LiftedSystem(PLANT, N))(learner.first_input()))


def test_laws_pickle_after_binding():
    G = ilc.LiftedSystem(PLANT, N)
    law = ilc.UpdateLaw(ilc.PType(0.5), Q=ilc.ZeroPhaseLowPass(20.0))
    u = law.update(G, np.zeros(N), REF)
    again = pickle.loads(pickle.dumps(law))
    assert np.array_equal(again.update(G, np.zeros(N), REF), u)


def _args(**kwargs):
    return kwargs


def test_bad_learner_arguments_are_named(tmp_path):
    law = ilc.UpdateLaw(ilc.PType(0.5))
    cases = [
        (_args(law=object(), reference=REF, dt=DT), TypeError, "law must be an ilc update law"),
        (_args(law=law, reference=REF), ValueError, "dt .the sample time. is needed"),
        (_args(law=law, reference=REF, dt=-1.0), ValueError, "dt must be a positive"),
        (_args(law=law, reference=REF, dt=DT, N=10), DimensionError, "reference has 30 samples"),
        (_args(law=law, reference=REF, dt=DT, delay=-1), ValueError, "delay must be"),
        (_args(law=law, reference=REF, plant="servo"), TypeError, "plant must be a python"),
        (_args(law=law, reference=REF, plant=PLANT, dt=0.02), ValueError, "differs from the "
         "model's sample time"),
        (_args(law=law, reference=REF, dt=DT, limits={"amplitude": 1}), TypeError,
         "limits must be an ilc.SafetyLimits"),
        (_args(law=law, reference=REF, dt=DT, limits=SafetyLimits(amplitude=[1.0, 2.0])),
         DimensionError, r"limits.amplitude must be a scalar or have shape \(1,\)"),
        (_args(law=law, reference=REF, dt=DT, limits=SafetyLimits(amplitude=0.1),
              initial_input=np.ones(N)), ValueError, "initial_input breaks the safety limits"),
        (_args(law=law, reference=REF, dt=DT, record=tmp_path / "m.h5", metadata={"x": object()}),
         TypeError, "metadata must be a dict of JSON values"),
        (_args(law=ilc.UpdateLaw(ilc.PType(np.ones((1, 2)))), reference=REF, dt=DT),
         DimensionError, r"gain must have shape \(1, 1\)"),
    ]
    for kwargs, error, message in cases:
        with pytest.raises(error, match=message):
            ilc.Learner(kwargs.pop("law"), **kwargs)
    learner = ilc.Learner(law, reference=REF, dt=DT)
    with pytest.raises(DimensionError, match=r"plant time 0 .. 30 \(N \+ delay = 30 \+ 1"):
        learner.next_input(np.zeros(N))
    with pytest.raises(ValueError, match="certificate.. needs a model of the machine"):
        learner.certificate()
    assert repr(learner) == "Learner(UpdateLaw, N=30, dt=0.01, delay=1, trials=0)"
    assert learner.history.inputs.shape == (0, 1, N)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"amplitude": -1.0}, "amplitude must be positive"),
    ({"rate": [1.0, 0.0]}, "rate must be positive"),
    ({"error_growth": 1.0}, "error_growth must be a factor > 1"),
    ({"change": [[1.0]]}, "change must have 0 or 1 dimension"),
])
def test_bad_safety_limits_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SafetyLimits(**kwargs)
    assert repr(SafetyLimits(amplitude=1.0, error_growth=3.0)) == (
        "SafetyLimits(amplitude=1.0, error_growth=3.0)")


def test_readme_trial_by_trial_example_runs_in_under_15_lines(tmp_path, monkeypatch, capsys):
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    (code,) = [b for b in re.findall(r"```python\n(.*?)```", readme, flags=re.S)
               if "ilc.Learner" in b]
    assert len(code.strip().splitlines()) < 15
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    learner = ns["learner"]
    norms = learner.history.error_norms
    assert learner.trials == 10 and norms[-1] < 1e-3 * norms[0]       # "below 0.1 %"
    assert np.array_equal(learner.first_input(), ns["u"])             # resumed: the same input
    assert "After ten trials the error is below 0.1 % of the first trial's" in readme
    assert capsys.readouterr().out.startswith("10 [")

"""The shared argument checkers of ``ilc._validate`` and the read-only, unaliased results."""

import dataclasses

import control as ct
import numpy as np
import pytest

import ilc
from ilc import _validate as v
from ilc import tasks

NAN = float("nan")


@pytest.mark.parametrize(("call", "error", "message"), [
    (lambda: v.real_scalar("2", "gain"), TypeError, "gain must be a real number, got str '2'"),
    (lambda: v.real_scalar(True, "gain"), TypeError, "gain must be a real number, got bool"),
    (lambda: v.real_scalar(None, "gain"), TypeError, "gain must be a real number, got NoneType"),
    (lambda: v.real_scalar(1j, "gain"), TypeError, "gain must be a real number, got complex"),
    (lambda: v.real_scalar(NAN, "gain"), ValueError, "gain must be a finite real number, got nan"),
    (lambda: v.real_scalar([1, 2], "gain"), ilc.DimensionError, r"gain must have shape \(\)"),
    (lambda: v.positive(0, "dt"), ValueError, "dt must be positive and finite, got 0.0"),
    (lambda: v.positive(np.inf, "dt"), ValueError, "dt must be positive and finite, got inf"),
    (lambda: v.positive(NAN, "dt", allow_inf=True), ValueError, "dt must be positive, got nan"),
    (lambda: v.non_negative(-1, "noise"), ValueError,
     "noise must be non-negative and finite, got -1.0"),
    (lambda: v.count(2.5, "trials"), TypeError, "trials must be an integer, got float 2.5"),
    (lambda: v.count(3.0, "throws"), TypeError, "throws must be an integer, got float 3.0"),
    (lambda: v.count(True, "N", 1), TypeError, "N must be an integer, got bool True"),
    (lambda: v.count(0, "N", 1), ValueError, "N must be an integer >= 1, got 0"),
    (lambda: v.choice("x", "form", ("input", "output")), ValueError,
     "form must be one of 'input', 'output', got 'x'"),
    (lambda: v.choice(1, "form", ("input",)), TypeError, "form must be one of 'input', got int"),
    (lambda: v.boolean("no", "zero_phase"), TypeError, "zero_phase must be a bool, got str 'no'"),
    (lambda: v.boolean(1, "flag"), TypeError, "flag must be a bool, got int 1"),
    (lambda: v.seed(-1), ValueError,
     "seed must be None, an integer >= 0 or a numpy.random.Generator, got -1"),
    (lambda: v.seed("a"), TypeError, "seed must be None, an integer >= 0 or a numpy.random"),
    (lambda: v.seed(2.0, "random_state"), TypeError, "random_state must be None, an integer"),
    (lambda: v.instance(1, "arm", ilc.PlanarArm), TypeError, "arm must be a PlanarArm, got int"),
    (lambda: v.weight_matrix(-1.0, "error_weight", 2), ValueError,
     "error_weight must be non-negative and finite"),
    (lambda: v.weight_matrix([[1, 2], [0, 1]], "error_weight", 2), ValueError,
     "error_weight must be symmetric positive semi-definite"),
    (lambda: v.discrete_system(ct.tf(1, [1, 1]), "model"), ilc.NotDiscreteError,
     r"model is a continuous-time system.*control.c2d\(model"),
    (lambda: v.discrete_system(ct.ss(0.5, 1, 1, 0, 0.02), "weight", dt=0.01,
                               dt_of="the model"), ValueError,
     "weight has sample time dt = 0.02, but the model has dt = 0.01"),
    (lambda: v.discrete_system("G", "plant"), TypeError, "plant must be a discrete python"),
    (lambda: v.as_array(["1", "2"], "u"), TypeError, "u must be a real number or an array of "
     "real numbers, got an array of str"),
    (lambda: v.as_array([1, None], "u"), TypeError, "got an entry None"),
    (lambda: v.finite_result(np.array([1.0, np.inf]), "G.apply(u)", "unstable"),
     ilc.DivergenceError, r"G.apply\(u\) is not finite \(1 of 2 entries"),
])
def test_checker_messages(call, error, message):
    with pytest.raises(error, match=message):
        call()


_DT = 0.01
_UNSTABLE = ct.ss(1.5, 1.0, 1.0, 0.0, _DT)
_CONT = ct.tf([1.0], [1.0, 1.0])
_IMPROPER = ct.tf([1.0, 0.0, 0.0], [1.0, 0.5], _DT)


def _coarse_arm_trial():
    _, q, qd, _ = ilc.TABLE1.sample(0.5)
    return ilc.ArmTrial(ilc.direct_drive_arm(), q[:, :-1], qd[:, :-1], kp=[2500.0, 400.0],
                        kd=[100.0, 20.0], dt=0.5)


def _servo(**kw):
    from ilc.reporting.examples import ServoParameters, flexible_servo

    params = kw.pop("params", None)
    return flexible_servo(params=None if params is None else ServoParameters(**params), **kw)


def _stage(**params):
    from ilc.reporting.examples import StageParameters

    return StageParameters(**params)


def _stage_system(**kw):
    from ilc.reporting.examples import motion_stage

    return motion_stage(**kw)


def _plot_none():
    from ilc.reporting.figures import plot_error_norms

    return plot_error_norms(None)


@pytest.mark.parametrize(("call", "error", "message"), [
    # ragged nested lists and improper systems: the package's error, not numpy's or control's
    (lambda: v.as_array([[1.0, 2.0], [3.0]], "reference"), ilc.DimensionError,
     r"^reference must be a rectangular array \(every row of one length\), got a ragged "
     "nested sequence of row lengths 2, 1$"),
    (lambda: v.array_ndim([[1.0], 2.0], "gain"), ilc.DimensionError,
     "gain must be a rectangular array .* row lengths 1, scalar$"),
    (lambda: ilc.PType([[1.0, 2.0], [3.0]]), ilc.DimensionError,
     "^gain must be a rectangular array"),
    (lambda: ilc.LiftedSystem(_UNSTABLE, 4).apply([[1.0, 2.0], [3.0]]), ilc.DimensionError,
     "^u must be a rectangular array"),
    (lambda: ilc.LiftedSystem(_IMPROPER, 5), ValueError,
     r"^plant is not proper \(its transfer function has more zeros than poles\)"),
    (lambda: ilc.ModelInverse(_IMPROPER), ValueError, "^model is not proper"),
    (lambda: ilc.Gradient(_CONT, 0.1), ilc.NotDiscreteError, "^model is a continuous-time"),
    # the argument named is the one that was wrong
    (lambda: ilc.ModelInverse(_CONT), ilc.NotDiscreteError,
     r"^model is a continuous-time system.*control.c2d\(model"),
    (lambda: ilc.UpdateLaw(ilc.ModelInverse(ct.ss(0.5, 1.0, 0.0, 0.0, _DT))).update(
        ilc.LiftedSystem(_UNSTABLE, 4), np.zeros(4), np.ones(4)), ValueError,
     "every Markov parameter of the model vanishes .* the model predicts no effect"),
    (lambda: ilc.robust_margin(ilc.UpdateLaw(ilc.PType(0.5)), "G"), TypeError,
     "^model must be a discrete python-control LTI system"),
    (lambda: ilc.robustness_tradeoff(_CONT), ilc.NotDiscreteError, "^model is a continuous"),
    (lambda: ilc.parametric_worst_case(lambda p: None, ilc.UpdateLaw(ilc.PType(0.5)), [0.1],
                                       [0.2], N=4), TypeError,
     r"^plant_fn must return a python-control LTI system or a lifted plant .*, but "
     r"plant_fn\(\[0.15\]\) returned NoneType$"),
    # the unstable plant and the diverged integration: named, with a way out
    (lambda: ilc.LiftedSystem(_UNSTABLE, 3000).markov, ilc.DivergenceError,
     r"^G.markov overflowed: the plant is unstable \(pole z = 1.5, \|z\| = 1.5 > 1\) and its "
     r"response over the N = 3000-sample trial .*from k ≈ 1750\); shorten the trial"),
    (lambda: ilc.markov_parameters(_UNSTABLE, 3000), ilc.DivergenceError,
     r"^markov_parameters\(plant, count=3000\) overflowed: .*pole z = 1.5"),
    (lambda: _coarse_arm_trial().jacobian(np.zeros((2, 3))), ilc.DivergenceError,
     r"^the trial at the linearization point diverged at sample \d of 3 .*\(dt = 0.5 s, "
     r"substeps = 1\) is too large .* use a smaller dt or more substeps"),
    (lambda: ilc.direct_drive_arm().inverse_dynamics([0.1, 0.2], [1e200, 0.0], [0.0, 0.0]),
     ilc.DivergenceError, r"^inverse_dynamics is not finite: the velocities qd are too large "
     r"\(max \|qd\| = 1e\+200 rad/s\): the Coriolis and centrifugal torques"),
    (lambda: ilc.direct_drive_arm().forward_dynamics([0.1, 0.2], [1e200, 0.0], [0.0, 0.0]),
     ilc.DivergenceError, "^forward_dynamics is not finite: the velocities qd are too large"),
    (lambda: ilc.direct_drive_arm().forward_dynamics([0.1, 0.2], [0.0, 0.0], [1e308, 1e308]),
     ilc.DivergenceError, r"^forward_dynamics is not finite: tau is too large \(max \|tau\|"),
    # bad values that computed NaN, or a system, silently
    (lambda: ilc.quintic(0.0, 1.0, 1e-320, [0.0]), ValueError,
     "^duration = 1e-320 s is too short for a move of 1: its velocity"),
    (lambda: ilc.PointToPoint((), (), 1.0), ilc.DimensionError,
     "^q0 must hold one start angle per joint, got an empty sequence"),
    (lambda: _servo(dt=0.0), ValueError, "^dt must be positive and finite, got 0.0$"),
    (lambda: _servo(dt=NAN), ValueError, "^dt must be positive and finite, got nan$"),
    (lambda: _servo(params={"J_motor": 0.0}), ValueError, "^J_motor must be positive and finite"),
    (lambda: _servo(params={"damping": -1.0}), ValueError, "^damping must be non-negative"),
    (lambda: _stage(m_load=0.0), ValueError, "^m_load must be positive and finite"),
    (lambda: _stage(kd=-1.0), ValueError, "^kd must be non-negative"),
    (lambda: _stage_system(params={"m_load": 0.5}), TypeError,
     "^params must be a StageParameters"),
    (_plot_none, TypeError, "^result must be an ILCResult .* got NoneType$"),
    # no ZeroDivisionError
    (lambda: ilc.converged_error_covariance(ilc.LiftedSystem(ct.ss(0.5, 1, 1, 0, _DT), 4),
                                            ilc.UpdateLaw(ilc.PType(0.5))), ValueError,
     "^noise and trial_disturbance are both zero"),
    (lambda: ilc.robustness_tradeoff(ct.ss(0.5, 1, 1, 0, _DT), N=10, reference=np.zeros(10)),
     ValueError, r"^reference is zero: the unlearned share of the reference"),
    (lambda: ilc.robustness_tradeoff(ct.ss(0.5, 1, 1, 0, _DT), gains=0.5), TypeError,
     "^gains must be a sequence of values, got float"),
    # a MemoryError that names the argument, raised before anything is allocated
    (lambda: ilc.LiftedSystem(ct.ss(0.5, 1, 1, 0, _DT), 10**12).markov, MemoryError,
     r"^N = 1000000000000 is too large: G.markov would have 1000000000001 entries \(8e\+03 GB\)"),
    (lambda: ilc.markov_parameters(ct.ss(0.5, 1, 1, 0, _DT), 10**12), MemoryError,
     "^count = 1000000000000 is too large: the Markov parameters would have"),
    (lambda: ilc.smooth_step(10**12, 0.1), MemoryError, "^N = 1000000000000 is too large"),
    (lambda: ilc.TABLE1.sample(1e-12), MemoryError,
     "^dt = 1e-12 is too small: the sampled motion would have"),
    (lambda: ilc.simulate(ilc.LiftedSystem(ct.ss(0.5, 1, 1, 0, _DT), 4),
                          ilc.UpdateLaw(ilc.PType(0.5)), np.ones(4), 10**15), MemoryError,
     "^trials = 1000000000000000 is too large: the run's records would have"),
    (lambda: ilc.robust_margin(ilc.UpdateLaw(ilc.PType(0.5)), ct.ss(0.5, 1, 1, 0, _DT),
                               n_freq=10**15), MemoryError, "^n_freq = 1000000000000000 is too"),
    # compare's own arguments
    (lambda: ilc.compare(ct.ss(0.5, 1, 1, 0, _DT), {}, N=10), ValueError,
     "^model must hold at least one model, got an empty dict$"),
    (lambda: ilc.compare(ct.ss(0.5, 1, 1, 0, _DT), laws=[], N=10), TypeError,
     "^laws must be a dict of row label -> law, got list$"),
    (lambda: ilc.compare(ct.ss(0.5, 1, 1, 0, _DT), laws={}, N=10), ValueError,
     "^laws must hold at least one law"),
    (lambda: ilc.compare(ct.ss(0.5, 1, 1, 0, _DT), N=10, progress=1), TypeError,
     r"^progress must be None or a callable progress\(done, total, label\), got int$"),
])
def test_boundary_messages(call, error, message):
    """Edge values that once gave a silent wrong result or a confusing error (see the
    boundary scenarios of ``tests/fuzz_harness.py``): each message names the argument."""
    with pytest.raises(error, match=message):
        call()


def test_checkers_return_clean_values():
    assert v.count(np.int64(3), "n") == 3 and type(v.count(np.int64(3), "n")) is int
    assert v.boolean(np.bool_(False), "flag") is False
    assert v.choice("PD", "family", ("p", "pd"), fold_case=True) == "pd"
    assert v.choice(None, "cutoff", (None, "a")) is None
    rng = np.random.default_rng(0)
    assert v.seed(rng) is rng and v.seed(None) is None and v.seed(np.int32(4)) == 4
    assert v.positive(np.inf, "t", allow_inf=True) == np.inf
    np.testing.assert_array_equal(v.weight_matrix(2, "w", 3), 2 * np.eye(3))
    assert v.sample_time(ct.ss(1, 1, 1, 0, True)) == 1.0


def test_the_same_mistake_gets_the_same_error_everywhere():
    """A float count is a TypeError at every entry point, with the same wording."""
    G = ilc.LiftedSystem(ct.ss(0.5, 1, 1, 0, 0.01), 5)
    law = ilc.UpdateLaw(ilc.PType(0.5))
    calls = {
        "throws": lambda: tasks.throwing(3.0),
        "movements": lambda: tasks.trajectory_learning(movements=2.5),
        "attempts": lambda: tasks.positioning(attempts=2.0),
        "trials": lambda: ilc.simulate(G, law, np.ones(5), 2.0),
        "N": lambda: ilc.LiftedSystem(G.plant, 5.0),
        "runs": lambda: ilc.monte_carlo(G, law, np.ones(5), trials=1, runs=3.0),
    }
    for name, call in calls.items():
        with pytest.raises(TypeError, match=f"^{name} must be an integer, got float"):
            call()


def _arrays(obj):
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)
            if isinstance(getattr(obj, f.name), np.ndarray)}


@pytest.fixture(scope="module")
def results():
    G = ilc.LiftedSystem(ct.ss(0.5, 1, 1, 0, 0.01), 6)
    law = ilc.UpdateLaw(ilc.PType(0.5))
    ref = np.ones(6)
    arm = ilc.PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
    u = np.full((1, 3), 0.25)
    return {
        "ILCResult": (ilc.simulate(G, law, ref, 2), ref),
        "ConvergenceReport": (ilc.convergence(G, law, ref), ref),
        "GainInterval": (ilc.gain_interval(G, "p"), None),
        "RobustMargin": (ilc.robust_margin(law, G.plant), None),
        "NoiseCovariance": (ilc.converged_error_covariance(G, law, noise=0.1), None),
        "MonteCarloResult": (ilc.monte_carlo(G, law, ref, trials=2, runs=2, noise=0.1), ref),
        "WorstCase": (ilc.parametric_worst_case(lambda p: ct.ss(p[0], 1, 1, 0, 0.01), law,
                                                [0.1], [0.3], N=4, starts=1,
                                                samples_per_axis=2, max_iter=2), None),
        "ArmRun": (ilc.ArmTrial(arm, np.zeros((1, 3)), np.zeros((1, 3)), kp=0.0, kd=0.0)
                   .run(u), u),
        "PositioningResult": (tasks.positioning(attempts=2), None),
        "ThrowingResult": (tasks.throwing(2), None),
        "TrajectoryResult": (tasks.trajectory_learning(movements=2), None),
    }


@pytest.mark.parametrize("kind", ["ILCResult", "ConvergenceReport", "GainInterval",
                                  "RobustMargin", "NoiseCovariance", "MonteCarloResult",
                                  "WorstCase", "ArmRun", "PositioningResult", "ThrowingResult",
                                  "TrajectoryResult"])
def test_results_are_read_only_and_do_not_alias_the_callers_arrays(results, kind):
    res, given = results[kind]
    assert type(res).__name__ == kind
    for name, arr in _arrays(res).items():
        assert not arr.flags.writeable, f"{kind}.{name} is writeable"
        if given is not None:
            assert not np.shares_memory(arr, given), f"{kind}.{name} aliases the caller's array"


def test_lifted_matrix_and_gains_copy_the_callers_arrays():
    M = np.eye(4)
    G = ilc.LiftedMatrix(M, 1, 1, 0.1)
    K = np.ones((1, 1))
    op = ilc.PType(K)
    M[0, 0] = K[0, 0] = 5.0
    assert G.matrix[0, 0] == 1.0 and op.gain[0, 0] == 1.0
    assert not G.matrix.flags.writeable and not op.gain.flags.writeable


def test_all_finite_agrees_with_isfinite_even_where_the_sum_overflows():
    from ilc._validate import all_finite

    big = np.full(4, 1e308)  # finite entries whose sum overflows
    assert all_finite(big)
    for bad in (np.nan, np.inf, -np.inf):
        a = big.copy()
        a[2] = bad
        assert not all_finite(a)
    mixed = np.array([np.inf, -np.inf, 1.0])  # the sum is NaN; two entries are infinite
    assert not all_finite(mixed)
    assert all_finite(np.zeros((3, 5))) and all_finite(np.zeros(0))

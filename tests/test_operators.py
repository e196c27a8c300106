import warnings

import control as ct
import numpy as np
import pytest
from conftest import random_plant

import ilc
from ilc.core.lifted import LiftedMatrix, LiftedSystem
from ilc.core.operators.arimoto import DType, PDType, PType
from ilc.core.operators.filters import LTIFilter, ZeroPhaseLowPass
from ilc.core.operators.model import Gradient, ModelInverse
from ilc.errors import DimensionError, IllConditionedWarning

NAMES = ["P", "D", "PD", "inverse", "inverse-reg", "gradient", "lti", "lti-zero-phase", "lowpass"]


def _operators(model):
    return {
        "P": PType(0.7),
        "D": DType(0.02),
        "PD": PDType(0.5, 0.01),
        "inverse": ModelInverse(model, gain=0.8),
        "inverse-reg": ModelInverse(model, regularization=1e-3),
        "gradient": Gradient(model, 0.3),
        "lti": LTIFilter(ct.ss(0.3, 1.0, 0.5, 0.2, 0.01)),
        "lti-zero-phase": LTIFilter(ct.ss(0.3, 1.0, 0.5, 0.2, 0.01), zero_phase="forward-backward"),
        "lowpass": ZeroPhaseLowPass(8.0),
    }


@pytest.mark.parametrize("name", NAMES)
def test_matrix_and_matrix_free_application_agree_siso(rng, name):
    plant = random_plant(rng, n_states=3, delay=1)
    G = LiftedSystem(plant, 60)
    op = _operators(plant)[name]
    x = rng.normal(size=60)
    direct = op.apply(G, x)
    dense = op.matrix(G) @ x
    np.testing.assert_allclose(direct, dense, rtol=1e-9, atol=1e-9 * np.abs(dense).max())


@pytest.mark.parametrize("name", ["P", "D", "PD", "inverse", "inverse-reg", "gradient", "lowpass"])
def test_matrix_and_matrix_free_application_agree_mimo(rng, name):
    plant = random_plant(rng, n_states=4, n_outputs=2, n_inputs=2, delay=1)
    G = LiftedSystem(plant, 30)
    op = _operators(plant)[name]
    x = rng.normal(size=(2, 30))
    direct = op.apply(G, x)
    dense = ilc.unlift(op.matrix(G) @ ilc.lift(x), 2)
    np.testing.assert_allclose(direct, dense, rtol=1e-9, atol=1e-9 * np.abs(dense).max())


@pytest.mark.parametrize("name", ["P", "D", "PD", "inverse", "gradient", "lti", "lti-zero-phase",
                                  "lowpass", "inverse-reg"])
def test_frequency_response_matches_the_lifted_operator_on_a_sinusoid(rng, name):
    """Mid-trial, an LTI operator acts on a sinusoid by its frequency response."""
    plant = random_plant(rng, n_states=2, delay=1, radius=0.6)
    N = 1200
    G = LiftedSystem(plant, N)
    op = _operators(plant)[name]
    w = 2 * np.pi * 5.0  # 5 Hz at dt = 0.01
    t = np.arange(N) * G.dt
    x = np.cos(w * t)
    y = op.apply(G, x)
    H = op.frequency_response(G, [w])[0, 0, 0]
    mid = slice(N // 3, 2 * N // 3)
    expected = np.real(H * np.exp(1j * w * t))
    np.testing.assert_allclose(y[mid], expected[mid], atol=2e-3 * np.abs(expected).max())


def test_model_inverse_with_exact_model_inverts_the_plant(rng):
    plant = random_plant(rng, n_states=3, n_outputs=2, n_inputs=2, delay=1)
    G = LiftedSystem(plant, 40)
    e = rng.normal(size=(2, 40))
    L = ModelInverse(plant)
    np.testing.assert_allclose(G.apply(L.apply(G, e)), e, rtol=1e-8, atol=1e-8)
    # the inverse system gives the same as a dense solve
    np.testing.assert_allclose(L.apply(G, e), ilc.unlift(np.linalg.solve(G.matrix, ilc.lift(e)), 2),
                               rtol=1e-8, atol=1e-10)


def test_model_inverse_accepts_a_lifted_model_and_caches_its_binding(rng):
    plant = random_plant(rng)
    G = LiftedSystem(plant, 20)
    L = ModelInverse(G)
    assert L.bind(G) is L.bind(G)
    e = rng.normal(size=20)
    np.testing.assert_allclose(G.apply(L.apply(G, e)), e, rtol=1e-9, atol=1e-12)
    Lm = ModelInverse(LiftedMatrix(G.matrix, 1, 1, G.dt))
    np.testing.assert_allclose(Lm.apply(G, e), L.apply(G, e), rtol=1e-9, atol=1e-12)
    rect = LiftedMatrix(np.vstack([G.matrix, G.matrix]).reshape(2, 20, 20).transpose(1, 0, 2)
                        .reshape(40, 20), n_inputs=1, n_outputs=2, dt=G.dt)
    P = ModelInverse(rect).matrix(rect)
    np.testing.assert_allclose(P @ rect.matrix, np.eye(20), atol=1e-8)  # pseudo-inverse


def test_regularised_inverse_is_the_tikhonov_formula(rng):
    plant = random_plant(rng)
    G = LiftedSystem(plant, 25)
    lam = 0.05
    Gm = G.matrix
    expected = 2.0 * np.linalg.solve(Gm.T @ Gm + lam * np.eye(25), Gm.T)
    np.testing.assert_allclose(ModelInverse(plant, 2.0, lam).matrix(G), expected, rtol=1e-10)


def test_non_minimum_phase_model_warns_and_still_inverts():
    # zero at z = 3: non-minimum phase, the lifted inverse grows like 3^N
    plant = ct.tf([1.0, -3.0], [1.0, -0.5, 0.06], 0.1)
    G = LiftedSystem(plant, 25)
    L = ModelInverse(plant)
    with pytest.warns(IllConditionedWarning, match="regularization"):
        M = L.matrix(G)
    assert L.frequency_response(G, [0.1]) is None
    np.testing.assert_allclose(G.matrix @ M, np.eye(25), atol=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Lr = ModelInverse(plant, regularization=1e-2)
        Lr.matrix(G)  # regularised: no warning
        assert Lr.frequency_response(G, [0.1]) is not None


def test_zero_phase_lowpass_has_zero_phase_and_butterworth_gain():
    G = LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 1e-3), 4000)
    Q = ZeroPhaseLowPass(8.0, order=2)
    H = Q.frequency_response(G, 2 * np.pi * np.array([0.0, 8.0, 100.0]))[0, 0]
    np.testing.assert_allclose(H.imag, 0)
    np.testing.assert_allclose(H.real[:2], [1.0, 0.5], rtol=1e-9)  # |H(fc)|² = 1/2
    # digital Butterworth (bilinear): |H|² = 1 / (1 + (tan(π f/fs) / tan(π fc/fs))^(2n))
    ratio = np.tan(np.pi * 100 / 1000) / np.tan(np.pi * 8 / 1000)
    np.testing.assert_allclose(H.real[2], 1 / (1 + ratio**4), rtol=1e-9)
    t = np.arange(4000) * 1e-3
    y = Q.apply(G, np.sin(2 * np.pi * 2.0 * t))
    lag = np.argmax(np.correlate(y, np.sin(2 * np.pi * 2.0 * t), "full")) - 3999
    assert lag == 0


def test_ltifilter_as_q_in_a_law_is_wrapped():
    law = ilc.UpdateLaw(PType(1.0), Q=ct.tf([0.5, 0.5], [1, 0], 0.01))
    assert isinstance(law.Q, LTIFilter)


def test_operator_errors():
    G = LiftedSystem(ct.ss(0.5, [[1.0, 1.0]], 1.0, [[0.0, 0.0]], 0.01), 10)  # 2 in, 1 out
    with pytest.raises(DimensionError, match=r"scalar gain needs as many .* \(2, 1\) matrix"):
        PType(1.0).bind(G)
    with pytest.raises(DimensionError, match=r"gain must have shape \(2, 1\)"):
        PType(np.ones((1, 2))).bind(G)
    with pytest.raises(DimensionError, match=r"kd must have shape \(2, 1\)"):
        PDType(np.ones((2, 1)), np.ones((2, 2))).bind(G)
    with pytest.raises(ValueError, match="gain must be a finite real number"):
        PType(np.inf)
    with pytest.raises(ValueError, match="gain contains NaN"):
        DType([[np.nan]])
    with pytest.raises(ValueError, match="regularization must be non-negative and finite"):
        ModelInverse(ct.ss(0.5, 1, 1, 0, 0.01), regularization=-1.0)
    with pytest.raises(TypeError, match="step must be a real number, got str 'big'"):
        Gradient(ct.ss(0.5, 1, 1, 0, 0.01), step="big")
    with pytest.raises(TypeError, match="model must be a python-control LTI system"):
        ModelInverse("model")
    with pytest.raises(TypeError, match="system must be a discrete python-control LTI system"):
        LTIFilter(np.eye(2))
    G1 = LiftedSystem(ct.ss(0.5, 1, 1, 0, 0.01), 10)
    with pytest.raises(ValueError, match=r"cutoff_hz = 60 Hz must be below the Nyquist .* 50 Hz"):
        ZeroPhaseLowPass(60.0).bind(G1)
    with pytest.raises(ValueError, match="cutoff_hz must be positive"):
        ZeroPhaseLowPass(-1.0)
    with pytest.raises(ValueError, match="order must be an integer >= 1"):
        ZeroPhaseLowPass(5.0, order=0)
    with pytest.raises(ValueError, match="system is a continuous-time system"):
        LTIFilter(ct.tf([1], [1, 1]))
    with pytest.raises(DimensionError, match="zero-phase LTIFilter needs a square system"):
        LTIFilter(ct.ss(0.5, [[1.0, 1.0]], 1.0, [[0.0, 0.0]], 0.01), zero_phase="forward-backward")
    with pytest.raises(ValueError,
                       match="system has sample time dt = 0.1, but the trial has dt = 0.01"):
        LTIFilter(ct.ss(0.5, 1, 1, 0, 0.1)).bind(G1)
    with pytest.raises(TypeError, match="G must be an ilc.LiftedSystem"):
        PType(1.0).bind("G")
    with pytest.raises(DimensionError, match=r"x must have shape \(1, 10\)"):
        PType(1.0).apply(G1, np.zeros(9))
    with pytest.raises(DimensionError, match=r"model has lifted shape \(20, 20\)"):
        ModelInverse(LiftedMatrix(np.eye(20), 1, 1, 0.01)).bind(G1)


@pytest.mark.parametrize("N", [7, 40, 200])
def test_default_zero_phase_lowpass_is_contractive_on_every_trial(N):
    """The reflected filter: a symmetric lifted matrix with eigenvalues in [0, 1]."""
    dt = 1e-3
    G = LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, dt), N)
    for fraction in (1e-3, 0.02, 0.1, 0.45):
        for order in (1, 2, 4):
            M = ZeroPhaseLowPass(fraction * 0.5 / dt, order).matrix(G)
            assert np.abs(M - M.T).max() <= 1e-12
            lam = np.linalg.eigvalsh(M)
            assert lam.min() >= -1e-12 and lam.max() <= 1 + 1e-12
            np.testing.assert_allclose(M @ np.ones(N), 1.0, rtol=1e-12)  # unit DC gain


def test_default_zero_phase_lowpass_is_filtfilt_away_from_the_edges(rng):
    import scipy.signal as sig

    dt, N, cutoff = 1e-3, 400, 50.0
    x = rng.normal(size=(2, N))
    y = ZeroPhaseLowPass(cutoff).filter(x, dt)
    ref = sig.sosfiltfilt(sig.butter(2, cutoff, fs=1 / dt, output="sos"), x, axis=-1)
    mid = slice(150, N - 150)  # beyond the settling time of the poles (|p| ≈ 0.8)
    np.testing.assert_allclose(y[:, mid], ref[:, mid], atol=1e-10 * np.abs(ref).max())
    # zero phase: a mid-trial sinusoid is scaled by |H|², not delayed
    t = np.arange(N) * dt
    s = np.sin(2 * np.pi * 20.0 * t)
    H = ZeroPhaseLowPass(cutoff).magnitude([2 * np.pi * 20.0], dt)[0]
    np.testing.assert_allclose(ZeroPhaseLowPass(cutoff).filter(s, dt)[mid], H * s[mid],
                               atol=1e-9)
    # the transpose is the filter itself
    w = rng.normal(size=N)
    Q = ZeroPhaseLowPass(cutoff)
    assert Q.filter(x[0], dt) @ w == pytest.approx(x[0] @ Q.filter_adjoint(w, dt), rel=1e-12)


def test_odd_padded_lowpass_is_the_earlier_filtfilt_whose_norm_exceeds_one():
    import scipy.signal as sig

    dt, N = 1e-4, 500
    G = LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, dt), N)
    x = np.random.default_rng(3).normal(size=N)
    odd = ZeroPhaseLowPass(500.0, edges="odd")
    sos = sig.butter(2, 500.0, fs=1 / dt, output="sos")
    np.testing.assert_allclose(odd.filter(x, dt), sig.sosfiltfilt(sos, x), rtol=1e-12)
    # the module notes' numbers: 1.52 at a tenth of Nyquist, 4.46 at a hundredth
    assert round(float(np.linalg.norm(odd.matrix(G), 2)), 2) == 1.52
    assert round(float(np.linalg.norm(ZeroPhaseLowPass(50.0, edges="odd").matrix(G), 2)),
                 2) == 4.46
    assert np.linalg.norm(ZeroPhaseLowPass(500.0).matrix(G), 2) <= 1 + 1e-12
    with pytest.raises(ValueError, match="edges must be one of"):
        ZeroPhaseLowPass(5.0, edges="zero")


def test_zero_phase_ltifilter_is_contractive_by_its_peak_gain():
    """J F J F = Fᵀ F for a SISO filter: its norm is at most ‖F‖∞²."""
    import scipy.signal as sig

    dt = 1e-3
    b, a = sig.butter(2, 50.0, fs=1 / dt)
    F = ct.tf(b, a, dt)
    for N in (20, 300):
        G = LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, dt), N)
        for order in ("forward-backward", "backward-forward"):
            M = LTIFilter(F, zero_phase=order).matrix(G)
            assert np.abs(M - M.T).max() <= 1e-12
            assert np.linalg.eigvalsh(M).max() <= 1 + 1e-9  # ‖F‖∞ = 1 (at DC)


def test_tiny_cutoffs_work_reflected_and_are_refused_clearly_odd_padded():
    dt, N = 0.01, 50
    x = np.random.default_rng(4).normal(size=N)
    y = ZeroPhaseLowPass(1e-9).filter(x, dt)  # only the constant passes on 0.5 s
    np.testing.assert_allclose(y, x.mean(), rtol=1e-9)
    G = LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, dt), N)
    rep = ilc.convergence(G, ilc.UpdateLaw(PType(1.0), ZeroPhaseLowPass(1e-9)))
    assert rep.monotone_bound <= 1 + 1e-9
    with pytest.raises(ValueError, match=r"cutoff_hz = 1e-09 Hz is too small .* poles are 1"):
        ZeroPhaseLowPass(1e-9, edges="odd").filter(x, dt)
    with pytest.raises(ValueError, match=r"cutoff_hz = 1e-09 Hz is too small"):
        ZeroPhaseLowPass(1e-9, edges="odd").bind(G)


def test_filtering_an_empty_signal_names_the_argument():
    Q = ZeroPhaseLowPass(5.0)
    with pytest.raises(DimensionError, match=r"x must have at least one sample, got shape \(0,\)"):
        Q.filter([], 0.01)
    with pytest.raises(DimensionError, match=r"x must have at least one sample, got shape \(2, 0"):
        ZeroPhaseLowPass(5.0, edges="odd").filter(np.zeros((2, 0)), 0.01)
    with pytest.raises(DimensionError, match=r"w must have at least one sample"):
        Q.filter_adjoint(np.zeros((2, 0)), 0.01)


def test_a_singular_lifted_model_is_pseudo_inverted_with_a_warning_and_a_zero_one_refused():
    G = LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 0.1), 6)
    Gm = np.diag([1.0, 2.0, 1.0, 1.0, 1.0, 0.0])  # the last sample is reached by no input
    e = np.arange(1.0, 7.0)
    with pytest.warns(IllConditionedWarning, match="singular; ModelInverse uses its pseudo"):
        u = ilc.UpdateLaw(ModelInverse(LiftedMatrix(Gm, 1, 1, 0.1))).update(G, np.zeros(6), e)
    np.testing.assert_allclose(u, np.linalg.pinv(Gm) @ e, atol=1e-12)  # not NaN, not inf
    with pytest.raises(ValueError, match="model's lifted matrix is zero: it predicts no effect"):
        ilc.UpdateLaw(ModelInverse(LiftedMatrix(np.zeros((6, 6)), 1, 1, 0.1))).update(
            G, np.zeros(6), e)

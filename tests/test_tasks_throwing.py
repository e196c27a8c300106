"""Tests of ilc.tasks.ball_throwing: output-offset learning of a ball throw (paper, Fig. 4).

Cross-checks: the closed-form gravity-only model against an independent numerical
integration, the release against the arm's kinematics and Jacobian, the model inverse
against a root solve, and the learning rate against the slopes of the true and model maps.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ilc._validate import DimensionError
from ilc.arm.model import direct_drive_arm
from ilc.tasks.ball_throwing import (
    BALL_OFFSET,
    FIRST_THROW_ERROR,
    RELEASE_DELAY,
    Ball,
    Catapult,
    ThrowingResult,
    ThrowingTask,
    _refined_duration,
    calibrate_ball_offset,
    throwing,
)


@pytest.fixture(scope="module")
def task():
    return ThrowingTask()


@pytest.fixture(scope="module")
def fixed():
    return throwing(12)


@pytest.fixture(scope="module")
def refined():
    return throwing(12, refine_model=True)


def rk4_crossing_height(position, velocity, distance, gravity, dt=1e-4):
    """Independent drag-free flight: fixed-step RK4, then a cubic Hermite crossing at x = D."""
    s = np.array([*position, *velocity], dtype=float)

    def f(state):
        return np.array([state[2], state[3], 0.0, -gravity])

    while True:
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        nxt = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if nxt[0] >= distance:
            # x is linear in time (no drag), so the crossing time is exact
            tau = (distance - s[0]) / s[2]
            return s[1] + s[3] * tau - gravity * tau**2 / 2
        s = nxt


# ---------------------------------------------------------------------------------------------
# the catapult and the ball
# ---------------------------------------------------------------------------------------------
def test_ball_drag_constant():
    ball = Ball()
    assert ball.radius == 0.02
    area = math.pi * 0.02**2
    assert ball.drag_constant == pytest.approx(1.2 * 0.47 * area / (2 * 0.045))


def test_release_matches_the_arm_kinematics_and_jacobian(task):
    """The release state from the quintic equals the arm's tip position and J(q) qd."""
    arm = direct_drive_arm()
    for T in (0.3, 0.36, 0.5):
        rel = task.model_catapult.release(T)
        assert rel.time == pytest.approx(T / 2)  # 135° is the quintic's midpoint
        assert math.degrees(rel.angle) == pytest.approx(135.0)
        assert rel.rate == pytest.approx(-15 / 8 * math.pi / T)  # its peak velocity
        q = np.array([math.pi / 2, rel.angle - math.pi / 2])
        np.testing.assert_allclose(rel.position, arm.forward_kinematics(q), atol=1e-12)
        np.testing.assert_allclose(rel.velocity, arm.jacobian(q) @ [0.0, rel.rate], atol=1e-12)
        # the ball leaves at 45° towards the plate
        assert math.degrees(math.atan2(rel.velocity[1], rel.velocity[0])) == pytest.approx(45.0)


def test_true_release_is_late_and_further_out(task):
    T = task.model_duration(task.target_height)
    true, model = task.true_catapult.release(T), task.model_catapult.release(T)
    assert true.time == pytest.approx(model.time + RELEASE_DELAY)
    assert 15 < math.degrees(model.angle - true.angle) < 25  # ~20° past 135°
    assert task.true_catapult.radius == pytest.approx(task.model_catapult.radius + BALL_OFFSET)
    # the documented consequences: 17 % faster, launched 25° up instead of 45°
    speed_ratio = np.linalg.norm(true.velocity) / np.linalg.norm(model.velocity)
    assert speed_ratio == pytest.approx(1.17, abs=0.01)
    launch = math.degrees(math.atan2(true.velocity[1], true.velocity[0]))
    assert launch == pytest.approx(25.5, abs=0.5)


def test_true_height_peaks_at_fast_throws(task):
    """The late release makes the true h(T) non-monotone: a maximum of ~1.5 m near 0.26 s."""
    Ts = np.linspace(0.20, 0.34, 29)
    h = np.array([task.true_height(T) for T in Ts])
    k = int(np.argmax(h))
    assert 0 < k < Ts.size - 1
    assert Ts[k] == pytest.approx(0.26, abs=0.01)
    assert h[k] == pytest.approx(1.5, abs=0.05)
    assert task.model_height(Ts[0]) > h[0] + 1.0  # the model believes fast throws go far higher


# ---------------------------------------------------------------------------------------------
# the model: closed form vs independent integration, inverse vs root solve
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("T", [0.3, 0.36, 0.42, 0.6])
def test_closed_form_model_matches_independent_integration(task, T):
    rel = task.model_catapult.release(T)
    closed = task.model_height(T)
    rk4 = rk4_crossing_height(rel.position, rel.velocity, task.plate_distance, task.gravity)
    assert closed == pytest.approx(rk4, abs=1e-6)
    # and the module's own integrator with drag off (the model's catapult) agrees too
    assert task.flight(T, true=False)[0] == pytest.approx(closed, abs=1e-6)


def test_drag_free_true_system_without_release_errors_is_the_model():
    task = ThrowingTask(release_delay=0.0, ball_offset=0.0, drag=False)
    for T in (0.33, 0.4):
        assert task.true_height(T) == pytest.approx(task.model_height(T), abs=1e-6)


def test_model_is_a_falling_parabola_in_the_duration(task):
    Ts = np.linspace(0.2, 0.8, 7)
    h = np.array([task.model_height(T) for T in Ts])
    b = (task.limit - h) / Ts**2
    np.testing.assert_allclose(b, b[0], rtol=1e-12)
    assert np.all(np.diff(h) < 0)
    for T in (0.3, 0.5):
        fd = (task.model_height(T + 1e-6) - task.model_height(T - 1e-6)) / 2e-6
        assert task.model_slope(T) == pytest.approx(fd, rel=1e-7)


@pytest.mark.parametrize("height", [-2.0, 0.0, 0.75, 3.0, 6.0])
def test_model_inverse_matches_a_root_solve(task, height):
    duration = task.model_duration(height)
    root = brentq(lambda d: task.model_height(d) - height, 1e-3, 5.0, xtol=1e-14)
    assert duration == pytest.approx(root, rel=1e-10)


def test_drag_lowers_the_ball(task):
    T = task.model_duration(task.target_height)
    with_drag = task.true_height(T)
    without = task.flight(T, drag=False)[0]
    assert -0.15 < with_drag - without < -0.03


# ---------------------------------------------------------------------------------------------
# the calibrated first throw and the learning
# ---------------------------------------------------------------------------------------------
def test_calibration_reproduces_the_default_ball_offset():
    assert calibrate_ball_offset() == pytest.approx(BALL_OFFSET, abs=1e-3)
    other = calibrate_ball_offset(0.10)
    assert ThrowingTask(ball_offset=other).true_height(
        ThrowingTask().model_duration(0.75)) - 0.75 == pytest.approx(0.10, abs=1e-6)


def test_first_throw_hits_28_cm_high(fixed, task):
    assert isinstance(fixed, ThrowingResult)
    assert fixed.errors[0] == pytest.approx(FIRST_THROW_ERROR, abs=0.03)
    assert fixed.commands[0] == pytest.approx(task.model_duration(task.target_height))
    assert fixed.predicted_heights[0] == pytest.approx(task.target_height)


def test_fixed_model_hits_about_the_eighth_throw(fixed):
    assert fixed.commands.shape == fixed.errors.shape == (12,)
    assert 6 <= fixed.first_hit <= 9
    k = fixed.first_hit
    assert fixed.error_norms[k - 1] <= fixed.hit_radius < fixed.error_norms[k - 2]
    # aim lower when hitting high: always high, falling, longer (slower) throws each time
    assert np.all(fixed.errors > 0) and np.all(np.diff(fixed.errors) < 0)
    assert np.all(np.diff(fixed.commands) > 0)
    np.testing.assert_allclose(fixed.error_norms, np.abs(fixed.errors))
    np.testing.assert_allclose(fixed.heights - fixed.target_height, fixed.errors)


def test_offsets_follow_eq_16(fixed):
    """Δ_i = Δ_{i-1} - (h_{i-1} - h_t), and the model predicts h_t + Δ_i for command i."""
    np.testing.assert_allclose(fixed.offsets[0], 0.0)
    np.testing.assert_allclose(np.diff(fixed.offsets), -fixed.errors[:-1], atol=1e-12)
    np.testing.assert_allclose(fixed.predicted_heights, fixed.target_height + fixed.offsets,
                               atol=1e-12)


def test_slow_learning_comes_from_the_models_wrong_slope(fixed, task):
    """Linearised, e_{i+1} = (1 - h'/ĥ') e_i: the slopes predict the observed error ratios."""
    T1 = fixed.commands[0]
    first_ratio = (task.true_height(T1 + 1e-5) - task.true_height(T1 - 1e-5)) / 2e-5
    assert first_ratio / task.model_slope(T1) == pytest.approx(0.31, abs=0.01)
    T = fixed.commands[-1]
    true_slope = (task.true_height(T + 1e-5) - task.true_height(T - 1e-5)) / 2e-5
    factor = 1 - true_slope / task.model_slope(T)
    assert 0.6 < factor < 0.75  # the model thinks the ball is ~3x as sensitive to T
    ratios = fixed.errors[1:] / fixed.errors[:-1]
    assert ratios[-1] == pytest.approx(factor, rel=0.02)


def test_refined_model_needs_fewer_throws(fixed, refined):
    assert refined.refine_model and not fixed.refine_model
    assert refined.first_hit is not None
    assert refined.first_hit < fixed.first_hit
    assert refined.first_hit <= 4
    # the second throw is the plain offset step; refinement starts once there are two throws
    np.testing.assert_allclose(refined.commands[:2], fixed.commands[:2])
    assert np.all(refined.error_norms[3:] < 1e-3)


def test_gain_below_one_learns_more_slowly(fixed):
    slow = throwing(12, gain=0.5)
    assert slow.first_hit is None or slow.first_hit > fixed.first_hit
    np.testing.assert_allclose(np.diff(slow.offsets), -0.5 * slow.errors[:-1], atol=1e-12)


def test_variability_is_seeded_and_off_by_default(fixed):
    a = throwing(6, variability=2e-4, seed=3)
    b = throwing(6, variability=2e-4, seed=3)
    c = throwing(6, variability=2e-4, seed=4)
    np.testing.assert_array_equal(a.heights, b.heights)
    assert not np.allclose(a.heights, c.heights)
    np.testing.assert_array_equal(throwing(12, seed=99).heights, fixed.heights)


def test_release_jitter_sensitivity(task):
    """The documented scale of the variability option: ~7 cm of height per ms of jitter."""
    T = task.model_duration(task.target_height)
    per_ms = (task.true_height(T, 1e-4) - task.true_height(T, -1e-4)) / 2e-4 * 1e-3
    assert per_ms == pytest.approx(-0.07, abs=0.01)


def test_zero_throws():
    res = throwing(0)
    assert res.commands.shape == (0,) and res.first_hit is None


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"throws": -1}, ValueError, "throws must be an integer >= 0, got -1"),
    ({"throws": 3.0}, TypeError, "throws must be an integer, got float"),
    ({"target_height": 7.0}, ValueError,
     r"no throw duration reaches a height of 7 m at the plate: .* below 6\.08\d* m "
     r"\(the limit of an infinitely fast throw\)"),
    ({"gain": 0.0}, ValueError, "gain must be positive"),
    ({"variability": -1e-3}, ValueError, "variability must be non-negative"),
    ({"release_delay": 0.5}, ValueError, "release at t = .* falls outside the throw's motion"),
    ({"release_delay": -0.01}, ValueError, "release_delay must be non-negative"),
    ({"ball_offset": -0.01}, ValueError, "ball_offset must be non-negative"),
    ({"plate_distance": -1.0}, ValueError, "must lie beyond the release point"),
    ({"target_height": (0.7, 0.8)}, DimensionError, r"target_height must have shape \(\)"),
    ({"arm": "arm"}, TypeError, "arm must be a two-link PlanarArm"),
    ({"ball": 0.04}, TypeError, "ball must be a Ball, got float"),
    ({"ball": Ball(air_density=1e4)}, ValueError, "does not reach the plate's distance 5.0 m"),
    ({"speed": 3.0}, TypeError, "unexpected keyword argument 'speed'"),
])
def test_bad_input_is_rejected_with_a_clear_message(kwargs, error, match):
    kwargs = {"throws": 3, **kwargs}
    with pytest.raises(error, match=match):
        throwing(**kwargs)


@pytest.mark.parametrize("duration", [0.0, -0.3, float("nan")])
def test_non_positive_duration_command_is_rejected(task, duration):
    with pytest.raises(ValueError, match="duration must be positive and finite"):
        task.model_height(duration)
    with pytest.raises(ValueError, match="duration must be positive and finite"):
        task.true_height(duration)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"diameter": 0.0}, "diameter must be positive"),
    ({"mass": -1.0}, "mass must be positive"),
    ({"drag_coefficient": -0.1}, "drag_coefficient must be non-negative"),
])
def test_bad_ball(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Ball(**kwargs)


def test_bad_catapult():
    with pytest.raises(ValueError, match="release_angle .* must lie strictly between"):
        Catapult((0.0, 0.0), 0.4, release_angle=math.radians(300))
    with pytest.raises(ValueError, match="radius must be positive"):
        Catapult((0.0, 0.0), 0.0)


def test_calibration_without_a_solution():
    with pytest.raises(ValueError, match="no ball offset in \\[0, 0.3\\] m puts the first throw"):
        calibrate_ball_offset(-5.0)


def test_refined_model_without_a_solution(task):
    # two throws 10 m below the model's prediction: the corrected model ĥ(T) - 10 m stays
    # below the target for every duration
    T = np.array([0.36, 0.37])
    heights = np.array([task.model_height(t) for t in T]) - 10.0
    with pytest.raises(ValueError, match="refined model .* has no duration reaching"):
        _refined_duration(task, list(T), list(heights))

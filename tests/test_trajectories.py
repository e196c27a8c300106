"""Tests of ilc.arm.trajectories: quintic point-to-point motions and the paper's Table 1."""

import math

import numpy as np
import pytest

from ilc.arm.trajectories import TABLE1, PointToPoint, quintic
from ilc.errors import DimensionError


def test_boundary_conditions_and_hold():
    q0, qf, T = np.array([0.5, -1.0, 2.0]), np.array([4.5, 1.0, 2.0]), 1.5
    t = np.array([-0.3, 0.0, T, T + 0.4])
    q, qd, qdd = quintic(q0, qf, T, t)
    assert q.shape == qd.shape == qdd.shape == (3, 4)
    np.testing.assert_allclose(q[:, :2], np.column_stack([q0, q0]), atol=1e-15)
    np.testing.assert_allclose(q[:, 2:], np.column_stack([qf, qf]), atol=1e-14)
    np.testing.assert_allclose(qd, 0.0, atol=1e-14)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-13)
    # midpoint: half way, peak velocity, zero acceleration
    q, qd, qdd = quintic(q0, qf, T, [T / 2])
    np.testing.assert_allclose(q[:, 0], (q0 + qf) / 2, atol=1e-15)
    np.testing.assert_allclose(qd[:, 0], 15 / 8 * (qf - q0) / T, atol=1e-14)
    np.testing.assert_allclose(qdd[:, 0], 0.0, atol=1e-13)


def test_derivatives_are_consistent():
    t = np.linspace(-0.1, 1.1, 24001)
    q, qd, qdd = quintic(0.2, -0.7, 1.0, t)
    np.testing.assert_allclose(np.gradient(q, t), qd, atol=2e-6)
    np.testing.assert_allclose(np.gradient(qd, t), qdd, atol=2e-3)
    # monotone motion between the end points
    assert np.all(np.diff(q) <= 0)


def test_shapes():
    t = np.linspace(0, 1, 11)
    q, qd, qdd = quintic(0.0, 1.0, 1.0, t)
    assert q.shape == qd.shape == qdd.shape == (11,)
    q, _, _ = quintic([0.0, 1.0], [1.0, 1.0], 1.0, t)
    assert q.shape == (2, 11)
    q, _, _ = quintic(0.0, [1.0, 2.0], 1.0, t)  # scalar broadcast against a vector
    assert q.shape == (2, 11)
    np.testing.assert_allclose(q[1], 2 * q[0])
    q, _, _ = quintic([0.0], [1.0], 1.0, t)
    assert q.shape == (1, 11)


def test_quintic_errors():
    t = np.linspace(0, 1, 5)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="duration must be positive and finite"):
            quintic(0.0, 1.0, bad, t)
    with pytest.raises(DimensionError, match=r"duration must have shape \(\)"):
        quintic(0.0, 1.0, [1.0, 2.0], t)
    with pytest.raises(ValueError, match="q0 contains NaN"):
        quintic([0.0, np.nan], [1.0, 1.0], 1.0, t)
    with pytest.raises(ValueError, match="qf contains NaN"):
        quintic(0.0, np.nan, 1.0, t)
    with pytest.raises(ValueError, match="t contains NaN"):
        quintic(0.0, 1.0, 1.0, [0.0, np.nan])
    with pytest.raises(DimensionError, match="t must have 1 dimension"):
        quintic(0.0, 1.0, 1.0, np.zeros((2, 3)))
    with pytest.raises(DimensionError,
                       match=r"q0 and qf must have the same shape, got \(2,\) and \(3,\)"):
        quintic([0.0, 1.0], [1.0, 2.0, 3.0], 1.0, t)
    with pytest.raises(DimensionError, match="q0 must be a scalar or a non-empty 1-D array"):
        quintic([], 1.0, 1.0, t)


def test_table1_peaks():
    """Table 1 of the paper: peak velocities ±5.0 rad/s, peak accelerations ±10.3 rad/s²."""
    t, _, qd, qdd = TABLE1.sample(1e-3)
    delta = np.array(TABLE1.qf) - np.array(TABLE1.q0)
    T = TABLE1.duration
    np.testing.assert_allclose(TABLE1.peak_velocity, 15 / 8 * delta / T)
    np.testing.assert_allclose(TABLE1.peak_acceleration, 10 / math.sqrt(3) * delta / T**2)
    np.testing.assert_allclose(TABLE1.peak_velocity, [5.0, -5.0], rtol=1e-14)
    np.testing.assert_allclose(np.round(TABLE1.peak_acceleration, 1), [10.3, -10.3])
    # the sampled motion attains them (t = 0.75 s is a sample; the acceleration peaks
    # at s = 1/2 ∓ √3/6 fall between samples, so within O(dt²))
    np.testing.assert_allclose(qd[0].max(), 5.0, rtol=1e-12)
    np.testing.assert_allclose(qd[1].min(), -5.0, rtol=1e-12)
    np.testing.assert_allclose(np.abs(qdd).max(axis=1), abs(TABLE1.peak_acceleration[0]),
                               rtol=1e-5)
    np.testing.assert_allclose(qdd[0].max(), -qdd[0].min(), rtol=1e-12)
    peak_time = t[np.argmax(qdd[0])]
    np.testing.assert_allclose(peak_time, T * (0.5 - math.sqrt(3) / 6), atol=1e-3)


def test_table1_sampling_grid():
    t, q, qd, qdd = TABLE1.sample()
    assert t.shape == (1501,) and q.shape == qd.shape == qdd.shape == (2, 1501)
    np.testing.assert_allclose(t[[0, -1]], [0.0, 1.5], atol=1e-15)
    np.testing.assert_allclose(np.diff(t), 1e-3, rtol=1e-9)
    np.testing.assert_allclose(q[:, 0], TABLE1.q0)
    np.testing.assert_allclose(q[:, -1], TABLE1.qf, atol=1e-14)
    t2, q2, _, _ = TABLE1.sample(dt=0.4)  # 1.5 / 0.4 -> N = 4, t up to 1.6 (held)
    np.testing.assert_allclose(t2, [0.0, 0.4, 0.8, 1.2, 1.6])
    np.testing.assert_allclose(q2[:, -1], TABLE1.qf)
    assert TABLE1.n == 2


def test_point_to_point_validation():
    motion = PointToPoint(q0=[0, 1], qf=np.array([1.0, 2.0]), duration=2)
    assert motion.q0 == (0.0, 1.0) and motion.qf == (1.0, 2.0) and motion.duration == 2.0
    assert hash(motion) == hash(PointToPoint((0.0, 1.0), (1.0, 2.0), 2.0))
    with pytest.raises(AttributeError):
        motion.duration = 3.0
    with pytest.raises(DimensionError, match=r"qf must have shape \(2,\), got \(3,\)"):
        PointToPoint(q0=(0.0, 1.0), qf=(1.0, 2.0, 3.0), duration=1.0)
    with pytest.raises(ValueError, match=r"duration must be positive and finite, got -1\.0"):
        PointToPoint(q0=(0.0,), qf=(1.0,), duration=-1.0)
    with pytest.raises(ValueError, match="q0 contains NaN"):
        PointToPoint(q0=(np.nan,), qf=(1.0,), duration=1.0)
    with pytest.raises(ValueError, match=r"dt must be positive and finite, got 0\.0"):
        TABLE1.sample(0.0)
    with pytest.raises(ValueError, match=r"dt = 2\.0 exceeds the duration 1\.5"):
        TABLE1.sample(2.0)
    with pytest.raises(ValueError, match="dt must be positive and finite, got nan"):
        TABLE1.sample(np.nan)

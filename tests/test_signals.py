import numpy as np
import pytest

from ilc._validate import as_array, as_signal
from ilc.core.signals import lift, restore_shape, unlift
from ilc.errors import DimensionError


def test_lift_is_time_major_and_unlift_inverts_it():
    s = np.arange(12.0).reshape(3, 4)
    v = lift(s)
    assert v.tolist() == [0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11]
    np.testing.assert_array_equal(unlift(v, 3), s)
    np.testing.assert_array_equal(lift(np.arange(3.0)), np.arange(3.0))


def test_as_signal_accepts_1d_for_one_signal_and_restores_it():
    x, was_1d = as_signal([1, 2, 3], "u", 1, 3)
    assert x.shape == (1, 3) and was_1d
    assert restore_shape(x, was_1d).shape == (3,)


@pytest.mark.parametrize(
    ("value", "n", "N", "exc", "match"),
    [
        (np.zeros(5), 2, 5, DimensionError, r"u must have shape \(2, 5\) \(2 signals\)"),
        (np.zeros((2, 4)), 2, 5, DimensionError, r"u must have shape \(2, 5\), got \(2, 4\)"),
        (np.zeros((3, 5)), 2, None, DimensionError, r"u must have shape \(2, N\)"),
        (np.zeros((2, 2, 2)), 2, 2, DimensionError, "u must have 1 or 2 dimension"),
        ([[1.0, np.nan]], 1, 2, ValueError, "u contains NaN or infinite"),
        ([[1.0, np.inf]], 1, 2, ValueError, "u contains NaN or infinite"),
        ("abc", 1, 3, TypeError, "u must be a real number or an array of real numbers, got str"),
    ],
)
def test_as_signal_errors_name_the_argument(value, n, N, exc, match):
    with pytest.raises(exc, match=match):
        as_signal(value, "u", n, N)


def test_as_array_shape_and_complex_errors():
    with pytest.raises(DimensionError, match=r"x0 must have shape \(3,\), got \(2,\)"):
        as_array([1, 2], "x0", shape=(3,))
    with pytest.raises(TypeError,
                       match="gain must be a real number or an array of real numbers, got complex"):
        as_array(np.array([1j]), "gain")
    with pytest.raises(DimensionError, match="cannot be split into 2 signals"):
        unlift(np.zeros(3), 2)

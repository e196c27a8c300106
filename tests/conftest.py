"""Shared test configuration: headless plotting, hypothesis profile, plant factories."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
# the tests' dense problems are small: one BLAS thread per process (notebook kernels and
# worker processes inherit it). ILC_TEST_BLAS_THREADS=2 runs the suite on two (.ci/run does,
# to show that the thread count changes no verdict and no stored output).
os.environ["OPENBLAS_NUM_THREADS"] = os.environ.get("ILC_TEST_BLAS_THREADS", "1")
os.environ["MKL_NUM_THREADS"] = os.environ["OPENBLAS_NUM_THREADS"]
# ilc report in one process: the test workers already use the cores (the tests that are
# about the worker pool ask for it)
os.environ.setdefault("ILC_REPORT_JOBS", "1")

import control as ct
import matplotlib
import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from threadpoolctl import threadpool_limits

matplotlib.use("Agg")
BLAS_THREADS = int(os.environ["OPENBLAS_NUM_THREADS"])
threadpool_limits(limits=BLAS_THREADS, user_api="blas")  # numpy may be imported already

# CI runs a fixed set of examples (derandomize); HYPOTHESIS_PROFILE=explore searches anew.
settings.register_profile(
    "ilc", max_examples=25, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "explore", max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ilc"))


def random_plant(rng, n_states=3, n_outputs=1, n_inputs=1, delay=1, dt=0.01, radius=0.9):
    """A random stable discrete plant with the given delay (0, 1 or 2)."""
    poles = rng.uniform(-radius, radius, n_states)
    V = rng.normal(size=(n_states, n_states)) + 3 * np.eye(n_states)
    A = V @ np.diag(poles) @ np.linalg.inv(V)
    B = rng.normal(size=(n_states, n_inputs))
    C = rng.normal(size=(n_outputs, n_states))
    D = np.zeros((n_outputs, n_inputs))
    if delay == 0:
        D = rng.normal(size=(n_outputs, n_inputs))
    elif delay == 2:
        Q, _ = np.linalg.qr(B)
        C = C - (C @ Q) @ Q.T  # C B = 0, so h_1 = 0 and h_2 = C A B is the first
    return ct.ss(A, B, C, D, dt)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)

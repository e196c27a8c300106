"""closed_loop against python-control's feedback and a sample-by-sample simulation of the loop."""

import control as ct
import numpy as np
import pytest

import ilc
from ilc import DimensionError, NotDiscreteError

DT = 0.01
W = np.linspace(0.1, 0.9 * np.pi / DT, 25)


def _freq(sys):
    return np.asarray(ct.frequency_response(sys, W).complex).reshape(sys.noutputs, sys.ninputs,
                                                                     len(W))


def _agree(a, b):
    np.testing.assert_allclose(_freq(a), _freq(b), rtol=1e-9, atol=1e-12)


@pytest.fixture(scope="module")
def siso():
    P = ct.c2d(ct.tf([40.0], [1.0, 4.0, 40.0]), DT)
    kp, ki, kd, tf_ = 2.0, 5.0, 0.05, 0.02  # PID with a filtered derivative
    C = ct.c2d(ct.tf([kd + kp * tf_, kp + ki * tf_, ki], [tf_, 1.0, 0.0]), DT, method="tustin")
    return P, C


@pytest.fixture(scope="module")
def mimo():
    rng = np.random.default_rng(4)
    A = np.diag([0.9, 0.8, 0.7])
    P = ct.ss(A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), 0.1 * rng.normal(size=(2, 2)),
              DT)
    C = ct.ss(np.diag([1.0, 0.5]), 0.1 * np.eye(2), 0.2 * np.eye(2), 0.3 * rng.normal(
        size=(2, 2)), DT)
    return P, C


def test_siso_learning_plants_equal_python_control_feedback(siso):
    P, C = siso
    T, PS = ct.feedback(P * C, 1), ct.feedback(P, C)
    lp, d = ilc.closed_loop(P, C, learning_input="reference")
    _agree(lp, T)
    _agree(d, T)
    _agree(ilc.closed_loop(P, C, learning_input="input").plant, PS)
    both = ilc.closed_loop(P, C, learning_input="both").plant
    assert both.input_labels == ["v_r[0]", "v_u[0]"]
    _agree(both[:, 0], T)
    _agree(both[:, 1], PS)


def test_mimo_learning_plants_and_actuator_outputs_equal_feedback(mimo):
    P, C = mimo
    I2 = ct.ss([], [], [], np.eye(2), DT)
    T, PS = ct.feedback(P * C, I2), ct.feedback(P, C)
    lp, d = ilc.closed_loop(P, C, learning_input="both", actuator=True)
    assert lp.output_labels == ["y[0]", "y[1]", "u[0]", "u[1]"]
    assert (lp.ninputs, lp.noutputs, d.ninputs) == (4, 4, 2)
    _agree(lp[:2, :2], T)
    _agree(lp[:2, 2:], PS)
    _agree(lp[2:, :2], ct.feedback(C, P))            # reference -> actuator: C S
    _agree(lp[2:, 2:], ct.feedback(I2, C * P))       # learning input -> actuator: (I + C P)^-1
    _agree(d, lp[:, :2])


def test_learning_plant_matches_a_sample_by_sample_simulation_of_the_loop(mimo):
    P, C = mimo
    n, rng = 60, np.random.default_rng(7)
    r, vr, vu = rng.normal(size=(3, 2, n))
    x, xc = np.zeros(P.nstates), np.zeros(C.nstates)
    Y, U = np.zeros((2, n)), np.zeros((2, n))
    for t in range(n):  # solve the algebraic loop y = Cp x + Dp u, u = Cc xc + Dc (r − y) + v
        lhs = np.block([[np.eye(2), -P.D], [C.D, np.eye(2)]])
        rhs = np.concatenate([P.C @ x, C.C @ xc + C.D @ (r[:, t] + vr[:, t]) + vu[:, t]])
        y, u = np.split(np.linalg.solve(lhs, rhs), 2)
        x, xc = P.A @ x + P.B @ u, C.A @ xc + C.B @ (r[:, t] + vr[:, t] - y)
        Y[:, t], U[:, t] = y, u
    lp, d = ilc.closed_loop(P, C, learning_input="both", actuator=True)
    tt = np.arange(n) * DT
    out = (ct.forced_response(lp, tt, np.vstack([vr, vu])).outputs
           + ct.forced_response(d, tt, r).outputs)
    np.testing.assert_allclose(out, np.vstack([Y, U]), rtol=1e-9, atol=1e-10)


def test_disturbance_is_the_reference_response_on_the_learning_window(siso):
    P, C = siso
    cl = ilc.closed_loop(P, C, learning_input="input")
    N = 40
    G = ilc.LiftedSystem(cl.plant, N)
    r = np.sin(np.linspace(0, 3, N + G.delay))
    v = np.cos(np.linspace(0, 2, N))
    t = np.arange(N + G.delay) * DT
    y = ct.forced_response(cl.plant, t, np.append(v, np.zeros(G.delay))).outputs
    y = y + ct.forced_response(cl.reference_response, t, r).outputs
    np.testing.assert_allclose(G.apply(v) + cl.disturbance(r, N)[0], y[G.delay:], atol=1e-12)


def test_continuous_systems_are_discretised_by_dt_or_refused():
    Pc = ct.tf([40.0], [1.0, 4.0, 40.0])
    Cc = ct.tf([0.1, 1.0], [0.01, 1.0])
    lp, _ = ilc.closed_loop(Pc, Cc, learning_input="input", dt=DT)
    _agree(lp, ct.feedback(ct.c2d(Pc, DT, "zoh"), ct.c2d(Cc, DT, "tustin")))
    with pytest.raises(NotDiscreteError, match="plant is continuous-time: give dt="):
        ilc.closed_loop(Pc, 1.0)
    lp, _ = ilc.closed_loop(ct.c2d(Pc, DT), 3.0)  # a static gain controller
    _agree(lp, ct.feedback(3.0 * ct.c2d(Pc, DT), 1))


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"learning_input": "output"}, ValueError, "learning_input must be"),
    ({"controller": np.ones((3, 2))}, DimensionError, "controller must map the plant's 2"),
    ({"controller": ct.ss(0.5, 1, 1, 0, 0.02)}, DimensionError, "controller must map"),
    ({"dt": 0.02}, ValueError, "differs from the systems' sample time"),
    ({"dt": -1.0}, ValueError, "dt must be a positive sample time"),
    ({"controller": "pid"}, TypeError, "controller must be a python-control LTI"),
])
def test_bad_arguments_are_named(mimo, kwargs, error, message):
    P, C = mimo
    args = {"controller": C, **kwargs}
    with pytest.raises(error, match=message):
        ilc.closed_loop(P, args.pop("controller"), **args)


def test_sample_time_mismatch_non_square_gain_and_ill_posed_loop_are_refused():
    P = ct.ss(0.5, 1.0, 1.0, 1.0, DT)
    with pytest.raises(ValueError, match="differs from the controller's"):
        ilc.closed_loop(P, ct.ss(0.5, 1.0, 1.0, 0.0, 0.02))
    with pytest.raises(ValueError, match="not well posed"):
        ilc.closed_loop(P, -1.0)
    wide = ct.ss(0.5, [[1.0, 1.0]], 1.0, 0.0, DT)
    with pytest.raises(DimensionError, match="scalar controller gain needs a square plant"):
        ilc.closed_loop(wide, 2.0)

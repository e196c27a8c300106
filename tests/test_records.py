"""Experiment records: killed and resumed campaigns, corrupt files, laws as their defining data."""

import multiprocessing
import os
import signal
import tempfile
from pathlib import Path

import control as ct
import h5py
import numpy as np
import pytest

import ilc
from ilc import RecordError
from ilc.practice import records
from ilc.practice.serialisation import read_object, write_object

DT, N, TRIALS = 0.01, 20, 20
PLANT = ct.c2d(ct.tf([40.0], [1.0, 4.0, 40.0]), DT)
MODEL = ct.c2d(ct.tf([50.0], [1.0, 5.0, 45.0]), DT)
REF = np.sin(np.linspace(0, np.pi, N))
LAW = ilc.UpdateLaw(ilc.ModelInverse(MODEL, gain=0.5), Q=ilc.ZeroPhaseLowPass(25.0))
G = ilc.LiftedSystem(PLANT, N)


def run(u):
    """The machine: the plant's output in plant time (N + delay samples)."""
    return np.concatenate([[0.0], G.apply(u)])


def _campaign(learner, trials, report=None):
    u = learner.first_input()
    for k in range(learner.trials, trials):
        u = learner.next_input(run(u), metadata={"trial": k})
        if report is not None:
            report.send(k)
    return u


@pytest.fixture
def fast_dir(tmp_path):
    """A directory in memory where there is one: every trial is fsync'd, twice."""
    shm = Path("/dev/shm")
    if not (shm.is_dir() and os.access(shm, os.W_OK)):
        yield tmp_path
        return
    with tempfile.TemporaryDirectory(dir=shm) as d:
        yield Path(d)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "full.h5"  # on disk, as a campaign would be
    learner = ilc.Learner(LAW, plant=PLANT, reference=REF, record=path,
                          metadata={"machine": "servo 3"})
    u = _campaign(learner, TRIALS)
    return path, learner, u


def _child(path, kill_in_write_at, conn):
    if kill_in_write_at is not None:  # die between writing a trial's rows and committing it
        original, calls = records.append_trial, []

        def append(*args, **kwargs):
            calls.append(None)
            if len(calls) == kill_in_write_at + 1:
                kwargs["before_commit"] = lambda: os.kill(os.getpid(), signal.SIGKILL)
            return original(*args, **kwargs)

        records.append_trial = append
    learner = ilc.Learner(LAW, plant=PLANT, reference=REF, record=path,
                          metadata={"machine": "servo 3"})
    _campaign(learner, TRIALS, report=conn)
    conn.send("done")


FORK = "fork" in multiprocessing.get_all_start_methods()
needs_fork = pytest.mark.skipif(not FORK, reason="the campaign runs in a forked process")


def _killed(path, *, at=None, in_write_at=None):
    """Run a campaign in a forked process and SIGKILL it; returns the trials it reported done."""
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(path, in_write_at, child))
    proc.start()
    child.close()
    done = -1
    try:
        while True:
            msg = parent.recv()
            assert msg != "done", "the campaign finished before it was killed"
            done = msg
            if done == at:
                os.kill(proc.pid, signal.SIGKILL)  # lands somewhere in the next trial
                break
    except EOFError:  # the child killed itself
        pass
    proc.join(5)
    assert proc.exitcode == -signal.SIGKILL
    return done + 1


def _assert_same_campaign(path, uninterrupted):
    full_path, _, u_full = uninterrupted
    learner = ilc.Learner.resume(path)
    u = _campaign(learner, TRIALS)
    assert np.array_equal(u, u_full)                   # the same final input, bit for bit
    a, b = ilc.load_record(path), ilc.load_record(full_path)
    for name in ("inputs", "outputs", "errors", "error_norms"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    rec = ilc.read_record(path)
    assert rec.trial_metadata == [{"trial": k} for k in range(TRIALS)]
    assert rec.metadata == {"machine": "servo 3"}


@needs_fork
def test_a_campaign_killed_at_a_random_trial_resumes_with_the_same_inputs(fast_dir,
                                                                         uninterrupted):
    seed = int.from_bytes(os.urandom(4), "little")
    at = int(np.random.default_rng(seed).integers(2, TRIALS - 8))
    path = fast_dir / "killed.h5"
    done = _killed(path, at=at)
    committed = ilc.read_record(path).trials
    assert done <= committed < TRIALS, f"seed {seed}: lost a completed trial"
    learner = ilc.Learner.resume(path)
    assert np.array_equal(learner.first_input(), uninterrupted[1].history.inputs[committed, 0]
                          if committed < TRIALS else uninterrupted[2])
    _assert_same_campaign(path, uninterrupted)


@needs_fork
def test_a_trial_half_written_when_the_process_dies_is_absent(fast_dir, uninterrupted):
    seed = int.from_bytes(os.urandom(4), "little")
    k = int(np.random.default_rng(seed).integers(1, TRIALS - 2))
    path = fast_dir / "torn.h5"
    _killed(path, in_write_at=k)
    with h5py.File(path, "r") as f:            # the rows of trial k are in the file ...
        assert f.attrs["committed_trials"] == k
        assert np.array_equal(f["trials/input"][k], uninterrupted[1].history.inputs[k])
    rec = ilc.read_record(path)                # ... but not part of the record
    assert rec.trials == k, f"seed {seed}"
    assert np.array_equal(rec.history.inputs, uninterrupted[1].history.inputs[:k])
    _assert_same_campaign(path, uninterrupted)


def test_record_layout_is_plain_hdf5(uninterrupted):
    path, learner, _ = uninterrupted
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == "ilc.record" and f.attrs["committed_trials"] == TRIALS
        assert f["trials/input"].shape[1:] == (1, N) and len(f["trials/input"]) >= TRIALS
        assert f["trials/measured"].shape[1:] == (1, N + 1)
        assert f["law"].attrs["class"] == "ilc.core.laws.update:UpdateLaw"
        assert f["law/L"].attrs["gain"] == 0.5 and f["law/Q"].attrs["cutoff_hz"] == 25.0
        np.testing.assert_array_equal(f["law/L/model/num_0_0"][()], MODEL.num[0][0])
        assert list(f["trials/status"][:TRIALS]) == [0] * TRIALS
    rec = ilc.read_record(path)
    assert repr(rec).startswith(f"Record({str(path)!r}: {TRIALS} trials, law UpdateLaw, 0 refused")
    assert np.array_equal(rec.history.inputs, learner.history.inputs)
    assert rec.to_frame().shape == (TRIALS, 5)


def test_xarray_view(uninterrupted):
    pytest.importorskip("xarray")
    ds = ilc.read_record(uninterrupted[0]).to_xarray()
    assert dict(ds.sizes) == {"trial": TRIALS, "input": 1, "output": 1, "sample": N,
                              "plant_sample": N + 1}
    np.testing.assert_array_equal(ds["input"].values, uninterrupted[1].history.inputs)
    np.testing.assert_allclose(ds["time"].values, G.time)


def test_a_mimo_record_reads_back_equal(tmp_path):
    rng = np.random.default_rng(5)
    P = ct.ss(np.diag([0.9, 0.6, 0.3]), rng.normal(size=(3, 2)), rng.normal(size=(2, 3)),
              np.zeros((2, 2)), DT)
    Gm = ilc.LiftedSystem(P, 15)
    law = ilc.NormOptimal(ct.ss(0.95 * P.A, P.B, P.C, P.D, DT), error_weight=np.diag([1.0, 2.0]),
                          input_weight=1e-4, change_weight=0.1)
    ref = np.vstack([np.linspace(0, 1, 15), np.ones(15)])
    learner = ilc.Learner(law, plant=Gm, reference=ref, record=tmp_path / "mimo.h5",
                          limits=ilc.SafetyLimits(amplitude=[50.0, 60.0], error_growth=10.0))
    u = learner.first_input()
    for _ in range(6):
        u = learner.next_input(np.hstack([np.zeros((2, 1)), Gm.apply(u)]))
    rec = ilc.read_record(tmp_path / "mimo.h5")
    for name in ("inputs", "outputs", "errors", "error_norms", "reference"):
        assert np.array_equal(getattr(rec.history, name), getattr(learner.history, name)), name
    assert type(rec.law) is ilc.NormOptimal and rec.law.method == "auto"
    np.testing.assert_array_equal(rec.law.error_weight, law.error_weight)
    assert all(np.array_equal(getattr(rec.law.model, m), getattr(law.model, m)) for m in "ABCD")
    assert isinstance(rec.plant, ilc.LiftedSystem) and rec.plant.N == 15
    np.testing.assert_array_equal(rec.limits.amplitude, [50.0, 60.0])
    resumed = ilc.Learner.resume(tmp_path / "mimo.h5")
    assert np.array_equal(resumed.first_input(), u)
    assert resumed.certificate().verdict == learner.certificate().verdict


@pytest.mark.parametrize("law", [
    ilc.UpdateLaw(ilc.PType(0.5)),
    ilc.UpdateLaw(ilc.DType(0.01), Q=ilc.LTIFilter(ct.ss(0.5, 0.5, 1.0, 0.0, DT))),
    ilc.UpdateLaw(ilc.PDType(0.3, 0.001), Q=ilc.ZeroPhaseLowPass(20.0, order=3)),
    ilc.UpdateLaw(ilc.ModelInverse(ct.ss(MODEL), regularization=1e-3)),
    ilc.UpdateLaw(ilc.ModelInverse(ilc.LiftedMatrix(G.matrix, 1, 1, DT))),
    ilc.UpdateLaw(ilc.Gradient(ilc.LiftedSystem(MODEL, N), step=10.0)),
    ilc.NormOptimal(MODEL, method="dense"),
], ids=["P", "D+LTI", "PD+lowpass", "regularised", "lifted-matrix", "gradient", "norm-optimal"])
def test_every_law_serialises_as_its_defining_data(tmp_path, law):
    with h5py.File(tmp_path / "law.h5", "w") as f:
        write_object(f, "law", law)
    with h5py.File(tmp_path / "law.h5", "r") as f:
        again = read_object(f, "law")
    assert type(again) is type(law) and again is not law
    e = np.cos(np.linspace(0, 2, N))
    assert np.array_equal(again.update(G, REF, e), law.update(G, REF, e))


def test_what_cannot_be_recorded_or_rebuilt_is_refused(tmp_path):
    with h5py.File(tmp_path / "x.h5", "w") as f:
        with pytest.raises(TypeError, match=r"cannot record meta\['f'\]: a builtin_function"):
            write_object(f, "meta", {"f": len})
        with pytest.raises(TypeError, match=r"cannot record w\[1\]: an array of dtype complex"):
            write_object(f, "w", (1.0, np.array([1j])))
    with h5py.File(tmp_path / "x.h5", "w") as f:
        g = f.create_group("law")
        g.attrs["kind"], g.attrs["class"] = "object", "os:system"
        g2 = f.create_group("odd")
        g2.attrs["kind"] = "widget"
    with h5py.File(tmp_path / "x.h5", "r") as f:
        with pytest.raises(RecordError, match="not part of the ilc package"):
            read_object(f, "law")
        with pytest.raises(RecordError, match="unknown kind 'widget'"):
            read_object(f, "odd")
        with pytest.raises(RecordError, match="the record lacks /plant"):
            read_object(f, "plant")


def _copy_record(uninterrupted, tmp_path):
    path = tmp_path / "copy.h5"
    path.write_bytes(uninterrupted[0].read_bytes())
    return path


def test_corrupt_foreign_and_missing_files_give_a_clear_error(tmp_path, uninterrupted):
    text = tmp_path / "notes.h5"
    text.write_text("not a record")
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.create_dataset("x", data=np.arange(3))
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(uninterrupted[0].read_bytes()[:2000])
    cases = [
        (tmp_path / "nowhere.h5", "no record at"),
        (text, "is not a readable HDF5 file"),
        (foreign, "is an HDF5 file but not an ilc experiment record"),
        (truncated, "is not a readable HDF5 file|corrupt|malformed|lacks"),
    ]
    for path, message in cases:
        with pytest.raises(RecordError, match=message):
            ilc.load_record(path)
    with pytest.raises(RecordError, match="no record at"):
        ilc.Learner.resume(tmp_path / "nowhere.h5")

    broken = _copy_record(uninterrupted, tmp_path)
    with h5py.File(broken, "r+") as f:
        del f["trials/error"]
    with pytest.raises(RecordError, match="corrupt ilc record: it lacks trials/error"):
        ilc.read_record(broken)
    with h5py.File(broken, "r+") as f:
        f.attrs["format_version"] = 99
    with pytest.raises(RecordError, match="format version 99"):
        ilc.read_record(broken)
    short = _copy_record(uninterrupted, tmp_path)
    with h5py.File(short, "r+") as f:
        f["trials/input"].resize(3, axis=0)
    with pytest.raises(RecordError, match="trials/input hold.s. fewer than the 20 committed"):
        ilc.read_record(short)
    with pytest.raises(RecordError, match="exists: continue it with ilc.Learner.resume"):
        ilc.Learner(LAW, reference=REF, record=short)

"""``ilc record show`` and ``ilc record plot`` on a small recorded campaign."""

import re

import control as ct
import numpy as np
import pytest

import ilc
from ilc.reporting.cli import SHOW_ROWS, main

DT, N = 0.01, 15
PLANT = ct.c2d(ct.tf([40.0], [1.0, 4.0, 40.0]), DT)


def _record(path, trials, *, plant=None, limits=None):
    G = ilc.LiftedSystem(PLANT, N)
    law = ilc.UpdateLaw(ilc.ModelInverse(PLANT, gain=0.7))
    learner = ilc.Learner(law, plant=plant, reference=np.ones(N), record=path, limits=limits)
    u = learner.first_input()
    for _ in range(trials):
        try:
            u = learner.next_input(np.concatenate([[0.0], G.apply(u)]))
        except ilc.UnsafeUpdateError:
            u = learner.pending_input
    return learner


def test_show_prints_trials_error_norms_refusals_and_the_certificate(tmp_path, capsys):
    learner = _record(tmp_path / "a.h5", 5, plant=PLANT)
    assert main(["record", "show", str(tmp_path / "a.h5")]) == 0
    out = capsys.readouterr().out
    assert "5 trials of 15 samples, dt = 0.01, delay 1" in out
    rows = re.findall(r"^\s*(\d)\s+([\d.e+-]+)\s+([\d.e+-]+)\s+accepted", out, flags=re.M)
    assert [int(r[0]) for r in rows] == list(range(5))
    np.testing.assert_allclose([float(r[1]) for r in rows], learner.history.error_norms,
                               rtol=1e-3)
    assert "refused updates: 0" in out
    assert f"verdict: {learner.certificate().verdict}" in out


def test_show_of_a_long_record_without_a_plant_is_not_certified(tmp_path, capsys):
    lim = ilc.SafetyLimits(amplitude=800.0)  # the model inverse's input reaches 985
    _record(tmp_path / "b.h5", SHOW_ROWS + 5, limits=lim)
    assert main(["record", "show", str(tmp_path / "b.h5")]) == 0
    out = capsys.readouterr().out
    assert "certificate: not certified (certificate() needs a model of the machine" in out
    assert re.search(r"refused updates: [1-9]", out) and "refused: input limit" in out
    assert re.search(r"^0\s+3.873\s+1\s+accepted", out, flags=re.M)
    assert "law: UpdateLaw(L=ModelInverse(model=TransferFunction(1x1), gain=0.7" in out
    assert len(re.findall(r"^\s*\d+\s+[\d.e+-]+", out, flags=re.M)) == SHOW_ROWS


def test_plot_writes_a_png(tmp_path, capsys):
    _record(tmp_path / "c.h5", 3)
    assert main(["record", "plot", str(tmp_path / "c.h5")]) == 0
    assert (tmp_path / "c.h5.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {tmp_path / 'c.h5.png'}" in capsys.readouterr().out
    assert main(["record", "plot", str(tmp_path / "c.h5"), "--out", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").stat().st_size > 1000


@pytest.mark.parametrize("action", ["show", "plot"])
def test_a_file_that_is_not_a_record_exits_2_with_a_message(tmp_path, capsys, action):
    (tmp_path / "x.h5").write_text("hello")
    assert main(["record", action, str(tmp_path / "x.h5")]) == 2
    assert "ilc record: error: " in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["record"])

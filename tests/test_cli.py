import subprocess
import sys

import pytest

from ilc.cli import default_laws, main
from ilc.examples import servo_example


def test_report_prints_the_certificate_table(capsys):
    assert main(["report", "--samples", "80", "--trials", "3"]) == 0
    out = capsys.readouterr().out
    for row in ("P-type", "D-type", "PD-type", "model inverse (gain 1)"):
        assert row in out
    assert "| law | verdict |" in out
    assert "nan" not in out.lower()


def test_default_gains_follow_the_gain_intervals():
    import ilc

    G, model, _ = servo_example(N=60)
    laws = default_laws(G, model)
    p_law = next(v for k, v in laws.items() if k.startswith("P-type"))
    gi = ilc.gain_interval(G, "p")
    expected = gi.best_gain if gi.monotone else sum(gi.asymptotic) / 2
    assert p_law.L.gain == pytest.approx(expected)
    assert ilc.convergence(G, p_law).spectral_radius < 1


@pytest.mark.parametrize(("argv", "message"), [
    (["report", "--samples", "0"], "expected a positive integer"),
    (["report", "--trials", "x"], "expected a positive integer"),
    (["bogus"], "invalid choice"),
    ([], "required"),
])
def test_bad_arguments_exit_non_zero_with_a_message(capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_console_script_entry_point_runs():
    out = subprocess.run([sys.executable, "-m", "ilc.cli", "--version"], capture_output=True,
                         text=True, check=True)
    assert out.stdout.startswith("ilc ")

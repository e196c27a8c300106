import re
import subprocess
import sys

import numpy as np
import pytest

from ilc.reporting.cli import main
from ilc.reporting.report import MARKER, ReportError, prepare_directory


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "rep"
    assert main(["report", "--quick", "--out", str(out), "--seed", "3"]) == 0
    return out


def test_quick_report_writes_tables_and_figures(quick_report):
    text = (quick_report / "report.md").read_text()
    for row in ("P-type", "D-type", "PD-type", "model inverse (exact)", "gradient",
                "norm-optimal"):
        assert row in text
    for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        png = quick_report / link
        assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "nan" not in text.lower()
    # the findings are generated from the numbers; these are the paper's claims
    assert "a better model learns faster" in text
    # the throwing section discloses its one calibrated quantity beside the paper's figures
    assert "**Calibrated:** one physical quantity, the tilt of the hole's axis" in text
    assert "(the paper: +28 cm)" in text and "(the paper: throw 8)" in text
    assert "| unseen trajectory | fixed model | refined model | command-error model |" in text
    agree = float(re.search(r"rates agree within ([\d.e+-]+) %", text).group(1))
    assert agree < 5
    numbers = [float(x) for x in re.findall(r"(?<![\w.])-?\d+\.?\d*(?:e[+-]?\d+)?(?![\w.])",
                                            text)]
    assert numbers and np.all(np.isfinite(numbers))


def test_rewriting_own_directory_is_allowed_and_foreign_directory_refused(tmp_path, capsys):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(["report", "--quick", "--out", str(foreign)]) == 2
    assert "not empty and was not written by ilc report" in capsys.readouterr().err
    with pytest.raises(ReportError, match="is not a directory"):
        prepare_directory(foreign / "notes.txt")
    own = prepare_directory(tmp_path / "own")
    (own / "old.png").write_text("x")
    assert prepare_directory(own) == own and (own / MARKER).exists()
    assert prepare_directory(foreign, force=True) == foreign


@pytest.mark.parametrize(("argv", "message"), [
    (["report", "--seed", "-1"], "expected a non-negative integer"),
    (["report", "--seed", "x"], "expected a non-negative integer"),
    (["report", "--bogus"], "unrecognized arguments"),
    (["bogus"], "invalid choice"),
    ([], "required"),
])
def test_bad_arguments_exit_non_zero_with_a_message(capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_console_script_entry_point_runs():
    out = subprocess.run([sys.executable, "-m", "ilc.reporting.cli", "--version"],
                         capture_output=True,
                         text=True, check=True)
    assert out.stdout.startswith("ilc ")

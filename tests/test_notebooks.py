"""Every notebook runs, and the copy stored with its outputs is what running it gives now.

``python notebooks/execute.py`` re-executes and stores them; this test runs the same
check as ``python notebooks/execute.py --check``.
"""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("notebooks_execute",
                                               ROOT / "notebooks" / "execute.py")
execute = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(execute)


@pytest.mark.parametrize("path", execute.notebooks(), ids=lambda p: p.stem)
def test_notebook_runs_and_its_stored_outputs_are_current(path):
    assert execute.check(path) == []


def test_stale_detection_sees_changed_numbers_and_missing_outputs():
    import nbformat

    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print(1.5)")])
    fresh = nbformat.from_dict(nb)
    fresh.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1.5\n")]
    stored = nbformat.from_dict(fresh)
    assert execute.stale_reasons(stored, fresh) == []
    stored.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1.7\n")]
    assert execute.stale_reasons(stored, fresh) == ["cell 1: outputs differ"]
    stored.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1.6\n")]
    assert execute.stale_reasons(stored, fresh) == []  # 1.55 prints either way
    stored.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout",
                                                      text="1.5000000001\n")]
    assert execute.stale_reasons(stored, fresh) == []  # the last digits of a float

    def printed(text):
        out = nbformat.from_dict(fresh)
        out.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text=text)]
        return out

    # values at rounding level are the same value; small but real ones are not
    assert execute.stale_reasons(printed("error 5.2e-16\n"), printed("error 4.9e-16\n")) == []
    assert execute.stale_reasons(printed("error 5.2e-06\n"), printed("error 4.9e-06\n")) == [
        "cell 1: outputs differ"]
    stored.cells[0].outputs = []
    assert execute.stale_reasons(stored, fresh) == ["cell 1: stored without outputs"]


def _printed(text):
    import nbformat

    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print(x)")])
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text=text)]
    return nb


@pytest.mark.parametrize("stored, fresh", [
    ("4.83", "4.82"), ("0.761", "0.762"),           # a value of 4.825 (0.7615) rounds either way
    ("1.2e-05", "1.3e-05"), ("7.14e+04", "7.15e+04"),
    ("89.9", "90"), ("9.99", "10"), ("999", "1e+03"),   # %g at a power of ten
    ("27", "26.9"),                                 # %g drops the trailing zero of 27.0
    ("2.48e-16", "7.19e-16"),                       # rounding level: ATOL
    ("0.333333333", "0.33333333300001"),            # RTOL
])
def test_stale_check_passes_a_number_that_crosses_a_rounding_boundary(stored, fresh):
    assert execute.same_number(stored, fresh) and execute.same_number(fresh, stored)
    assert execute.stale_reasons(_printed(f"| x | {stored} |\n"),
                                 _printed(f"| x | {fresh} |\n")) == []


@pytest.mark.parametrize("stored, fresh", [
    ("4.83", "4.81"), ("0.761", "0.763"), ("1.2e-05", "1.4e-05"), ("7.14e+04", "7.16e+04"),
    ("27", "26.8"), ("5.3", "5.36"), ("5.2e-06", "4.9e-06"),
    ("17", "18"), ("4", "5"), ("1000", "1001"),    # counts are equal or they changed
])
def test_stale_check_fails_a_real_change_of_a_printed_number(stored, fresh):
    assert not execute.same_number(stored, fresh) and not execute.same_number(fresh, stored)
    assert execute.stale_reasons(_printed(f"| x | {stored} |\n"),
                                 _printed(f"| x | {fresh} |\n")) == ["cell 1: outputs differ"]


def test_stale_check_ignores_column_padding_not_words():
    assert execute.same_text("a    4.83\nbb   4.8\n", "a  4.82\nbb 4.8\n")
    assert not execute.same_text("trials 4.83", "trial 4.83")
    assert not execute.same_text("4.83 4.82", "4.83")


def test_stale_check_of_a_stored_number_against_the_value_it_prints():
    assert execute.agrees("4.83", 4.8249999) and execute.agrees("4.83", 4.8350001)
    assert not execute.agrees("4.83", 4.8151) and not execute.agrees("4.83", 4.8451)
    assert execute.agrees("23", 23.0) and not execute.agrees("23", 23.4)  # a count
    assert execute.agrees("23", 23.4999, unit=1) and execute.agrees("23", 22.5001, unit=1)
    assert not execute.agrees("23", 23.6, unit=1)

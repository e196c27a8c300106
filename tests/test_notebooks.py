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
    stored.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1.6\n")]
    assert execute.stale_reasons(stored, fresh) == ["cell 1: outputs differ"]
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

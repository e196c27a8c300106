"""The fuzz harness: every bad or edge input gives a clear error or a correct result.

The fixed cases (every canonical bad value of every argument kind at every entry
point, and the plant scenarios) run in full; the hypothesis property draws
further values of each kind (``HYPOTHESIS_PROFILE=explore`` searches wider).
See ``tests/fuzz_harness.py``; ``python analysis/fuzz_figures.py`` writes the figures.
"""

import pytest
from fuzz_harness import Case, Correct, Error, case_strategy, fixed_cases, outcome
from hypothesis import given

CASES = fixed_cases()


@pytest.mark.parametrize("case", CASES, ids=[f"{c.entry}:{c.label}" for c in CASES])
def test_fixed_case_is_clear_or_correct(case):
    verdict, detail = outcome(case)
    expected = "clear" if isinstance(case.expect, Error) else "correct"
    assert verdict == expected, detail


@given(case=case_strategy())
def test_drawn_case_is_clear_or_correct(case):
    verdict, detail = outcome(case)
    assert verdict != "other", f"{case.entry}({case.label}): {detail}"


def test_the_harness_tells_a_silent_wrong_result_and_a_confusing_error_apart():
    """The classifier itself: a wrong result and an error without the argument's name fail."""
    wrong = Case("x", "wrong", lambda: 1.0, Correct(lambda r: r == 2.0))
    unnamed = Case("x", "unnamed", lambda: int("x"), Error((ValueError,), "gain"))
    other_type = Case("x", "type", lambda: [][1], Error((ValueError,), "list"))
    silent = Case("x", "silent", lambda: 1.0, Error((ValueError,), "gain"))
    assert [outcome(c)[0] for c in (wrong, unnamed, other_type, silent)] == ["other"] * 4
    assert outcome(Case("x", "ok", lambda: 2.0, Correct(lambda r: r == 2.0)))[0] == "correct"
    named = Case("x", "named", lambda: float("gain"), Error((ValueError,), "gain"))
    assert outcome(named)[0] == "clear"


def _raise(exc):
    raise exc


class _Unprintable:
    def __repr__(self):
        return [][0]


def test_the_harness_sees_a_wrong_name_a_library_traceback_and_an_unusable_result():
    """Confusing errors the needle alone misses: the wrong argument named, an error raised
    inside numpy (even one whose text holds the needle), a result whose repr raises."""
    import numpy as np

    wrong_name = Case("x", "wrong name", lambda: _raise(ValueError("plant is continuous-time")),
                      Error((ValueError,), "continuous", ("plant ",)))
    right_name = Case("x", "right name", lambda: _raise(ValueError("model is continuous-time")),
                      Error((ValueError,), "continuous", ("plant ",)))
    inside = Case("x", "numpy", lambda: np.linalg.inv(np.zeros((2, 3))),
                  Error((np.linalg.LinAlgError,), "square"))
    unusable = Case("x", "repr", _Unprintable, Correct(lambda r: True))
    verdicts = [outcome(c) for c in (wrong_name, right_name, inside, unusable)]
    assert [v for v, _ in verdicts] == ["other", "clear", "other", "other"]
    assert verdicts[0][1].startswith("names 'plant ' instead of 'continuous'")
    assert verdicts[2][1].startswith("raised inside numpy: LinAlgError")
    assert verdicts[3][1].startswith("the result cannot be shown: IndexError")


def test_figures_script_counts_each_outcome(tmp_path):
    """``analysis/fuzz_figures.py`` tabulates tried / clear / correct / other per entry point."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "analysis" / "fuzz_figures.py"
    spec = importlib.util.spec_from_file_location("fuzz_figures", path)
    figures = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(figures)
    cases = [Case("f", "a", lambda: 1.0, Correct(lambda r: r == 1.0)),
             Case("f", "b", lambda: float("x"), Error((ValueError,), "x")),
             Case("g", "c", lambda: 1.0, Correct(lambda r: r == 2.0))]
    rows = [(c, "fixed", *outcome(c)) for c in cases]
    text = figures.write(rows, tmp_path / "fuzz.md", 0)
    assert "| `f` | 2 | 1 | 1 | 0 |" in text and "| `g` | 1 | 0 | 0 | 1 |" in text
    assert "| **all** | **3** | **1** | **1** | **1** |" in text
    assert "- `g` with `c`: wrong result: 1.0" in text
    assert "Silent: 1; confusing: 0 (0.0 % of the cases tried)." in text
    assert figures.kind_of_other("raised inside numpy: ValueError: x") == "confusing"
    assert figures.kind_of_other("returned 1.0 instead of raising") == "silent"
    assert (tmp_path / "fuzz.md").read_text() == text

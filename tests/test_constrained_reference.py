"""``ConstrainedNormOptimal``'s optimum against cvxpy with Clarabel, an independent solver.

The family and the claims are those of ``analysis/constrained_reference.py``, whose
table is ``analysis/results/constrained_reference.md``: the suite runs the same
family and asserts the same claims, and checks that the table lists this family.
"""

import importlib.util
import pathlib

import numpy as np
import pytest

pytest.importorskip("cvxpy")

ROOT = pathlib.Path(__file__).parents[1]
_PATH = ROOT / "analysis" / "constrained_reference.py"


@pytest.fixture(scope="module")
def reference():
    spec = importlib.util.spec_from_file_location("constrained_reference", _PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def rows(reference):
    return reference.run()


def test_every_case_has_the_reference_optimum_and_holds_its_bounds(reference, rows):
    for r in rows:
        assert r["reference_status"] == "optimal", r["case"]
        assert abs(r["relative_cost_difference"]) <= reference.COST_RTOL, r["case"]
        assert r["violation"] <= reference.BOUND_ATOL, r["case"]
        assert r["solver"] == "hpipm", r["case"]  # the default solver answered
        for other in ("osqp", "qpoases"):  # and the other solvers of the chain agree too
            assert abs(r[f"{other} difference"]) <= reference.COST_RTOL, (r["case"], other)
            assert r[f"{other} violation"] <= reference.BOUND_ATOL, (r["case"], other)
        assert r["agree"]


def test_the_family_covers_siso_mimo_every_bound_and_tiny_weights(reference, rows):
    cases = reference.family()
    assert {c["plant"].ninputs for c in cases} == {1, 2}
    kinds = {c["label"].split(": ")[1] for c in cases}
    assert kinds == {"input", "input+rate", "input+output", "input+rate+output"}
    assert min(c["change_weight"] for c in cases) == 1e-6
    assert max(c["change_weight"] for c in cases) == 1.0
    assert all(r["active_input_samples"] > 0 for r in rows)  # the bounds saturate


def test_the_results_file_is_this_family_and_states_the_claims(reference, rows):
    text = (ROOT / "analysis" / "results" / "constrained_reference.md").read_text()
    table = [line.split("|")[1:-1] for line in text.splitlines() if line.startswith("| ")]
    header, body = table[0], table[1:]
    col = {name.strip(): i for i, name in enumerate(header)}
    assert [b[col["case"]].strip() for b in body] == [r["case"] for r in rows]
    assert [b[col["solver"]].strip() for b in body] == [r["solver"] for r in rows]
    assert [int(b[col["saturated samples"]]) for b in body] == [
        r["active_input_samples"] for r in rows]
    for b in body:  # the stored numbers make the same claims (their digits are not compared)
        assert b[col["agree"]].strip() == "yes"
        for name in ("relative difference", "OSQP difference", "qpOASES difference"):
            assert abs(float(b[col[name]])) <= reference.COST_RTOL
        assert float(b[col["package violation"]]) <= reference.BOUND_ATOL
    costs = np.array([float(b[col["reference cost"]]) for b in body])
    np.testing.assert_allclose(costs, [r["reference_cost"] for r in rows], rtol=1e-4)
    assert "All cases agree: **True**" in text


def test_the_docs_quote_the_results_file(reference):
    text = (ROOT / "analysis" / "results" / "constrained_reference.md").read_text()
    summary = [line for line in text.splitlines() if line.startswith("All cases agree")]
    assert reference.docs_block("constrained_reference.py") == summary

"""Conformance of the verdicts with simulation over the curated family of
``analysis/conformance.py`` (short trials here; the analysis runs it longer)."""

import importlib.util
import pathlib

import pytest

from ilc.certificates.bounds import ASYMPTOTIC, DIVERGENT, MARGINAL, MONOTONE

_PATH = pathlib.Path(__file__).parents[1] / "analysis" / "conformance.py"


@pytest.fixture(scope="module")
def conformance():
    spec = importlib.util.spec_from_file_location("conformance", _PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def rows(conformance):
    return conformance.run(N=30, trials=200)


def test_every_verdict_agrees_with_200_simulated_trials(rows):
    bad = [(r["plant"], r["law"], r["verdict"], r["claim"]) for r in rows if not r["agree"]]
    assert bad == []
    assert all(r["trials"] >= 200 for r in rows)


def test_the_family_exercises_every_decided_verdict(rows):
    assert {MONOTONE, ASYMPTOTIC, MARGINAL, DIVERGENT} <= {r["verdict"] for r in rows}
    plants = {r["plant"] for r in rows}
    assert {"integrator servo", "PID loop (integrating controller)", "non-minimum-phase motor",
            "lightly damped resonance", "MIMO, near-equal singular values",
            "near-marginal laws"} <= plants


def test_a_wrong_claim_is_reported_as_a_disagreement(conformance, monkeypatch):
    import ilc

    G = ilc.LiftedSystem(conformance.family(20)[0][2].plant, 20)
    law = ilc.UpdateLaw(ilc.PType(0.5 / G.markov[0, 0, 0]))  # grows by ~1e9 first
    row = conformance.check(G, law, trials=50)
    assert row["verdict"] == ASYMPTOTIC and row["agree"]
    import dataclasses

    real = ilc.convergence
    monkeypatch.setattr(ilc, "convergence", lambda *a, **k: dataclasses.replace(
        real(*a, **k), transient_growth=1.0))  # a certificate that understates the growth
    row = conformance.check(G, law, trials=50)
    assert not row["agree"]  # the checker can fail

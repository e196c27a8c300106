"""The README's example runs, and what it claims holds."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_example_runs_and_theory_agrees_with_simulation(capsys):
    code = _blocks("python")[0]
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    rep, res = ns["rep"], ns["res"]
    assert rep.verdict == "monotone"
    ratios = res.error_norms[1:] / res.error_norms[:-1]
    assert np.all(ratios <= rep.error_monotone_bound * (1 + 1e-9))
    assert "monotone" in capsys.readouterr().out


def test_readme_opens_with_the_two_commands_and_ci_runs_the_test_command():
    bash = _blocks("bash")
    assert "ilc report" in bash[0] and "pytest" in bash[1]
    ci = (README.parent / ".ci" / "run").read_text()
    assert bash[1].strip() in ci

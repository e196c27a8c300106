"""Figures of the fuzz harness: cases tried, clear errors, correct results, anything else.

Runs every fixed case of ``tests/fuzz_harness.py`` (each canonical bad value of
each argument kind at each public entry point, and the plant scenarios:
unstable, non-minimum phase, delays longer than the trial, MIMO mismatches,
continuous-time and mismatched sample times, cutoffs above Nyquist) and
``--examples`` cases drawn by its hypothesis strategies, classifies each as

* **clear**: the documented exception type, with the argument's name (or the
  cause of an overflow) in the message;
* **correct**: a result that agrees with an independent computation;
* **other**: a silent wrong result (a wrong or unusable result, or a result where an
  error was due) or a confusing error (the wrong type, a message that does not name
  the argument or names another one, an error from inside numpy, scipy,
  python-control, matplotlib or CasADi),

and writes the counts per entry point to ``analysis/results/fuzz.md``, with every
*other* case listed (there should be none).

Usage, from the repository root::

    python analysis/fuzz_figures.py [--examples 400] [--out analysis/results/fuzz.md]
"""

from __future__ import annotations

import argparse
import datetime
import sys
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import fuzz_harness as fh  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402

__all__ = ["kind_of_other", "main", "run", "write"]


def kind_of_other(detail: str) -> str:
    """``"silent"`` (the call returned: a wrong or unusable result, or no error where one
    was due) or ``"confusing"`` (it raised, but not a clear error) for an *other* outcome."""
    returned = ("wrong result", "returned ", "the result cannot be shown", "check raised")
    return "silent" if detail.startswith(returned) else "confusing"


def run(examples: int, seed: int = 0) -> list[tuple[fh.Case, str, str, str]]:
    """``(case, source, verdict, detail)`` for the fixed cases and ``examples`` drawn ones."""
    rows = [(c, "fixed", *fh.outcome(c)) for c in fh.fixed_cases()]
    if examples:
        drawn = []

        @settings(max_examples=examples, deadline=None, database=None, derandomize=True,
                  suppress_health_check=list(HealthCheck))
        @given(case=fh.case_strategy())
        def collect(case):
            drawn.append((case, "drawn", *fh.outcome(case)))

        collect()
        rows += drawn
    return rows


def write(rows, out: Path, examples: int) -> str:
    """Write the markdown figures of ``rows`` to ``out`` and return the text."""
    per = defaultdict(Counter)
    for case, _, verdict, _ in rows:
        per[case.entry]["tried"] += 1
        per[case.entry][verdict] += 1
    total = Counter()
    for c in per.values():
        total.update(c)
    lines = [
        "# Fuzz harness",
        "",
        f"Command: `python analysis/fuzz_figures.py --examples {examples}` "
        f"({datetime.datetime.now().isoformat(timespec='seconds')}).",
        "",
        "Each case calls one public entry point with one bad or edge argument (wrong type, "
        "NaN/inf, wrong or empty shape, N = 0/1/huge, continuous-time or mismatched-dt "
        "system, unstable or non-minimum-phase plant, delay longer than the trial, MIMO "
        "size mismatch, zero/negative/complex gain, cutoff above Nyquist). *clear*: the "
        "documented exception type naming the argument (or the cause of an overflow); "
        "*correct*: a result that agrees with an independent computation; *other*: "
        "anything else (a silent wrong result or a confusing error).",
        "",
        f"Fixed cases: {sum(1 for r in rows if r[1] == 'fixed')}; drawn by hypothesis: "
        f"{sum(1 for r in rows if r[1] == 'drawn')}.",
        "",
        "| entry point | tried | clear | correct | other |",
        "|---|---|---|---|---|",
    ]
    for entry in sorted(per):
        c = per[entry]
        lines.append(f"| `{entry}` | {c['tried']} | {c['clear']} | {c['correct']} | "
                     f"{c['other']} |")
    lines.append(f"| **all** | **{total['tried']}** | **{total['clear']}** | "
                 f"**{total['correct']}** | **{total['other']}** |")
    others = [(case, detail) for case, _, verdict, detail in rows if verdict == "other"]
    kinds = Counter(kind_of_other(d) for _, d in others)
    share = 100 * kinds["confusing"] / max(total["tried"], 1)
    lines += ["", f"Silent: {kinds['silent']}; confusing: {kinds['confusing']} "
              f"({share:.1f} % of the cases tried)."]
    lines += ["", "## Other outcomes", ""]
    if others:
        lines += [f"- `{c.entry}` with `{c.label}`: " + " ".join(d.split()) for c, d in others]
    else:
        lines.append("None: every case gave a clear error or a correct result.")
    text = "\n".join(lines) + "\n"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=400,
                        help="cases drawn by the hypothesis strategies (default 400)")
    parser.add_argument("--out", type=Path, default=ROOT / "analysis" / "results" / "fuzz.md")
    args = parser.parse_args(argv)
    rows = run(args.examples)
    print(write(rows, args.out, args.examples))
    return 1 if any(r[2] == "other" for r in rows) else 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Execute the notebooks and store them with their outputs, or check that the stored ones are current.

    python notebooks/execute.py            # run every notebook, store it with outputs
    python notebooks/execute.py --check    # run every notebook, fail if a stored one is stale
    python notebooks/execute.py 03_planar_arm_and_the_paper.ipynb   # one notebook

A stored notebook is *current* when executing it now reproduces its stored
outputs: the same cells with the same sources, the same text outputs (numbers
compared at the precision they are printed at, see :func:`same_number`, so that a
float computed by another CPU or BLAS, whose last bits differ, does not count as a
change when its printed digits cross a rounding boundary; wall-clock times and the
warnings on stderr are not compared) and the same number of figures.
Figures themselves are not compared byte for byte (a new matplotlib changes
their pixels, not what they show).  The test suite runs the check
(``tests/test_notebooks.py``), so a notebook whose code or whose package
changed without being re-executed fails the tests.
"""

from __future__ import annotations

import argparse
import copy
import os
import re
import sys
from decimal import Decimal
from pathlib import Path

import nbformat
from nbclient import NotebookClient

__all__ = ["ATOL", "RTOL", "agrees", "check", "execute", "notebooks", "same_number", "same_text",
           "stale_reasons"]

HERE = Path(__file__).resolve().parent

#: Relative tolerance of numbers in text outputs, on top of their printed precision: the
#: values an ill-conditioned computation (a lifted inverse) gives on two machines differ
#: in more than their last bits.
RTOL = 1e-6

#: Absolute tolerance of numbers in text outputs: values at rounding level (an error
#: norm of 5e-16, a spectral radius of 1e-16) change with the order of a summation.
ATOL = 1e-12

#: Seconds one cell may take.
CELL_TIMEOUT = 600

#: The kernel's matplotlib backend: figures become ``image/png`` outputs.
INLINE_BACKEND = "module://matplotlib_inline.backend_inline"

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")

#: Wall-clock times ("0.45 s per update") change from run to run: not compared.
_TIME = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?\s*(?:s|ms|µs)\b")


def notebooks() -> list[Path]:
    """The notebooks of the repository, in order."""
    return sorted(HERE.glob("*.ipynb"))


def execute(path: Path) -> nbformat.NotebookNode:
    """Run a notebook in a fresh kernel (cwd: the notebooks folder); return it with outputs."""
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    # figures inline, whatever the caller's MPLBACKEND (the tests set Agg, which would
    # leave every figure out of the outputs)
    client.execute(env={**os.environ, "MPLBACKEND": INLINE_BACKEND})
    _normalise(nb)
    return nb


def _normalise(nb) -> None:
    """Drop what changes from run to run: timings and kernel details."""
    nb.metadata.pop("widgets", None)
    for key in ("language_info",):
        nb.metadata.pop(key, None)
    count = 0
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
        if cell.cell_type == "code":
            count += 1
            cell.execution_count = count
            for out in cell.outputs:
                if "execution_count" in out:
                    out.execution_count = count


_VOLATILE = [
    (re.compile(r"(?:/tmp|/var/folders)/[\w./-]+"), "<tmp path>"),
    (re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(?:\.\d+)?(?:[+-]\d\d:\d\d|Z)?"), "<time>"),
    (_TIME, "<time>"),
]


def _stable(text: str) -> str:
    """``text`` without what changes from run to run: temporary paths, time stamps, timings."""
    for pattern, repl in _VOLATILE:
        text = pattern.sub(repl, text)
    return text


def _texts(cell) -> list[str]:
    """The comparable outputs of a code cell: its stdout (joined: Jupyter splits streams
    arbitrarily), then each result or display (a figure counts as ``<figure>``), then
    errors.  Warnings on stderr are diagnostics and are not compared."""
    out = []
    stdout = "".join(o.text for o in cell.outputs
                     if o.output_type == "stream" and o.name == "stdout")
    if stdout:
        out.append("stdout:" + _stable(stdout))
    for o in cell.outputs:
        if o.output_type in ("execute_result", "display_data"):
            data = o.get("data", {})
            if "image/png" in data:
                out.append("<figure>")
            else:
                text = data.get("text/markdown") or data.get("text/plain")
                if text is not None:
                    out.append(_stable(text))
        elif o.output_type == "error":
            out.append(f"error:{o.ename}")
    return out


def _is_integer(token: str) -> bool:
    """An integer as printed: digits without a fractional digit or an exponent (``17``, ``5.``)."""
    return not re.search(r"\.\d|[eE]", token)


def _half_unit(token: str) -> Decimal:
    """Half a unit in the last printed digit: ``4.83`` -> 0.005, ``1.2e-05`` -> 0.05e-05,
    ``1e+03`` -> 500."""
    return Decimal(5).scaleb(Decimal(token).as_tuple().exponent - 1)


def same_number(a: str, b: str) -> bool:
    """Whether two printed numbers can print one value, computed on two machines.

    Each number stands for the interval it rounds: ± half a unit in its last printed
    digit (``4.83`` is 4.83 ± 0.005, ``1.2e-05`` is (1.2 ± 0.05)e-05), widened by
    :data:`RTOL` (relative) and :data:`ATOL` (values at rounding level, such as an error
    norm of 5e-16 that changes with the order of a summation). The two are the same
    when the intervals meet, so ``4.83`` and ``4.82`` (a value of 4.825 that rounds
    either way) are the same and ``4.83`` and ``4.81`` are not.

    Integers (no fractional digit, no exponent) are counts — trials, samples,
    iterations — and must be equal. An integer beside a decimal number is a float that
    ``%g`` printed without its trailing zeros (``27`` for 27.0, beside ``26.9``): it is
    given the precision of the other one. A float printed as an integer on both sides
    (``:.0f``, or ``:.3g`` above 100) is taken for a count: print such a value with a
    fractional digit or an exponent (``:#.3g``, ``:.2e``) if its units digit can round
    either way.
    """
    if a == b:
        return True
    x, y = Decimal(a), Decimal(b)
    int_a, int_b = _is_integer(a), _is_integer(b)
    if int_a and int_b:
        return x == y
    ha = _half_unit(b if int_a else a)
    hb = _half_unit(a if int_b else b)
    allowed = ha + hb + Decimal(RTOL) * max(abs(x), abs(y)) + Decimal(ATOL)
    return abs(x - y) <= allowed


def agrees(printed: str, value: float, *, unit: float | None = None) -> bool:
    """Whether ``printed`` (a number as a file stores it) prints ``value`` (computed now).

    ``value`` must lie in the interval of ``printed`` (± half a unit in its last digit,
    or ± ``unit / 2`` when the text does not show its precision, such as an integer
    printed by ``round``), widened by :data:`RTOL` and :data:`ATOL`. An integer without
    ``unit`` is a count and must be equal.
    """
    x = Decimal(printed)
    v = Decimal(float(value))
    if unit is not None:
        half = Decimal(float(unit)) / 2
    elif _is_integer(printed):
        return x == v
    else:
        half = _half_unit(printed)
    return abs(x - v) <= half + Decimal(RTOL) * max(abs(x), abs(v)) + Decimal(ATOL)


_SPACE = re.compile(r"[ \t]+")


def same_text(a: str, b: str) -> bool:
    """Whether two printed texts are the same but for the rounding of their numbers
    (:func:`same_number`) and the padding that aligns the columns of a table."""
    if _SPACE.sub(" ", _NUMBER.sub("#", a)) != _SPACE.sub(" ", _NUMBER.sub("#", b)):
        return False
    return all(same_number(x, y) for x, y in zip(_NUMBER.findall(a), _NUMBER.findall(b),
                                                  strict=True))


def stale_reasons(stored, fresh) -> list[str]:
    """Why a stored notebook differs from a fresh run of it (empty if current)."""
    reasons = []
    sc = [c for c in stored.cells if c.cell_type == "code"]
    fc = [c for c in fresh.cells if c.cell_type == "code"]
    if len(sc) != len(fc):
        return [f"{len(sc)} stored code cells, {len(fc)} now"]
    for i, (s, f) in enumerate(zip(sc, fc, strict=True), start=1):
        if s.source != f.source:
            reasons.append(f"cell {i}: source differs")
            continue
        st, ft = _texts(s), _texts(f)
        if not st and ft:
            reasons.append(f"cell {i}: stored without outputs")
        elif len(st) != len(ft) or not all(same_text(a, b) for a, b in zip(st, ft, strict=True)):
            reasons.append(f"cell {i}: outputs differ")
    return reasons


def check(path: Path) -> list[str]:
    """Execute ``path`` and return why its stored version is stale (empty if current)."""
    stored = nbformat.read(path, as_version=4)
    fresh = execute(path)
    errors = [f"cell raised {o.ename}: {o.evalue}" for c in fresh.cells if c.cell_type == "code"
              for o in c.outputs if o.output_type == "error"]
    return errors + stale_reasons(stored, fresh)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="notebook file names (default: all)")
    parser.add_argument("--check", action="store_true",
                        help="fail if a stored notebook is not what executing it gives")
    args = parser.parse_args(argv)
    paths = [HERE / n for n in args.names] if args.names else notebooks()
    failed = 0
    for path in paths:
        if args.check:
            reasons = check(path)
            print(f"{path.name}: {'current' if not reasons else 'STALE: ' + '; '.join(reasons)}")
            failed += bool(reasons)
        else:
            nb = execute(path)
            nbformat.write(copy.deepcopy(nb), path)
            print(f"{path.name}: executed and stored")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

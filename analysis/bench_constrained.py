"""Benchmark: the QP solvers of ``ConstrainedNormOptimal`` on a saturating update.

The hard case: the servo ``400/(s² + 8 s + 400)``, zero-order hold at 1 kHz, a
square wave of amplitude 2 (period 0.5 s) to follow from rest, ``error_weight=1``,
``change_weight=1e-4``, ``input_bounds=(-2.5, 2.5)``: the unconstrained update
asks for up to ±50, so most samples saturate.  One update from ``u = 0``.  The
"+rate, output" rows add ``rate_bounds=(-0.05, 0.05)`` and
``output_bounds=(-2.2, 2.2)``.

Each (solver, N) runs in its own process: its time is from building the QP to
the solution (the first update of a trial, the one that costs most), its memory
the peak resident memory above the process's memory before the QP was built.  A
case that passes the time or memory limit is stopped (its numbers are then lower
bounds, ``>``).  Solvers:

* ``hpipm`` — the law's update with its default solver alone: HPIPM on the
  stage-wise QP, called stage by stage, every bound of its answer checked;
* ``osqp`` — the law's update with its OSQP solver alone (OSQP, each answer
  refined by ``qrqp``, every answer checked in turn) on the same stage-wise QP;
* ``casadi-hpipm``, ``fatrop``, ``proxqp``, ``daqp``, ``qrqp``, ``highs`` — CasADi's
  ``conic`` front end on the same stage-wise QP (``hpipm`` and ``fatrop`` with
  the options ``N``, ``nx``, ``nu``, ``ng`` of its stage structure);
* ``qpoases (dense)`` — the law's update with its qpOASES solver alone, on the
  condensed "Toeplitz" QP in the inputs alone (dense ``N × N`` Hessian and
  rows): the baseline; ``osqp (dense)`` — one answer of OSQP on that QP.

For each: the largest bound violation of its answer (``u = Δ`` against
``±2.5`` and the other bounds; 0 when they hold), its cost relative to the best
cost of the same N, and its status.  Ratios are taken against ``hpipm`` at the
same N, in the same run.  The machine's load average is written beside the
timings (the machine may be shared).

Usage, from the repository root::

    python analysis/bench_constrained.py                 # the full table (minutes)
    python analysis/bench_constrained.py --quick         # N = 1000 only
    python analysis/bench_constrained.py --limit 120 --memory 6000
    python analysis/bench_constrained.py --rewrite       # the files again, from the .json

Results: ``analysis/results/bench_constrained.md`` and ``.json``; the summary
(which solver won, by how much, the targets) also goes into
``docs/laws/constrained.md``, between its markers.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import generated_blocks

RESULTS = Path(__file__).parent / "results"


DOCS = Path(__file__).parents[1] / "docs" / "laws" / "constrained.md"


def docs_block(source, text=None):
    """The lines between the markers of ``analysis/<source>`` in ``docs/laws/constrained.md``."""
    return generated_blocks.block(DOCS, source, text)


def update_docs(source, lines):
    """Put ``lines`` between the markers of ``analysis/<source>`` in the docs page."""
    generated_blocks.replace_block(DOCS, source, lines)
TARGETS = {10_000: 5.0, 100_000: 60.0}  # seconds for one update of the hard case

#: (solver, bounds, sizes) of the full run
PLAN = [
    ("hpipm", "input", (1000, 4000, 10_000, 100_000)),
    ("osqp", "input", (1000, 4000)),
    ("casadi-hpipm", "input", (1000, 4000)),
    ("fatrop", "input", (1000,)),
    ("proxqp", "input", (1000,)),
    ("daqp", "input", (1000,)),
    ("qrqp", "input", (1000,)),
    ("highs", "input", (1000,)),
    ("qpoases (dense)", "input", (1000, 4000)),
    ("osqp (dense)", "input", (1000,)),
    ("hpipm", "input, rate, output", (1000, 10_000, 100_000)),
    ("osqp", "input, rate, output", (1000,)),
    ("qpoases (dense)", "input, rate, output", (1000,)),
]


def _status_kib(field, pid="self") -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    return 0  # pragma: no cover


def hard_case(N, bounds="input"):
    """``(G, r, law keyword arguments)`` of the hard case."""
    import control as ct
    import scipy.signal

    import ilc

    plant = ct.c2d(ct.tf(400, [1, 8, 400]), 1e-3, "zoh")
    G = ilc.LiftedSystem(plant, N)
    r = 2 * scipy.signal.square(2 * np.pi * np.arange(N) * 1e-3 / 0.5)
    kw = {"error_weight": 1.0, "change_weight": 1e-4, "input_bounds": (-2.5, 2.5)}
    if "rate" in bounds:
        kw |= {"rate_bounds": (-0.05, 0.05), "output_bounds": (-2.2, 2.2)}
    return G, r, kw


def _conic(name, qp):
    """A CasADi conic solver on the stage-wise QP (the options of its structure)."""
    import casadi as ca

    from ilc.core.laws.constrained import SOLVER_TOLERANCE, _casadi

    h, a = _casadi(qp.H), _casadi(qp.A)
    T = qp.T
    structure = {"N": T, "nx": [0] + [qp.nX] * (T - 1) + [0], "nu": [qp.nu] * T + [0],
                 "ng": [qp.ng] * T + [0]}
    opts = {"error_on_fail": False}
    if name == "casadi-hpipm":
        opts |= structure | {"hpipm": {"mode": "robust", "iter_max": 200,
                                        **{f"res_{k}_max": SOLVER_TOLERANCE
                                           for k in "gbdm"}}}
        name = "hpipm"
    elif name == "fatrop":
        opts |= structure | {"structure_detection": "manual"}
    elif name == "proxqp":
        opts |= {"proxqp": {"eps_abs": 1e-9, "max_iter": 100_000}}
    elif name == "qrqp":
        opts |= {"print_iter": False, "print_header": False, "print_info": False,
                 "max_iter": 100_000}
    solver = ca.conic(f"bench_{name}", name, {"h": h.sparsity(), "a": a.sparsity()}, opts)

    def solve(g, lbx, ubx, lba, uba):
        clip = lambda v: np.clip(v, -1e20, 1e20)  # noqa: E731
        sol = solver(h=h, a=a, g=g, lbx=clip(lbx), ubx=clip(ubx), lba=clip(lba), uba=clip(uba))
        stats = solver.stats()
        return (qp.delta(sol["x"]), str(stats.get("return_status", "")),
                bool(stats["success"]))

    return solve


def case(solver, N, bounds, out):
    """One (solver, N) case in this process; writes its result as JSON to ``out``."""
    import ilc
    from ilc.core.laws import constrained

    warm = dict(zip(("solver", "N", "bounds"), (solver, 20, bounds), strict=True))
    if N > 20:  # load the libraries and plugins first: their memory is not the case's
        case(**warm, out=out)
    G, r, kw = hard_case(N, bounds)
    law = ilc.ConstrainedNormOptimal(G, **kw)
    u, e = np.zeros((1, N)), r[None].copy()
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5")  # restart the peak-memory count
    base = _status_kib("VmRSS")
    t0 = time.perf_counter()
    if solver in ("hpipm", "osqp", "qpoases (dense)"):
        # the law's own update with this solver alone: every answer it gives is checked
        dense = solver.endswith("(dense)")
        name = solver.split()[0]
        law = ilc.ConstrainedNormOptimal(G, **kw, solver=name)
        bound = constrained._ConstrainedBound(law, G, condensed=dense)
        bound.chain = [name]
        try:
            u1, (_, status, _, _) = bound.solve(u, e, r[None])
            ok = True
        except ilc.BoundViolationError as exc:
            u1, status, ok = None, f"no answer met the bounds: {exc.statuses[name]}", False
    else:  # one answer of a CasADi conic solver (or the package's OSQP on the dense QP)
        dense = solver.endswith("(dense)")
        bound = constrained._ConstrainedBound(law, G, condensed=dense)
        qp = bound.qp("condensed" if dense else "stage")
        name = solver.split()[0]
        solve = constrained._ConicSolver(name, qp).solve if name == "osqp" else _conic(name, qp)
        problem = bound._problem(qp, u, e, bound._signals(u, e, u, r[None]), 1.0)
        delta, status, ok = solve(*problem)
        u1 = u + delta
    elapsed = time.perf_counter() - t0
    if u1 is None:  # the law's solver gave no answer that meets the bounds
        res = {"time": elapsed, "memory_mib": (_status_kib("VmHWM") - base) / 1024,
               "bounds_held": False, "status": status, "success": False}
        Path(out).write_text(json.dumps(res))
        return
    worst = bound._worst(bound._signals(u, e, u1))
    excess = 0.0
    for s, lo, hi in bound._signals(u, e, u1).values():
        excess = max(excess, float(np.max(np.maximum(s - hi, lo - s))))
    d = u1 - u
    cost = float(np.sum((e - G.apply(d)) ** 2) + kw["change_weight"] * np.sum(d ** 2))
    res = {"time": elapsed, "memory_mib": (_status_kib("VmHWM") - base) / 1024,
           "violation": max(excess, 0.0), "bounds_held": worst is None, "cost": cost,
           "status": status, "success": ok, "saturated": float(np.mean(np.abs(u1) > 2.5 - 1e-6))}
    Path(out).write_text(json.dumps(res))


def run(solver, N, bounds, limit, memory):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    load = os.getloadavg()[0]
    proc = subprocess.Popen([sys.executable, __file__, "--case", solver, str(N), bounds, out],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.perf_counter()
    peak = 0
    while proc.poll() is None:
        with contextlib.suppress(FileNotFoundError, ProcessLookupError):
            peak = max(peak, _status_kib("VmHWM", proc.pid))
        elapsed = time.perf_counter() - t0
        if elapsed > limit or peak / 1024 > memory:
            proc.kill()
            proc.wait()
            Path(out).unlink(missing_ok=True)
            return {"solver": solver, "N": N, "bounds": bounds, "finished": False,
                    "time": elapsed, "memory_mib": peak / 1024, "load": load}
        time.sleep(0.05)
    text = Path(out).read_text() if Path(out).exists() else ""
    Path(out).unlink(missing_ok=True)
    if proc.returncode != 0 or not text:
        return {"solver": solver, "N": N, "bounds": bounds, "finished": False, "crashed": True,
                "time": time.perf_counter() - t0, "memory_mib": peak / 1024, "load": load,
                "status": f"crashed (the process exited with {proc.returncode})"}
    return {"solver": solver, "N": N, "bounds": bounds, "finished": True, "load": load,
            **json.loads(text)}


def main(plan=PLAN, limit=120.0, memory=6000.0) -> list[dict]:
    rows = []
    for solver, bounds, sizes in plan:
        for N in sizes:
            row = run(solver, N, bounds, limit, memory)
            rows.append(row)
            RESULTS.mkdir(exist_ok=True)  # kept as the run goes (a long run may be stopped)
            (RESULTS / "bench_constrained.partial.json").write_text(json.dumps(rows, indent=2))
            mark = "" if row["finished"] else ">"
            viol = row.get("violation", float("nan"))
            print(f"{solver:16s} {bounds:20s} N = {N:6d}: {mark}{row['time']:8.2f} s "
                  f"{mark}{row['memory_mib']:7.0f} MiB  viol {viol:.1e}  "
                  f"{row.get('status', 'stopped')}  (load {row['load']:.2f})", flush=True)
    for r in rows:  # the best cost of the same (N, bounds), and the time ratio to hpipm
        same = [s for s in rows if s["N"] == r["N"] and s["bounds"] == r["bounds"]
                and s["finished"] and s.get("bounds_held") and "cost" in s]
        if "cost" in r and same:
            best = min(s["cost"] for s in same)
            r["relative_cost"] = (r["cost"] - best) / best
        ref = [s for s in same if s["solver"] == "hpipm"]
        if ref:
            r["time_ratio"] = r["time"] / ref[0]["time"]
    write(rows, limit, memory)
    (RESULTS / "bench_constrained.partial.json").unlink(missing_ok=True)
    return rows


def _fmt(r, key, spec, lower=False):
    if key not in r:
        return "—"
    stopped = lower and not r["finished"] and not r.get("crashed")
    return (">" if stopped else "") + format(r[key], spec)


def _why(s):
    """Why a solver's answer does not count (empty when it does)."""
    if s.get("crashed"):
        return "crashed"
    if not s["finished"]:
        return "stopped"
    if not s.get("bounds_held"):
        return "bounds broken"
    if abs(s.get("relative_cost", 1)) > 1e-6:
        return "not the optimum"
    if not s.get("success"):
        return "reports failure"
    return ""


def verdict(rows):
    """The sentences of the results file: which solver won, by how much, the targets."""
    out = []
    hp = {(r["N"], r["bounds"]): r for r in rows if r["solver"] == "hpipm" and r["finished"]}
    kinds = list(dict.fromkeys(b for _, b in hp))
    for kind in kinds:
        for N in sorted(n for n, b in hp if b == kind):
            r = hp[(N, kind)]
            others = [s for s in rows if s["N"] == N and s["bounds"] == kind
                      and s["solver"] != "hpipm"]
            parts = [f"{s['solver']} {'>' if not s['finished'] and not s.get('crashed') else ''}"
                     f"{s['time'] / r['time']:.0f}×" + (f" ({_why(s)})" if _why(s) else "")
                     for s in others]
            line = (f"- {kind} bounds, N = {N}: hpipm {r['time']:.2f} s, {r['memory_mib']:.0f} "
                    f"MiB, bounds {'held' if r['bounds_held'] else 'BROKEN'}")
            if parts:
                line += "; the others take " + ", ".join(parts) + " its time"
                valid = [s for s in others if not _why(s)]
                if valid:
                    fastest = min(valid, key=lambda s: s["time"])
                    line += (f" (the fastest other solver that succeeds, meets the bounds and "
                             f"finds the same cost: {fastest['solver']}, "
                             f"{fastest['time'] / r['time']:.0f}× slower)")
                else:
                    line += " (no other solver succeeds, meets the bounds and finds the same cost)"
            if kind == "input" and N in TARGETS:
                line += (f"; target ≤ {TARGETS[N]:g} s: "
                         f"{'met' if r['time'] <= TARGETS[N] else 'MISSED'}")
            out.append(line + ".")
    sizes = sorted(n for n, b in hp if b == "input")
    if len(sizes) >= 2:
        a, b = hp[(sizes[0], "input")], hp[(sizes[-1], "input")]
        out.append(f"- hpipm memory per sample: {1024 * a['memory_mib'] / a['N']:.1f} KiB at "
                   f"N = {a['N']}, {1024 * b['memory_mib'] / b['N']:.1f} KiB at N = {b['N']} "
                   f"(O(N)); time per sample {1e6 * a['time'] / a['N']:.0f} µs and "
                   f"{1e6 * b['time'] / b['N']:.0f} µs.")
    return out


def write(rows, limit, memory):
    machine = platform.processor() or platform.machine()
    loads = [r["load"] for r in rows]
    lines = [
        "# Constrained norm-optimal update: QP solvers on a saturating case",
        "",
        f"`python analysis/bench_constrained.py` on {machine}, {os.cpu_count()} CPUs, python "
        f"{platform.python_version()}.  The hard case: 400/(s²+8s+400) at 1 kHz, square wave "
        "of amplitude 2, change weight 1e-4, input bounds ±2.5 (\"+rate, output\": also rate "
        "bounds ±0.05 per sample and output bounds ±2.2); one update from rest, from building "
        "the QP to its solution, each case in its own process.  Memory: peak resident memory "
        "above the process's memory before the QP was built.  `>`: stopped at the "
        f"{limit:g} s or {memory:g} MiB limit (lower bounds).  Violation: the largest amount "
        "by which the answer leaves a bound (0: every bound holds).  Relative cost: against "
        "the best answer of the same N that meets the bounds.  Ratio: time over hpipm's at "
        f"the same N.  Load average (1 min) before the cases: {min(loads):.2f} to "
        f"{max(loads):.2f} on {os.cpu_count()} CPUs (a shared machine: a load above "
        f"{os.cpu_count() - 1} slows the timings).",
        "",
        *verdict(rows),
        "",
        "| solver | bounds | N | time (s) | memory (MiB) | max violation | bounds held "
        "| relative cost | time ratio | status | load |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        held = ("yes" if r.get("bounds_held") else "NO") if r["finished"] else "—"
        status = str(r.get("status", "stopped at the limit"))
        if len(status) > 140:  # the whole of it is in the .json
            status = status[:140] + " …"
        if "success" in r:
            status += f" (reports {'success' if r['success'] else 'failure'})"
        lines.append(
            f"| {r['solver']} | {r['bounds']} | {r['N']} | {_fmt(r, 'time', '.2f', True)} | "
            f"{_fmt(r, 'memory_mib', '.0f', True)} | {_fmt(r, 'violation', '.1e')} | {held} | "
            f"{_fmt(r, 'relative_cost', '.1e')} | {_fmt(r, 'time_ratio', '.1f', True)} | "
            f"{status} | {r['load']:.2f} |")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_constrained.md").write_text("\n".join(lines) + "\n")
    (RESULTS / "bench_constrained.json").write_text(json.dumps(rows, indent=2) + "\n")
    update_docs("bench_constrained.py", verdict(rows))


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["--case"]:
        case(args[1], int(args[2]), args[3], args[4])
    else:
        opts = {"--limit": 120.0, "--memory": 6000.0}
        for flag in opts:
            if flag in args:
                i = args.index(flag)
                opts[flag] = float(args[i + 1])
                del args[i: i + 2]
        if "--rewrite" in args:  # the tables and the docs block again, from the stored rows
            write(json.loads((RESULTS / "bench_constrained.json").read_text()),
                  opts["--limit"], opts["--memory"])
            sys.exit(0)
        plan = PLAN
        if "--quick" in args:
            plan = [(s, b, tuple(n for n in sizes if n == 1000)) for s, b, sizes in PLAN]
        main(plan, opts["--limit"], opts["--memory"])

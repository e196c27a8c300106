"""The ``ilc`` command.

``ilc report`` runs the default study — operator comparison tables on a
flexible servo and on the planar arm, and the seed paper's three experiments —
and writes ``report.md`` with its figures into a directory.
"""

from __future__ import annotations

import argparse
import sys

from ilc._version import __version__

__all__ = [
    "build_parser",
    "main",
]


def _report(args) -> int:
    from threadpoolctl import threadpool_limits

    from ilc.reporting.report import ReportError, write_report

    try:
        # the study's dense problems are small: one BLAS thread per process is faster than
        # several synchronising over them (and does not fight other work for the cores)
        with threadpool_limits(limits=1, user_api="blas"):
            path = write_report(args.out, quick=args.quick, seed=args.seed, force=args.force)
    except ReportError as exc:
        print(f"ilc report: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ilc`` command."""
    parser = argparse.ArgumentParser(prog="ilc", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"ilc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("report", help="run the default study and write report.md and figures")
    rep.add_argument("--out", default="ilc-report",
                     help="output directory (default: ./ilc-report)")
    rep.add_argument("--quick", action="store_true", help="a short run (smoke test)")
    rep.add_argument("--seed", type=_non_negative_int, default=0,
                     help="seed of the noisy simulations (default 0)")
    rep.add_argument("--force", action="store_true",
                     help="write into a non-empty directory not written by ilc report")
    rep.set_defaults(func=_report)
    return parser


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def main(argv=None) -> int:
    """Entry point of the ``ilc`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

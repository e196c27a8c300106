"""The ``ilc`` command.

``ilc report`` runs the default study — operator comparison tables on a
flexible servo and on the planar arm, and the seed paper's three experiments —
and writes ``report.md`` with its figures into a directory.

Exit status: 0 on success; 2 for bad arguments or a refused directory (not
empty and not written by ``ilc report``); 3 when the output path cannot be
created or written; 130 when interrupted (Ctrl-C), after which a rerun into the
same directory is accepted.
"""

from __future__ import annotations

import argparse
import sys

from ilc._version import __version__

__all__ = [
    "EXIT_INTERRUPTED",
    "build_parser",
    "main",
]

#: Exit status after Ctrl-C (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130


def _report(args) -> int:
    from ilc.reporting.report import ReportError, write_report

    try:
        path = write_report(args.out, quick=args.quick, seed=args.seed, force=args.force)
    except ReportError as exc:
        print(f"ilc report: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("\nilc report: interrupted; the directory can be written again by a rerun",
              file=sys.stderr)
        return EXIT_INTERRUPTED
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

"""The ``ilc`` command.

``ilc report`` prints the convergence-certificate table of the built-in
example (a flexible servo under PD feedback, learned with a model whose
parameters are wrong) for P-, D-, PD-type and model-based learning.
"""

from __future__ import annotations

import argparse
import sys

from . import __version__

__all__ = ["build_parser", "default_laws", "main"]


def default_laws(G, model):
    """The laws of the report, with gains chosen by their convergence conditions.

    P- and D-type: the gain minimising the monotone bound when a monotone
    interval exists (:func:`ilc.gain_interval`), else the middle of the
    asymptotic interval (``g = 1/h_r``, resp. ``dt/h_r``: spectral radius 0).
    PD-type: half of each.  Model-based: the model inverse with gain 1 and 0.5.
    """
    from .bounds import gain_interval
    from .laws import UpdateLaw
    from .operators import DType, ModelInverse, PDType, PType

    def pick(family):
        gi = gain_interval(G, family)
        return gi.best_gain if gi.monotone else 0.5 * (gi.asymptotic[0] + gi.asymptotic[1])

    gp, gd = pick("p"), pick("d")
    return {
        f"P-type (Γ={gp:.3g})": UpdateLaw(PType(gp)),
        f"D-type (Γ={gd:.3g})": UpdateLaw(DType(gd)),
        f"PD-type (kp={gp / 2:.3g}, kd={gd / 2:.3g})": UpdateLaw(PDType(gp / 2, gd / 2)),
        "model inverse (gain 1)": UpdateLaw(ModelInverse(model)),
        "model inverse (gain 0.5)": UpdateLaw(ModelInverse(model, gain=0.5)),
    }


def _report(args) -> int:
    from .compare import certificate_table, to_markdown
    from .examples import servo_example

    G, model, reference = servo_example(N=args.samples)
    rows = certificate_table(G, default_laws(G, model), reference, trials=args.trials)
    print(f"# ilc report: flexible servo, N = {G.N} samples at dt = {G.dt:g} s, "
          f"delay r = {G.delay}\n")
    print("The model's load inertia is 30 % low, its coupling 20 % stiff, no friction.\n")
    print(to_markdown(rows))
    print(f"\n‖e_K‖/‖e_0‖: simulated error after K = {args.trials} trials.")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ilc`` command."""
    parser = argparse.ArgumentParser(prog="ilc", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"ilc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("report", help="convergence certificates of the built-in example")
    rep.add_argument("--samples", type=_positive_int, default=300,
                     help="samples per trial (default 300)")
    rep.add_argument("--trials", type=_positive_int, default=20,
                     help="learning trials simulated per law (default 20)")
    rep.set_defaults(func=_report)
    return parser


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def main(argv=None) -> int:
    """Entry point of the ``ilc`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

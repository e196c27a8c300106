"""Comparison tables, the report, figures, example plants and the ``ilc`` command.

* :mod:`~ilc.reporting.comparison`: :func:`compare`, every operator on a plant
  as a pandas ``DataFrame``;
* :mod:`~ilc.reporting.assistant`: :func:`design`, the design assistant: which law, and why;
* :mod:`~ilc.reporting.examples`: the flexible servo and its models;
* :mod:`~ilc.reporting.report`: ``ilc report``;
* :mod:`~ilc.reporting.figures`: the report's figures;
* :mod:`~ilc.reporting.cli`: the command line.
"""

from ilc.reporting import comparison, examples, figures
from ilc.reporting.assistant import DesignResult, ParameterBox, design
from ilc.reporting.comparison import compare

__all__ = [
    "DesignResult",
    "ParameterBox",
    "compare",
    "comparison",
    "design",
    "examples",
    "figures",
]

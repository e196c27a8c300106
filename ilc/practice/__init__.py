"""Running learning on a machine: a trial-by-trial learner, experiment records, feedback loops.

* :class:`Learner` — raw measurement in, next input out; safety limits; every
  trial appended to an HDF5 record; :meth:`Learner.resume` after a crash.
* :func:`load_record`, :func:`read_record`, :class:`Record` — read a record back
  (the layout is documented in :mod:`ilc.practice.records`).
* :class:`SafetyLimits` — amplitude, rate, change per trial, error growth.
* :func:`closed_loop` — the learning plant and the reference's response of a
  plant under feedback.
"""

from ilc.practice.learner import Learner
from ilc.practice.loops import LEARNING_INPUTS, ClosedLoop, closed_loop
from ilc.practice.records import FORMAT, FORMAT_VERSION, STATUS, Record, load_record, read_record
from ilc.practice.safety import SafetyLimits

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "LEARNING_INPUTS",
    "STATUS",
    "ClosedLoop",
    "Learner",
    "Record",
    "SafetyLimits",
    "closed_loop",
    "load_record",
    "read_record",
]

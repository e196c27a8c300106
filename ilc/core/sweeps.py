"""Independent tasks of a sweep, run in this process or on any executor.

A sweep (Monte Carlo runs, plant families, multi-start searches) is a list of
independent tasks.  :func:`run_tasks` runs them serially when ``executor`` is
``None``, otherwise submits them to ``executor`` — any
:class:`concurrent.futures.Executor` (a ``ProcessPoolExecutor`` for the cores
of one machine) or a ``dask.distributed.Client`` (a cluster) — and returns the
results in task order.  Results do not depend on where a task ran: randomness
comes from per-task seeds spawned with :func:`task_seeds`, never from a shared
generator, and warnings a task raises are recorded where it runs and re-issued
in the caller, in task order, exactly as a serial run issues them.

Tasks and their arguments travel to the workers by pickling, so they must be
module-level functions with picklable arguments (lifted systems, laws and
python-control state-space systems are).
"""

from __future__ import annotations

import warnings

import numpy as np

from ilc._validate import check_executor, spawn_seeds

__all__ = [
    "run_tasks",
    "task_seeds",
]


def task_seeds(seed, count: int) -> list[np.random.SeedSequence]:
    """``count`` independent seed sequences spawned from ``numpy.random.SeedSequence(seed)``.

    ``seed`` is ``None``, an integer, a :class:`numpy.random.SeedSequence` or a
    :class:`numpy.random.Generator` (advanced by one draw); see
    :func:`ilc._validate.spawn_seeds`.

    Examples
    --------
    >>> [s.spawn_key for s in task_seeds(0, 3)]
    [(0,), (1,), (2,)]
    """
    return spawn_seeds(seed, count)


def _recorded(fn, args):
    """Run ``fn(*args)`` recording its warnings as ``(category, message)`` pairs."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args)
    return out, [(w.category, str(w.message)) for w in caught]


def run_tasks(fn, tasks, executor=None, *, stacklevel: int = 2) -> list:
    """``[fn(*args) for args in tasks]``, serially or on ``executor``, in task order.

    Parameters
    ----------
    fn : callable
        A module-level function (picklable).
    tasks : iterable of tuple
        The argument tuples, one per task.
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Where to run the tasks; ``None`` runs them in this process.
    stacklevel : int
        ``stacklevel`` for the re-issued warnings, relative to the caller.

    Returns
    -------
    list
        The tasks' results, in the order of ``tasks``.

    Raises
    ------
    TypeError
        If ``executor`` has no ``submit`` method.

    Examples
    --------
    >>> from concurrent.futures import ThreadPoolExecutor
    >>> with ThreadPoolExecutor(2) as pool:
    ...     run_tasks(pow, [(2, 3), (3, 2)], pool)
    [8, 9]
    """
    check_executor(executor)
    tasks = [tuple(t) for t in tasks]
    if executor is None:
        pairs = [_recorded(fn, args) for args in tasks]
    else:
        futures = [executor.submit(_recorded, fn, args) for args in tasks]
        pairs = [f.result() for f in futures]
    for _, caught in pairs:
        for category, message in caught:
            warnings.warn(message, category, stacklevel=stacklevel + 1)
    return [out for out, _ in pairs]

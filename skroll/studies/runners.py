"""Where a sweep's chains run: in this process, on a pool of local worker processes (or an executor
given), or on a Dask distributed cluster; a point whose worker is lost is recorded as failed."""

import concurrent.futures as cf
import numbers
import os
import time
from collections.abc import Collection, Mapping

from .points import SweepError
from .processes import process_pool
from .solving import solve_chain
from .store import _ensure_local_files


def _lost(exc):
    """The row of a point whose worker raised instead of returning a row."""
    return {"status": "failed", "error": f"{type(exc).__name__}: {exc}", "solved": 1, "summary": None}


def _dask_client(scheduler):
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise SweepError("--scheduler needs dask.distributed: pip install 'skroll[dask]'") from exc
    if isinstance(scheduler, Client):
        return scheduler, False
    return Client(scheduler), True  # an address, or a cluster object (LocalCluster, ...)


def _run_on_dask(scheduler, todo, args, rows, out):
    """Solve the chains todo on a Dask cluster; write their files here too if the workers are remote."""
    client, owned = _dask_client(scheduler)
    try:
        from dask.distributed import as_completed

        futures = {
            client.submit(solve_chain, a, pure=False, key=f"skroll-{rows.labels[c[0]]}-{time.time_ns()}"): c
            for c, a in zip(todo, args)
        }
        for future in as_completed(futures):
            chain = futures[future]
            for i, row in zip(chain, _chain_rows(future, len(chain))):
                if out is not None:
                    _ensure_local_files(out / rows.labels[i], row, rows.scenes[i])
                rows.finish(i, row)
    finally:
        if owned:
            client.close()


def _chain_rows(future, n):
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - a lost or crashed worker: record its points and go on
        return [_lost(exc)] * n


def _run_locally(todo, args, finish, jobs, executor):
    """Solve the chains todo on the executor, in this process (one job) or on a new pool of jobs processes."""
    jobs = jobs or os.cpu_count() or 1
    jobs = max(1, min(jobs, len(todo)))
    if executor is not None:
        _run_on(executor, todo, args, finish)
    elif jobs == 1:
        for chain, a in zip(todo, args):
            for i, row in zip(chain, solve_chain(a)):
                finish(i, row)
    else:
        with process_pool(jobs) as pool:
            _run_on(pool, todo, args, finish)


def _run_on(pool, todo, args, finish):
    futures = {pool.submit(solve_chain, a): c for c, a in zip(todo, args)}
    for future in cf.as_completed(futures):
        chain = futures[future]
        for i, row in zip(chain, _chain_rows(future, len(chain))):
            finish(i, row)


#: what each kind of study argument accepts, as its TypeError says (check_arguments)
ACCEPTS = {
    "int": "a whole number (int)",
    "number": "a number (int or float)",
    "numbers": "a list of numbers (int or float)",
    "path": "a path (str or os.PathLike)",
    "text": "a str",
    "names": "field names: a list of str or one comma-separated str",
    "values": "a {section.key: values} mapping or (section.key, values) pairs, values a list, tuple or array; "
    "or a list of point dicts",
}


def _is_number(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


_TESTS = {
    "int": lambda v: isinstance(v, numbers.Integral) and not isinstance(v, bool),
    "number": _is_number,
    "numbers": lambda v: isinstance(v, Collection) and not isinstance(v, str) and all(_is_number(x) for x in v),
    "path": lambda v: isinstance(v, str | os.PathLike),
    "text": lambda v: isinstance(v, str),
    "names": lambda v: isinstance(v, str) or isinstance(v, Collection) and all(isinstance(x, str) for x in v),
    "values": lambda v: _is_variations(list(v.items()) if isinstance(v, Mapping) else v),
}


def _is_variations(v):
    def values(x):
        return isinstance(x, Collection) and not isinstance(x, str | bytes | Mapping)

    pair = lambda p: isinstance(p, list | tuple) and len(p) == 2 and isinstance(p[0], str) and values(p[1])  # noqa: E731
    return isinstance(v, list | tuple) and all(isinstance(p, Mapping) or pair(p) for p in v)


def check_arguments(function, **named):
    """A TypeError naming the first argument of ``function`` (name=(value, kind), kind a key of ACCEPTS) whose
    value is neither None nor of its kind: the entry check of run_sweep, run_curve, calibrate, solve_accurate."""
    for name, (value, kind) in named.items():
        if value is not None and not _TESTS[kind](value):
            raise TypeError(f"{function}: {name}: expected {ACCEPTS[kind]} or None, not {type(value).__name__}")

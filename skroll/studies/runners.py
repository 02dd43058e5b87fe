"""Where a sweep's chains run: in this process, on a pool of local worker processes (or an executor
given), or on a Dask distributed cluster; a point whose worker is lost is recorded as failed."""

import concurrent.futures as cf
import os
import time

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

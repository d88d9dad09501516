"""Where the groups of a sweep are fitted: this process's threads, or a Dask cluster.

Each group's fit is a pure, self-seeded function of its task (window data, seeds, seed),
so :class:`GroupMap` may run the tasks anywhere and in any order: the results come back
in task order and do not depend on the number of workers.

BLAS runs on one thread while a local map is open, with one worker or many: OpenBLAS splits
long products (measured here from 20,000 terms) between its threads, so their rounding
depends on its thread count, and one thread is what a ``dask.distributed`` worker gets
(its nanny sets ``OPENBLAS_NUM_THREADS=1``). The fits then take the same path in this thread, in
worker threads and on a cluster, and the cores go to the groups rather than to BLAS's
threads synchronising over small matrices.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

from .._cluster import connect
from .._validation import check_count

__all__ = ["GroupMap"]


class GroupMap:
    """Map a function over tasks in threads (``workers``) or on a cluster (``scheduler``).

    A context manager: the thread pool or the cluster's client lives as long as the block.

    Parameters
    ----------
    workers : int, optional
        Threads fitting groups at once (None: every core, ``os.cpu_count()``; 1: in this
        thread, one after another).
    scheduler : None, str or distributed.Client
        ``"tcp://HOST:PORT"`` (or a client): the groups go to that ``dask.distributed``
        cluster instead, and ``workers`` is the cluster's business.

    Examples
    --------
    >>> with GroupMap(workers=2) as groups:
    ...     groups.map(abs, [-1, 2, -3])
    [1, 2, 3]
    """

    def __init__(self, workers=None, scheduler=None):
        self.workers = (
            os.cpu_count() or 1
            if workers is None
            else check_count("workers", workers, 1, fix="pass a number of cores, 1 or more")
        )
        self.scheduler = scheduler
        self._pool = None
        self._client = None
        self._own = False
        self._blas = None

    def __enter__(self):
        if self.scheduler is not None:
            self._client, self._own = connect(self.scheduler)
            return self
        from threadpoolctl import threadpool_limits

        # entered and left in this thread only: threadpoolctl's limits are process-wide
        self._blas = threadpool_limits(limits=1, user_api="blas")
        if self.workers > 1:
            self._pool = ThreadPoolExecutor(max_workers=self.workers)
        return self

    def __exit__(self, *exc):
        if self._blas is not None:
            self._blas.restore_original_limits()
            self._blas = None
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self._client is not None and self._own:
            self._client.close()
        self._client = None

    def map(self, func, tasks, tick=None):
        """``[func(task) for task in tasks]``, run where this map runs; ``tick()`` per task done."""
        tick = tick or (lambda: None)
        if self._client is not None and len(tasks) > 0:
            from distributed import as_completed

            futures = self._client.map(func, tasks, pure=False)
            for _ in as_completed(futures):
                tick()
            return self._client.gather(futures)
        if self._pool is None or len(tasks) <= 1:
            out = []
            for task in tasks:
                out.append(func(task))
                tick()
            return out
        futures = [self._pool.submit(func, task) for task in tasks]
        out = []
        for future in futures:  # in task order; a failed task raises here
            out.append(future.result())
            tick()
        return out

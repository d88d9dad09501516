"""Independent tasks on Dask: the local scheduler by default, a cluster when asked.

Studies and campaigns are lists of pure, self-seeded tasks; :func:`map_tasks` runs
them through Dask and returns the results in task order, so where they run changes
nothing in the results. Nothing home-made stands in for a scheduler.
"""

from __future__ import annotations

from .._cluster import connect
from .._progress import as_progress

__all__ = ["LOCAL_SCHEDULERS", "map_tasks"]

#: Where study tasks run: Dask's local schedulers by name, or a dask.distributed address.
LOCAL_SCHEDULERS = ("processes", "threads", "sync")


def map_tasks(func, tasks, scheduler, progress=None, desc="tasks"):
    """Apply ``func`` to every task through Dask, results in task order.

    Parameters
    ----------
    func : callable
        A pure function of one task (module level, so that it pickles).
    tasks : list
        Independent, self-seeded tasks: where they run changes nothing in the results.
    scheduler : None, str or distributed.Client
        ``None`` or ``"processes"``: Dask's local multiprocessing scheduler over the
        machine's cores; ``"threads"`` or ``"sync"``: Dask's other local schedulers;
        ``"tcp://HOST:PORT"`` (or a ``dask.distributed.Client``): that cluster.
    progress : None, bool or callable
        The convention of ``docs/conventions.md`` (Progress): ``None``/``False`` silent,
        ``True`` a ``tqdm.auto`` bar over the tasks (``TQDM_DISABLE=1`` silences it), or
        ``progress(fraction, message)``, called as tasks finish and last with 1.0.
    desc : str
        Label of the progress bar and of the messages.

    Returns
    -------
    list
        ``func(task)`` for every task, in task order.

    Examples
    --------
    >>> seen = []
    >>> map_tasks(abs, [-1, 2, -3], "sync", lambda fraction, message: seen.append(fraction))
    [1, 2, 3]
    >>> [round(f, 3) for f in seen]
    [0.333, 0.667, 1.0]
    """
    report = as_progress(progress, desc=desc, total=len(tasks), unit="task")
    done = [0]

    def tick():
        done[0] += 1
        report(done[0] / max(len(tasks), 1), f"{desc}: {done[0]} of {len(tasks)}")

    with report:
        if scheduler is None or scheduler in LOCAL_SCHEDULERS:
            return _map_local(func, tasks, scheduler or "processes", tick)
        return _map_distributed(func, tasks, scheduler, tick)


def _map_local(func, tasks, scheduler, tick):
    import os

    import dask
    from dask.callbacks import Callback

    if len(tasks) <= 1 or scheduler == "sync":
        scheduler, workers = "sync", 1
    else:
        workers = min(len(tasks), os.cpu_count() or 1)

    class _Tick(Callback):
        def _posttask(self, key, result, dsk, state, worker_id):
            tick()

    jobs = [dask.delayed(func, pure=False)(task) for task in tasks]
    with _Tick():
        return list(dask.compute(*jobs, scheduler=scheduler, num_workers=workers))


def _map_distributed(func, tasks, scheduler, tick):
    client, own = connect(scheduler)  # a clear message when the extra is missing
    from distributed import as_completed

    try:
        futures = client.map(func, tasks, pure=False)
        for _ in as_completed(futures):
            tick()
        return client.gather(futures)
    finally:
        if own:
            client.close()

"""Independent tasks on Dask: the local scheduler by default, a cluster when asked.

Studies and campaigns are lists of pure, self-seeded tasks; :func:`map_tasks` runs
them through Dask and returns the results in task order, so where they run changes
nothing in the results. Nothing home-made stands in for a scheduler.
"""

from __future__ import annotations

from ..errors import SurveyError

__all__ = ["LOCAL_SCHEDULERS", "map_tasks"]

#: Where study tasks run: Dask's local schedulers by name, or a dask.distributed address.
LOCAL_SCHEDULERS = ("processes", "threads", "sync")


def map_tasks(func, tasks, scheduler, progress, desc="filter study"):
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
    progress : bool
        A ``tqdm.auto`` bar that advances as tasks finish.
    desc : str
        Label of the progress bar.
    """
    from tqdm.auto import tqdm

    bar = tqdm(total=len(tasks), desc=desc, disable=not progress)
    try:
        if scheduler is None or scheduler in LOCAL_SCHEDULERS:
            return _map_local(func, tasks, scheduler or "processes", bar)
        return _map_distributed(func, tasks, scheduler, bar)
    finally:
        bar.close()


def _map_local(func, tasks, scheduler, bar):
    import os

    import dask
    from dask.callbacks import Callback

    if len(tasks) <= 1 or scheduler == "sync":
        scheduler, workers = "sync", 1
    else:
        workers = min(len(tasks), os.cpu_count() or 1)

    class _Tick(Callback):
        def _posttask(self, key, result, dsk, state, worker_id):
            bar.update(1)

    jobs = [dask.delayed(func, pure=False)(task) for task in tasks]
    with _Tick():
        return list(dask.compute(*jobs, scheduler=scheduler, num_workers=workers))


def _map_distributed(func, tasks, scheduler, bar):
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - the extra is installed by make test
        raise SurveyError(
            f"scheduler={scheduler!r} needs dask.distributed",
            fix="pip install 'cartgps[distributed]'",
        ) from None
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout="20s") if own else scheduler
    except OSError as exc:
        raise SurveyError(
            f"cannot reach the Dask scheduler at {scheduler} ({exc})",
            fix="start it (dask scheduler; dask worker ADDRESS) or check the address",
        ) from None
    try:
        futures = client.map(func, tasks, pure=False)
        for _ in as_completed(futures):
            bar.update(1)
        return client.gather(futures)
    finally:
        if own:
            client.close()

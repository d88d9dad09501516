"""A ``dask.distributed`` client for a scheduler address, as the campaign and fit maps use it."""

from __future__ import annotations

from .errors import SurveyError

__all__ = ["connect"]


def connect(scheduler):
    """A ``distributed.Client`` of ``scheduler`` and whether the caller opened it (to close).

    Parameters
    ----------
    scheduler : str or distributed.Client
        An address (``tcp://HOST:8786``) or a client already open.

    Returns
    -------
    (distributed.Client, bool)

    Raises
    ------
    SurveyError
        When ``dask.distributed`` is missing or the scheduler cannot be reached.
    """
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - the extra is installed by make test
        raise SurveyError(
            f"scheduler={scheduler!r} needs dask.distributed",
            fix="pip install 'cartgps[distributed]'",
        ) from None
    if isinstance(scheduler, Client):
        return scheduler, False
    try:
        return Client(scheduler, timeout="20s"), True
    except OSError as exc:
        raise SurveyError(
            f"cannot reach the Dask scheduler at {scheduler} ({exc})",
            fix="start it (dask scheduler; dask worker ADDRESS) or check the address",
        ) from None

"""The one ``progress=`` convention of long-running functions (``docs/conventions.md``, Progress).

Every long function takes ``progress=``, one of:

* ``None`` (or ``False``): silent;
* ``True``: a ``tqdm.auto`` bar on stderr, which ``TQDM_DISABLE=1`` silences;
* a callable, called as ``progress(fraction, message)`` with ``fraction`` a float in
  [0, 1] that never decreases and ends at 1.0, and ``message`` a short text naming the
  current step (it may be ``""``).

:func:`as_progress` turns any of the three into a :class:`Progress`, the callable the
function reports to, so the conversion lives here once.
"""

from __future__ import annotations

from .errors import SurveyError

__all__ = ["Progress", "as_progress"]


class Progress:
    """What a long function reports to: ``report(fraction, message="")``.

    Fractions are clipped to [0, 1] and never go back; 1.0 is reported once, and
    :meth:`close` reports it if the work ended without (an error closes a bar as is).

    Parameters
    ----------
    callback : callable or None
        ``callback(fraction, message)``; None for a bar or for silence.
    bar : tqdm.tqdm or None
        The bar to advance (its ``total`` steps for the fraction 1).
    """

    def __init__(self, callback=None, bar=None):
        self._callback = callback
        self._bar = bar
        self._fraction = 0.0
        self._done = False

    @property
    def fraction(self):
        """The last fraction reported (0 before the first)."""
        return self._fraction

    def __call__(self, fraction, message=""):
        if self._done:
            return
        fraction = min(1.0, max(self._fraction, float(fraction)))
        self._fraction = fraction
        if self._bar is not None:
            if message:
                self._bar.set_postfix_str(message, refresh=False)
            self._bar.update(round(self._bar.total * fraction) - self._bar.n)
        if self._callback is not None:
            self._callback(fraction, message)
        if fraction >= 1.0:
            self._done = True
            if self._bar is not None:
                self._bar.close()

    def close(self, message=""):
        """Report 1.0 unless already reported, and close the bar."""
        self(1.0, message)

    def abort(self):
        """Close the bar where it stands (the work failed); nothing more is reported."""
        self._done = True
        if self._bar is not None:
            self._bar.close()

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback):
        if kind is None:
            self.close()
        else:
            self.abort()


def as_progress(progress, *, desc="cartgps", total=100, unit="%", leave=True):
    """The :class:`Progress` of a function's ``progress=`` argument.

    Parameters
    ----------
    progress : None, bool or callable
        ``None``/``False``: silent; ``True``: a ``tqdm.auto`` bar on stderr (silenced
        by ``TQDM_DISABLE=1``); a callable: called as ``progress(fraction, message)``.
    desc : str
        Label of the bar.
    total, unit : int, str
        Steps of the bar for the whole work and their unit (e.g. the number of tasks
        and ``"task"``); the callable sees fractions whatever they are.
    leave : bool
        Whether the bar stays on screen when done.

    Returns
    -------
    Progress

    Raises
    ------
    processing.errors.SurveyError
        ``progress`` is none of the three.

    Examples
    --------
    >>> seen = []
    >>> with as_progress(lambda fraction, message: seen.append((fraction, message))) as report:
    ...     report(0.5, "half way")
    >>> seen
    [(0.5, 'half way'), (1.0, '')]
    >>> as_progress(None)(0.5)  # silent
    >>> as_progress("yes")
    Traceback (most recent call last):
    ...
    processing.errors.SurveyError: progress must be None, True or False, or a callable \
progress(fraction, message), got 'yes'. Fix: pass progress=True for a bar, or a function \
of (fraction, message).
    """
    if isinstance(progress, Progress):
        return progress
    if progress is None or progress is False:
        return Progress()
    if progress is True:
        from tqdm.auto import tqdm

        # no disable= here: an explicit argument would override TQDM_DISABLE
        return Progress(bar=tqdm(total=max(int(total), 1), desc=desc, unit=unit, leave=leave))
    if callable(progress):
        return Progress(callback=progress)
    raise SurveyError(
        f"progress must be None, True or False, or a callable progress(fraction, message), "
        f"got {progress!r}",
        fix="pass progress=True for a bar, or a function of (fraction, message)",
    )

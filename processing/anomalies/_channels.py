"""Which of a survey's channels hold EMI and which total-field readings, guessed from names.

Loggers name their sensor columns in many ways (``EM61``, ``EM_ch1 [mV]``, ``gate1``,
``TF_nT``, ``Mag1``, ``TOP_RDG``). A name is split into its words (runs of letters,
case ignored, so units in brackets and after underscores are words too; two neighbouring
words also count joined) and a channel
is EMI or magnetic when one of its words is in :data:`EMI_WORDS` or :data:`MAG_WORDS`.
Whole words only: ``Temperature`` holds no ``em`` and ``Count`` no ``nt``. The panels
and the report both call :func:`guess_channels`, so they choose the same channels.
"""

from __future__ import annotations

import re
from typing import NamedTuple

__all__ = ["EMI_WORDS", "MAG_WORDS", "NOT_MAG_WORDS", "SensorChannels", "guess_channels"]

#: Words naming an EMI (time-domain metal detector) channel, in mV: Geonics ``EM61``/``EM``
#: names, the EM61-MK2 time ``gate`` columns of the ``.R61`` reader, and the unit ``mV``.
EMI_WORDS = frozenset({"em", "emi", "gate", "mv"})

#: Words naming a total-field magnetometer channel, in nT (``rdg``: Geometrics readings).
MAG_WORDS = frozenset({"mag", "magnetic", "magnetometer", "tmi", "tf", "totalfield", "nt", "rdg"})

#: Words of a magnetic channel that is not a total field (a gradient, in nT/m).
NOT_MAG_WORDS = frozenset({"grad", "gradient", "vrt"})


class SensorChannels(NamedTuple):
    """The guessed channels (None where the survey has none)."""

    emi: str | None
    mag: str | None


def _words(name):
    """The name's words, and each two neighbours joined (``Total_Field`` -> ``totalfield``)."""
    words = re.findall(r"[a-z]+", str(name).lower())
    return set(words) | {a + b for a, b in zip(words[:-1], words[1:], strict=True)}


def guess_channels(names):
    """The first EMI and the first total-field channel among ``names``, by their words.

    Parameters
    ----------
    names : iterable of str
        Channel names in file order (e.g. :attr:`processing.Survey.channels`).

    Returns
    -------
    SensorChannels
        ``(emi, mag)``; either is None when no name fits. One column never fills both:
        a name that reads as both is EMI.

    Examples
    --------
    >>> guess_channels(["Temperature", "EM_ch1 [mV]", "TF_nT"])
    SensorChannels(emi='EM_ch1 [mV]', mag='TF_nT')
    >>> guess_channels(["quality", "satellites", "hdop"])
    SensorChannels(emi=None, mag=None)
    """
    names = [str(n) for n in names]
    emi = next((n for n in names if _words(n) & EMI_WORDS), None)
    mag = next(
        (n for n in names if n != emi and _words(n) & MAG_WORDS and not _words(n) & NOT_MAG_WORDS),
        None,
    )
    return SensorChannels(emi, mag)

"""Valid values of the options that the argument checks and the functions taking them share.

They live at the bottom of the package so that :mod:`processing._validation` can check an
option before any work without importing the layer that uses it (that would be an import
cycle). :mod:`processing.positioning` exports them; the command, the widgets and the tests
take them from there.
"""

__all__ = ["DEFAULT_ORDER", "METHODS", "WINDOWS"]

#: Correction methods, the CLI's ``--method`` choices. ``auto`` picks the best the data allows.
METHODS = ("auto", "raw", "lpf", "linear-predictive", "hmm", "smoother", "imu")
#: Filter order used when none is given (the report's LPF-6 baseline).
DEFAULT_ORDER = 6
#: The low-pass windows of the report's Fig. 7.
WINDOWS = ("rectangular", "triangular", "hamming")

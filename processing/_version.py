"""The package version, in a module of its own so that any layer can read it without a cycle.

:mod:`processing` exports it as ``__version__``.
"""

#: The cartgps version (as in ``pyproject.toml``).
VERSION = "0.1.0"

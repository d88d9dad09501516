"""The fixes near a point, in O(log n): one ``scipy.spatial.cKDTree`` per channel.

The fit windows (data within a radius of a group's picks) and the fits' models near them
are looked up in the tree instead of by distances to every fix, so fitting a channel costs
O(n log n) in its fixes, not O(fixes × groups). Each lookup asks the tree for a hair more
than the rule and then applies the rule's exact ``np.hypot`` test, so the points chosen are
those of the brute-force rule to the last bit. Lengths in metres (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["FixTree"]

# the tree is asked for this much more than the rule (relative), the exact test then decides
_SLACK = 1e-9


class FixTree:
    """The usable fixes of a channel (``ok``) in a k-d tree, built once.

    Parameters
    ----------
    east, north : ndarray
        Positions (m) of every survey row.
    ok : ndarray of bool
        The rows that are usable (finite positions and datum).

    Examples
    --------
    >>> east, north = np.arange(5.0), np.zeros(5)
    >>> tree = FixTree(east, north, np.array([True, True, False, True, True]))
    >>> tree.window([(1.0, 0.0)], 1.0).tolist()  # row 2 is not usable
    [0, 1]
    >>> tree.near(np.array([0, 1, 3, 4]), (3.2, 0.0), 1.0).tolist()  # positions in the index
    [2, 3]
    """

    def __init__(self, east, north, ok):
        self.east = np.asarray(east, float)
        self.north = np.asarray(north, float)
        self.usable = np.flatnonzero(ok)
        points = np.column_stack([self.east[self.usable], self.north[self.usable]])
        self._tree = cKDTree(points if points.size else np.zeros((0, 2)))

    def _rows_near(self, centre, radius):
        """Rows (sorted) of the usable fixes within ``radius`` (m) of ``centre``, exactly."""
        found = self._tree.query_ball_point(
            (float(centre[0]), float(centre[1])), radius * (1 + _SLACK) + 1e-12
        )
        rows = self.usable[np.sort(np.asarray(found, dtype=np.intp))]
        close = np.hypot(self.east[rows] - centre[0], self.north[rows] - centre[1]) <= radius
        return rows[close]

    def window(self, centres, radius):
        """Rows (sorted) of the usable fixes within ``radius`` (m) of any of ``centres``.

        The same rows as ``np.hypot(east - e0, north - n0) <= radius`` for some centre.
        """
        parts = [self._rows_near(c, radius) for c in centres]
        if not parts:
            return np.zeros(0, np.intp)
        return np.unique(np.concatenate(parts)) if len(parts) > 1 else parts[0]

    def near(self, index, centre, reach):
        """Positions in ``index`` (sorted rows) of those within ``reach`` (m) of ``centre``.

        ``index`` must hold usable rows only, in increasing order (as :meth:`window` gives).
        """
        rows = self._rows_near(centre, reach)
        at = np.searchsorted(index, rows)
        inside = at < index.size
        at, rows = at[inside], rows[inside]
        return at[index[at] == rows]

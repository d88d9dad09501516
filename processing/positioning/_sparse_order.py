"""A sparse symmetric positive definite factorisation that scales on 2-D sites.

The terrain model's normal matrix (:mod:`processing.positioning._terrain_model`) couples
each spline coefficient with its neighbours on a grid (and each wander bin with the
coefficients its fixes touch). SuperLU's general orderings (COLAMD, minimum degree)
leave a fill that grows much faster than the grid on such problems; a nested dissection
ordering (George 1973: split the site in two by a thin separator, order the halves
first and the separator last, recursively) keeps the fill near n·log n and the work
near n^1.5. scipy has no nested dissection (nor a sparse Cholesky), so
:func:`nested_dissection` builds it from the unknowns' coordinates and the matrix's
graph, and :class:`SymmetricFactor` hands the reordered matrix to SuperLU in its
symmetric mode (diagonal pivots, no row interchanges), whose L·U is then L·D·Lᵀ.

That lets :meth:`SymmetricFactor.quadratic` compute the variances gᵀA⁻¹g of sparse
functionals g with one sparse forward substitution each (‖D^-½ L⁻¹ g‖²), touching only
the columns below g in the elimination tree, instead of a dense solve per functional.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.linalg import splu

__all__ = ["SymmetricFactor", "nested_dissection"]

#: Subdomains of at most this many unknowns are not split further.
_LEAF = 64


def nested_dissection(matrix, coordinates, leaf=_LEAF):
    """A fill-reducing order of a symmetric sparse matrix from its unknowns' positions.

    Each set of unknowns is cut at the median of its longer coordinate extent; the
    unknowns of the upper half that are coupled to the lower half form the separator,
    ordered after both halves. Deterministic (no random start).

    Parameters
    ----------
    matrix : scipy.sparse array, shape (n, n)
        Symmetric sparsity pattern (values are ignored).
    coordinates : numpy.ndarray, shape (n, 2)
        A position of each unknown (any unit): couplings must be local in it.
    leaf : int
        Largest set ordered as it comes.

    Returns
    -------
    numpy.ndarray of int, shape (n,)
        The order: ``matrix[order][:, order]`` factorises with little fill.

    Examples
    --------
    A 5-point Laplacian on a 40 × 40 grid: the order is a permutation.

    >>> import scipy.sparse as sp
    >>> line = sp.diags_array([-1.0, 2.0, -1.0], offsets=[-1, 0, 1], shape=(40, 40))
    >>> grid = sp.kronsum(line, line).tocsr()
    >>> xy = np.stack(np.divmod(np.arange(1600), 40), axis=1).astype(float)
    >>> order = nested_dissection(grid, xy)
    >>> bool(np.array_equal(np.sort(order), np.arange(1600)))
    True
    """
    graph = sp.csr_array(matrix)
    n = graph.shape[0]
    side = np.zeros(n, np.int8)  # 1 marks the lower half of the set being split
    pieces = []

    def split(nodes):
        if nodes.size <= leaf:
            pieces.append(nodes)
            return
        p = coordinates[nodes]
        axis = int(np.argmax(p.max(axis=0) - p.min(axis=0)))
        lower = p[:, axis] < np.median(p[:, axis])
        if lower.all() or not lower.any():
            pieces.append(nodes)
            return
        low, high = nodes[lower], nodes[~lower]
        side[low] = 1
        rows = graph[high]
        touches = np.maximum.reduceat(side[rows.indices], rows.indptr[:-1]) > 0
        # reduceat of an empty row returns the next row's first value: empty rows touch nothing
        touches &= np.diff(rows.indptr) > 0
        side[low] = 0
        split(low)
        split(high[~touches])
        pieces.append(high[touches])

    split(np.arange(n))
    return np.concatenate(pieces)


@njit(cache=True)
def _forward_quadratic(indptr, indices, data, pivots, starts, rows, values, n):
    """gᵀ(L·D·Lᵀ)⁻¹g per functional g: a sparse forward substitution with unit-lower L."""
    out = np.zeros(starts.size - 1)
    y = np.zeros(n)
    for r in range(starts.size - 1):
        first = n
        for p in range(starts[r], starts[r + 1]):
            y[rows[p]] += values[p]
            first = min(first, rows[p])
        total = 0.0
        for j in range(first, n):
            yj = y[j]
            if yj != 0.0:
                total += yj * yj / pivots[j]
                for p in range(indptr[j], indptr[j + 1]):
                    i = indices[p]
                    if i > j:
                        y[i] -= data[p] * yj
                y[j] = 0.0
        out[r] = total
    return out


class SymmetricFactor:
    """A symmetric positive definite sparse matrix factorised in nested dissection order.

    Parameters
    ----------
    matrix : scipy.sparse array, shape (n, n)
        Symmetric positive definite.
    coordinates : numpy.ndarray, shape (n, 2)
        A position of each unknown, for :func:`nested_dissection`.
    order : numpy.ndarray of int, optional
        An elimination order to use instead (that of a matrix over the same unknowns).

    Attributes
    ----------
    order : numpy.ndarray of int
        The elimination order.
    fill : int
        Stored entries of the factors L and U (the cost of a solve).
    """

    def __init__(self, matrix, coordinates, order=None):
        self.order = nested_dissection(matrix, coordinates) if order is None else order
        permuted = sp.csc_matrix(sp.csr_array(matrix)[self.order][:, self.order])
        self.lu = splu(
            permuted,
            permc_spec="NATURAL",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        self.fill = int(self.lu.nnz)
        self.shape = matrix.shape

    def solve(self, rhs):
        """A⁻¹·rhs (rhs of shape (n,) or (n, k))."""
        out = np.empty_like(rhs, dtype=float)
        out[self.order] = self.lu.solve(np.ascontiguousarray(rhs[self.order], dtype=float))
        return out

    def quadratic(self, rows):
        """gᵀA⁻¹g for each sparse row g of ``rows`` (shape (m, n)): variances, shape (m,)."""
        rows = sp.csr_array(rows)
        lu = self.lu
        if not np.array_equal(lu.perm_r, lu.perm_c):
            # SuperLU pivoted off the diagonal (not expected for a definite matrix)
            dense = rows.toarray().T
            return np.einsum("pm,pm->m", dense, self.solve(dense))
        # position of each original unknown in the factor: order, then SuperLU's own
        where = np.empty(self.shape[0], np.int64)
        where[self.order] = lu.perm_r
        lower = lu.L.tocsc()
        pivots = lu.U.diagonal()
        return _forward_quadratic(
            lower.indptr.astype(np.int64),
            lower.indices.astype(np.int64),
            lower.data,
            pivots,
            rows.indptr.astype(np.int64),
            where[rows.indices],
            rows.data.astype(float),
            self.shape[0],
        )

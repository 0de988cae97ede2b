"""From an A* cell path to a few waypoints by line-of-sight pruning.

Visibility between two cells: every cell touched by the segment joining their centres is
traversable. "Touched" is the supercover of the segment (Dedu's integer supercover line):
every cell whose interior the segment crosses, plus both side cells where it passes
exactly through a cell corner -- so a pruned segment never even grazes a blocked cell.
"""

from __future__ import annotations

import numba
import numpy as np

from usvswarm.errors import PlanningError

__all__ = ["prune_waypoints", "segment_visible", "supercover_cells"]


@numba.njit(cache=True)
def _visit(mask, out, n, r, c, check):
    if check:
        if not mask[r, c]:
            return -1
        return n
    out[n, 0] = r
    out[n, 1] = c
    return n + 1


@numba.njit(cache=True)
def _visit_ab(mask, out, n, a, b, swap, check):
    """:func:`_visit` of the cell at major coordinate ``a``, minor ``b`` (``swap``: a = row)."""
    if swap:
        return _visit(mask, out, n, a, b, check)
    return _visit(mask, out, n, b, a, check)


@numba.njit(cache=True)
def _walk(mask, r0, c0, r1, c1, out, check):
    """Supercover of the segment between cell centres (r0, c0) and (r1, c1).

    ``check``: return -1 at the first non-traversable cell, else 0. Otherwise write the
    cells into ``out`` (rows ``[r, c]``, start to end) and return their number.
    """
    dc, dr = c1 - c0, r1 - r0
    swap = abs(dc) < abs(dr)  # step along the axis that changes most (columns on a tie)
    if swap:
        a, b, da, db = r0, c0, dr, dc
    else:
        a, b, da, db = c0, r0, dc, dr
    sa = 1 if da >= 0 else -1
    sb = 1 if db >= 0 else -1
    da, db = abs(da), abs(db)
    dda, ddb = 2 * da, 2 * db
    n = _visit(mask, out, 0, r0, c0, check)
    if n < 0:
        return -1
    err = da
    prev = da
    for _ in range(da):
        a += sa
        err += ddb
        if err > dda:
            b += sb
            err -= dda
            if err + prev < dda:  # the cell before the minor step
                n = _visit_ab(mask, out, n, a, b - sb, swap, check)
            elif err + prev > dda:  # the cell before the major step
                n = _visit_ab(mask, out, n, a - sa, b, swap, check)
            else:  # exactly through a corner: both side cells
                n = _visit_ab(mask, out, n, a, b - sb, swap, check)
                if n < 0:
                    return -1
                n = _visit_ab(mask, out, n, a - sa, b, swap, check)
            if n < 0:
                return -1
        n = _visit_ab(mask, out, n, a, b, swap, check)
        if n < 0:
            return -1
        prev = err
    return n


@numba.njit(cache=True)
def _visible(mask, a0, a1, b0, b1):
    dummy = np.empty((0, 2), dtype=np.int64)
    return _walk(mask, a0, a1, b0, b1, dummy, True) >= 0


@numba.njit(cache=True)
def _prune_kernel(cells, mask):
    k = cells.shape[0]
    keep = np.empty(k, dtype=np.int64)
    keep[0] = 0
    m = 1
    i = 0
    while i < k - 1:
        j = k - 1
        while j > i + 1:
            if _visible(mask, cells[i, 0], cells[i, 1], cells[j, 0], cells[j, 1]):
                break
            j -= 1
        keep[m] = j
        m += 1
        i = j
    return keep[:m]


@numba.njit(cache=True)
def _uncut_corners(cells, mask):
    """Insert the traversable side cell of every diagonal move that cuts a blocked cell's
    corner (exactly one side cell blocked), so each step of the path is visible."""
    k = cells.shape[0]
    out = np.empty((2 * k - 1, 2), dtype=np.int64)
    n = 0
    for i in range(k - 1):
        out[n] = cells[i]
        n += 1
        r0, c0 = cells[i, 0], cells[i, 1]
        r1, c1 = cells[i + 1, 0], cells[i + 1, 1]
        if r0 != r1 and c0 != c1:
            a = mask[r0, c1]
            b = mask[r1, c0]
            if a and not b:
                out[n, 0] = r0
                out[n, 1] = c1
                n += 1
            elif b and not a:
                out[n, 0] = r1
                out[n, 1] = c0
                n += 1
    out[n] = cells[k - 1]
    return out[: n + 1]


def supercover_cells(r0: int, c0: int, r1: int, c1: int) -> np.ndarray:
    """(n, 2) int64 ``[row, col]`` cells touched by the segment between two cell centres."""
    n_max = 3 * max(abs(int(r1) - int(r0)), abs(int(c1) - int(c0))) + 1
    out = np.empty((n_max, 2), dtype=np.int64)
    dummy = np.zeros((1, 1), dtype=np.bool_)
    n = _walk(dummy, int(r0), int(c0), int(r1), int(c1), out, False)
    return out[:n].copy()


def segment_visible(traversable, a_rc, b_rc) -> bool:
    """True if every cell touched by the segment between cell centres a and b is traversable.

    Cells outside the mask count as blocked.
    """
    mask = np.asarray(traversable, dtype=bool)
    cells = supercover_cells(a_rc[0], a_rc[1], b_rc[0], b_rc[1])
    inside = (
        (cells[:, 0] >= 0)
        & (cells[:, 0] < mask.shape[0])
        & (cells[:, 1] >= 0)
        & (cells[:, 1] < mask.shape[1])
    )
    return bool(inside.all() and mask[cells[:, 0], cells[:, 1]].all())


def prune_waypoints(cells, traversable) -> np.ndarray:
    """Line-of-sight pruning of a cell path: (K, 2) ``[row, col]`` -> (M, 2) waypoints.

    1. Corner cuts: a diagonal move may pass a blocked cell's corner (the A* move model
       only needs its end cells); such a segment touches the blocked cell, so the free side
       cell of that diagonal is inserted into the path (an optimal path turning round an
       inner corner would otherwise leave two waypoints one cell apart).
    2. Greedy: from the current waypoint keep the farthest later cell of that path that is
       visible (:func:`segment_visible`), then continue from it. If none is visible (a
       diagonal squeeze between two blocked cells) the next cell is kept.

    Start and goal are always kept; every waypoint is a traversable cell of the path or a
    side cell of one of its moves, and every segment is visible except single-move
    squeezes. An L-shaped corridor gives 3 waypoints, a straight open path 2.

    >>> import numpy as np
    >>> cells = np.array([[0, 0], [0, 1], [0, 2], [1, 2], [2, 2]])
    >>> mask = np.zeros((3, 3), bool); mask[0, :] = True; mask[:, 2] = True
    >>> prune_waypoints(cells, mask).tolist()
    [[0, 0], [0, 2], [2, 2]]
    """
    c = np.asarray(cells)
    if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 1:
        raise PlanningError(f"cells must be a (K, 2) array of [row, col], got shape {c.shape}")
    if not np.issubdtype(c.dtype, np.integer):
        raise PlanningError(f"cells must be integer [row, col], got dtype {c.dtype}")
    mask = np.ascontiguousarray(np.asarray(traversable, dtype=bool))
    if mask.ndim != 2:
        raise PlanningError(f"traversable must be a 2-D mask, got shape {mask.shape}")
    c = np.ascontiguousarray(c, dtype=np.int64)
    bad = (c[:, 0] < 0) | (c[:, 0] >= mask.shape[0]) | (c[:, 1] < 0) | (c[:, 1] >= mask.shape[1])
    if bad.any():
        i = int(np.argmax(bad))
        raise PlanningError(
            f"cell {i} (row {c[i, 0]}, col {c[i, 1]}) is off the mask of shape {mask.shape}"
        )
    if c.shape[0] == 1:
        return c.copy()
    path = _uncut_corners(c, mask)
    return path[_prune_kernel(path, mask)].copy()

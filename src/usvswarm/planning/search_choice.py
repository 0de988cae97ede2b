"""Which exact length search to run on a mask: jump-point search or the bucket A*.

Both return the octile optimum (the same cost); they differ in speed by up to 10x either
way, and the map says which wins:

* **Long obstacles** (coastlines, islands, walls of rooms) make the octile heuristic poor:
  a plain A* floods every cell in the detour's shadow, while jump-point search
  (:mod:`~usvswarm.planning.jps`) crosses open areas in a few jumps.
* **Open water, scattered small obstacles and dense clutter** (a mooring field,
  salt-and-pepper noise) keep the heuristic nearly exact or make every jump short: the
  bucket A* (:mod:`~usvswarm.planning.octile_astar`) expands few cells at O(1) each, while
  jump-point search scans each open run to its end from every jump point.

On maps with long obstacles the front end still starts with the bucket A*, within a budget
of two expansions per cell of the query's octile distance (:func:`bucket_budget`): a query
that does not meet the obstacles is done before jump-point search would have scanned the
open water. Out of budget, jump-point search runs, within a budget of jump points
(:func:`jps_budget`); if small obstacles besides the long ones (a mooring field off a
coast) make it stop everywhere, the bucket A* finishes the query without limit. Each
phase starts from scratch and is exact, so the answer is the optimum whichever finishes.

The statistic is the share of blocked cells that lie in straight blocked runs of at least
:data:`LONG_RUN_CELLS` cells, measured along up to 64 evenly spaced rows and 64 columns (8 blocks of 8)
(O(64 (H + W)) reads of the padded grid, tens of microseconds: no cache needed). Measured on
the families of ``benchmarks/bench_planner.py`` it is 0.0 for open water, rocks and noise,
about 0.4 for a maze of rooms with 2-cell walls and above 0.9 for coasts and islands.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["LengthSearch", "MaskStats", "bucket_budget", "jps_budget", "mask_stats", "padded_stats"]

#: A blocked run at least this long (cells) counts as a long obstacle.
LONG_RUN_CELLS = 16
#: Jump-point search when at least this share of the blocked cells is in long runs.
LONG_RUN_SHARE_JPS = 0.25
#: Expansions per cell of octile distance, and a base, of :func:`bucket_budget`.
BUDGET_PER_CELL = 2
BUDGET_BASE = 256
#: Jump points per cell of octile distance, and a base, of :func:`jps_budget`.
JPS_BUDGET_PER_CELL = 1
JPS_BUDGET_BASE = 256
_SAMPLES = 64


class LengthSearch(enum.IntEnum):
    """How the length cost is searched (every way gives the same optimum)."""

    JPS = 0  #: jump-point search (:mod:`usvswarm.planning.jps`)
    OCTILE_ASTAR = 1  #: bucket-queue A* (:mod:`usvswarm.planning.octile_astar`)
    #: bucket A* within :func:`bucket_budget` expansions, then jump-point search within
    #: :func:`jps_budget`, then the bucket A* without limit
    OCTILE_THEN_JPS = 2


@dataclass(frozen=True)
class MaskStats:
    """Clutter of a traversable mask, from sampled rows and columns.

    Attributes:
        blocked_fraction: share of the sampled cells that are not traversable.
        long_run_share: share of the sampled blocked cells in straight blocked runs of at
            least :data:`LONG_RUN_CELLS` cells (0 if nothing is blocked).
    """

    blocked_fraction: float
    long_run_share: float

    @property
    def search(self) -> LengthSearch:
        """The length search for this mask (see the module docstring)."""
        if self.blocked_fraction > 0.0 and self.long_run_share >= LONG_RUN_SHARE_JPS:
            return LengthSearch.OCTILE_THEN_JPS
        return LengthSearch.OCTILE_ASTAR


def bucket_budget(octile_cells: float) -> int:
    """Expansions the bucket A* may spend before jump-point search takes over, for a query
    whose octile distance is ``octile_cells``: :data:`BUDGET_PER_CELL` per cell plus
    :data:`BUDGET_BASE`. A query that misses the obstacles needs about one expansion per
    cell (the heuristic is exact along its path) and is done before jump-point search would
    have scanned the open water; one that needs more meets a detour, where jump points win
    (the budget spent is then a small fraction of a flooding A*'s work).
    """
    return int(BUDGET_PER_CELL * octile_cells) + BUDGET_BASE


def jps_budget(octile_cells: float) -> int:
    """Jump points the jump-point search may expand (after the bucket A* spent its budget)
    before the bucket A* takes over without limit: :data:`JPS_BUDGET_PER_CELL` per cell of
    octile distance plus :data:`JPS_BUDGET_BASE`. Around long obstacles it needs far fewer
    jump points than cells of distance; among many small ones (a mooring field off a
    coast) each scan stops at every obstacle, jump points outnumber the cells and every
    expansion scans long runs of water: then the bucket A* is faster."""
    return int(JPS_BUDGET_PER_CELL * octile_cells) + JPS_BUDGET_BASE


@numba.njit(cache=True)
def _sampled_runs(free, wp, rows, cols, h, long_len):
    """(blocked cells, blocked cells in runs >= long_len) along the padded rows ``rows`` and
    padded columns ``cols`` of the padded flat grid ``free`` (interior cells only).

    Branch-free per cell (noise would defeat branch prediction); a run ends at a free cell,
    and each scan line ends at the blocked border, which is not counted."""
    n = 0
    n_long = 0
    for r in rows:
        run = 0
        for i in range(r * wp + 1, r * wp + wp - 1):
            b = 1 - np.int64(free[i])
            end = (1 - b) * run
            n_long += end * (end >= long_len)
            n += b
            run = (run + 1) * b
        n_long += run * (run >= long_len)
    runs = np.zeros(cols.size, dtype=np.int64)  # columns scanned row by row (cache order)
    for r in range(1, h + 1):
        row = r * wp
        for j in range(cols.size):
            b = 1 - np.int64(free[row + cols[j]])
            end = (1 - b) * runs[j]
            n_long += end * (end >= long_len)
            n += b
            runs[j] = (runs[j] + 1) * b
    for j in range(cols.size):
        n_long += runs[j] * (runs[j] >= long_len)
    return n, n_long


def sampled_columns(w: int) -> np.ndarray:
    """The (unpadded) columns :func:`padded_stats` scans: 8 evenly spaced blocks of 8
    adjacent columns (few cache lines per row), or every column of a narrow mask."""
    if w <= _SAMPLES:
        return np.arange(w, dtype=np.int64)
    starts = np.linspace(0, w - 8, _SAMPLES // 8).astype(np.int64)
    return np.unique((starts[:, None] + np.arange(8)[None, :]).ravel())


def padded_stats(free: np.ndarray, h: int, w: int) -> MaskStats:
    """:class:`MaskStats` of a (H, W) mask given as its padded flat grid (see
    :func:`usvswarm.planning.flatgrid.pad_flat`), from up to 64 evenly spaced rows and the
    columns of :func:`sampled_columns`."""
    rows = np.unique(np.linspace(0, h - 1, min(h, _SAMPLES)).astype(np.int64)) + 1
    cols = sampled_columns(w) + 1
    n, n_long = _sampled_runs(free, w + 2, rows, cols, h, LONG_RUN_CELLS)
    cells = rows.size * w + cols.size * h
    return MaskStats(n / cells, n_long / n if n else 0.0)


def mask_stats(mask: np.ndarray) -> MaskStats:
    """:class:`MaskStats` of a (H, W) bool traversable mask (up to 64 rows and 64 columns)."""
    from usvswarm.planning.flatgrid import pad_flat

    m = np.asarray(mask, dtype=bool)
    return padded_stats(pad_flat(m), m.shape[0], m.shape[1])


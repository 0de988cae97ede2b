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

The statistic is the share of blocked cells that lie in straight blocked runs of at least
:data:`LONG_RUN_CELLS` cells, measured along up to 64 evenly spaced rows and 64 columns
(O(64 (H + W)) work, so it costs nothing next to a query and needs no cache). Measured on
the families of ``benchmarks/bench_planner.py`` it is 0.0 for open water, rocks and noise,
about 0.4 for a maze of rooms with 2-cell walls and above 0.9 for coasts and islands.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

__all__ = ["LengthSearch", "MaskStats", "bucket_budget", "mask_stats"]

#: A blocked run at least this long (cells) counts as a long obstacle.
LONG_RUN_CELLS = 16
#: Jump-point search when at least this share of the blocked cells is in long runs.
LONG_RUN_SHARE_JPS = 0.25
#: Expansions per cell of octile distance, and a base, of :func:`bucket_budget`.
BUDGET_PER_CELL = 16
BUDGET_BASE = 1024
_SAMPLES = 64


class LengthSearch(enum.IntEnum):
    """How the length cost is searched (every way gives the same optimum)."""

    JPS = 0  #: jump-point search (:mod:`usvswarm.planning.jps`)
    OCTILE_ASTAR = 1  #: bucket-queue A* (:mod:`usvswarm.planning.octile_astar`)
    #: bucket A* with a budget of :func:`bucket_budget` expansions, then jump-point search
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
    :data:`BUDGET_BASE`. A query that needs more floods a detour, where jump points win;
    one that needs fewer is done before jump-point search would have crossed its map."""
    return int(BUDGET_PER_CELL * octile_cells) + BUDGET_BASE


def _runs(blocked: np.ndarray) -> tuple[int, int]:
    """(blocked cells, blocked cells in runs >= LONG_RUN_CELLS) along the rows of a 2-D
    bool array."""
    h, w = blocked.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = blocked
    d = np.diff(padded.ravel())
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    lengths = ends - starts
    return int(lengths.sum()), int(lengths[lengths >= LONG_RUN_CELLS].sum())


def mask_stats(mask: np.ndarray) -> MaskStats:
    """:class:`MaskStats` of a (H, W) bool traversable mask (up to 64 rows and 64 columns)."""
    h, w = mask.shape
    rows = np.unique(np.linspace(0, h - 1, min(h, _SAMPLES)).astype(np.int64))
    cols = np.unique(np.linspace(0, w - 1, min(w, _SAMPLES)).astype(np.int64))
    n_r, long_r = _runs(~mask[rows, :])
    n_c, long_c = _runs(~mask[:, cols].T)
    n = n_r + n_c
    cells = rows.size * w + cols.size * h
    return MaskStats(n / cells, (long_r + long_c) / n if n else 0.0)


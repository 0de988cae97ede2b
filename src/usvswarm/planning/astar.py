"""Constrained A* on the safety-eroded grid (issue #2): the front end.

Graph (see :mod:`usvswarm.planning.cost`): traversable cells, 8-connected, a diagonal move
needs only its two end cells traversable. The cost of a path is

* its length in metres (``cost_unit="m"``) without current -- the exact octile optimum,
  found by jump-point search (:mod:`~usvswarm.planning.jps`) or a plain A* with exact ties
  (:mod:`~usvswarm.planning.octile_astar`), whichever the map's clutter and the query make
  faster (:mod:`~usvswarm.planning.search_choice`); both return the full cell path;
* its travel time in seconds (``cost_unit="s"``) with a current -- A* with the per-move cost
  ``length / Vg`` of the current triangle (:mod:`~usvswarm.planning.time_cost`); a gridded
  current uses the mean of each move's two end cells.

This module validates the arguments, picks the search, runs it on the padded flat grid
with reused buffers (:mod:`~usvswarm.planning.flatgrid`) and wraps the result.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from usvswarm.errors import BlockedEndpointError, NoPathError, PlanningError
from usvswarm.params.planning import SAFETY_M_DEFAULT
from usvswarm.planning.cost import (
    check_current,
    check_speed,
    traversable_mask,
)
from usvswarm.planning.flatgrid import WS_LOCK, pad_flat, trace, workspace
from usvswarm.planning.jps import jps_kernel
from usvswarm.planning.octile_astar import octile_astar_kernel
from usvswarm.planning.search_choice import (
    LengthSearch,
    MaskStats,
    bucket_budget,
    jps_budget,
    padded_stats,
)
from usvswarm.planning.time_cost import TimeHeuristic, free_space_vertices, time_cost_search

__all__ = [
    "AStarResult",
    "CostModel",
    "CostUnit",
    "LengthSearch",
    "astar",
    "nearest_admissible_xy",
    "plan_route",
]

SQRT2 = math.sqrt(2.0)


# names of the pre-split module kept importable (tests of private names)
_free_space_vertices = free_space_vertices
_pad_flat = pad_flat


class CostModel(enum.IntEnum):
    """How a query is costed (chosen from the arguments of :func:`astar`)."""

    LENGTH = 0  #: length; jump-point search or octile A* (seconds in still water)
    UNIFORM_CURRENT = 1  #: seconds; A* with 8 per-move costs and the LP-dual heuristic
    GRIDDED_CURRENT = 2  #: seconds; A* with the mean current of each move's end cells


class CostUnit(enum.StrEnum):
    """Unit of :attr:`AStarResult.cost`; its value is the string written to ``plan.json``."""

    METRES = "m"  #: path length, no current
    SECONDS = "s"  #: travel time, with a current (also a zero one)


@dataclass(frozen=True)
class AStarResult:
    """Result of one A* query.

    Attributes:
        cells: (K, 2) int64 ``[row, col]`` from start to goal (8-neighbours in sequence).
        cost: path length (m) or travel time (s), see ``cost_unit``.
        cost_unit: :class:`CostUnit` (a ``str`` enum: equal to ``"m"`` or ``"s"``).
        expanded: nodes expanded (jump points for jump-point search; the sum of both searches
            when the bucket A* spent its budget and handed over).
    """

    cells: np.ndarray
    cost: float
    cost_unit: CostUnit
    expanded: int

    def __post_init__(self):
        try:
            object.__setattr__(self, "cost_unit", CostUnit(self.cost_unit))
        except ValueError:
            raise PlanningError(
                f"cost_unit must be one of {[u.value for u in CostUnit]}, got {self.cost_unit!r}"
            ) from None

    def length_m(self, resolution_m: float) -> float:
        """Geometric length (m) of the cell path."""
        d = np.abs(np.diff(self.cells, axis=0))
        diag = int(np.count_nonzero(d.sum(axis=1) == 2))
        return float(resolution_m) * ((len(d) - diag) + SQRT2 * diag)


# ---------------------------------------------------------------------------------------
# argument checks
# ---------------------------------------------------------------------------------------
def _as_mask(traversable) -> np.ndarray:
    t = np.asarray(traversable)
    if t.ndim != 2 or t.shape[0] < 1 or t.shape[1] < 1:
        raise PlanningError(f"traversable must be a non-empty 2-D mask, got shape {t.shape}")
    return t.astype(bool, copy=False)


def _as_cell(rc, name: str, shape, mask) -> tuple[int, int]:
    try:
        vals = [float(v) for v in rc]
        if len(vals) != 2 or any(v != int(v) for v in vals):
            raise ValueError
        r, c = (int(v) for v in vals)
    except (TypeError, ValueError, OverflowError):
        raise PlanningError(f"{name} must be a (row, col) pair of integers, got {rc!r}") from None
    if not (0 <= r < shape[0] and 0 <= c < shape[1]):
        raise BlockedEndpointError(
            f"{name} cell (row {r}, col {c}) is off the map of shape {shape[0]}x{shape[1]}"
        )
    if not mask[r, c]:
        raise BlockedEndpointError(f"{name} cell (row {r}, col {c}) is not traversable")
    return r, c


def _field_arrays(current_field, shape):
    """(u, v) (H, W) east/north m/s from a (2, H, W) array, a (u, v) pair or an object with
    ``u`` and ``v`` attributes (e.g. ``environment.currents.GridCurrent``)."""
    if hasattr(current_field, "u") and hasattr(current_field, "v"):
        u, v = current_field.u, current_field.v
    else:
        u, v = current_field[0], current_field[1]
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    if u.shape != tuple(shape) or v.shape != tuple(shape):
        raise PlanningError(
            f"current field components must have the map's shape {tuple(shape)}, "
            f"got {u.shape} and {v.shape}"
        )
    return u, v


@dataclass(frozen=True)
class _Query:
    """A validated cost model: what the kernels need besides the grid and the endpoints."""

    model: CostModel
    unit: CostUnit
    time_scale: float = 1.0  # s per m for a zero current (length search, time cost)
    speed: float = 0.0
    current: np.ndarray | None = None
    u_e: np.ndarray | None = None
    v_n: np.ndarray | None = None
    mask_speed_max: float = 0.0


def _cost_query(mask, current_en, speed_mps, current_field) -> _Query:
    """Validate the current arguments and choose the :class:`CostModel`."""
    if current_field is not None:
        if current_en is not None:
            raise PlanningError("give either a uniform current_en or a current_field, not both")
        v = check_speed(speed_mps)
        u_e, v_n = _field_arrays(current_field, mask.shape)
        u_e = np.where(mask, u_e, 0.0)
        v_n = np.where(mask, v_n, 0.0)
        if not (np.all(np.isfinite(u_e)) and np.all(np.isfinite(v_n))):
            raise PlanningError("current field has non-finite values on traversable cells")
        speed_c = np.hypot(u_e, v_n)[mask]
        if speed_c.size and np.all(speed_c >= v):
            raise PlanningError(
                f"current speed ({speed_c.min():.3g}-{speed_c.max():.3g} m/s) >= USV speed "
                f"{v:.3g} m/s on every traversable cell: no course can be held"
            )
        return _Query(CostModel.GRIDDED_CURRENT, CostUnit.SECONDS, speed=v, u_e=u_e, v_n=v_n,
                      mask_speed_max=float(speed_c.max(initial=0.0)))
    if current_en is not None:
        c = check_current(current_en)
        v = check_speed(speed_mps)
        cmag = float(np.hypot(c[0], c[1]))
        if cmag >= v:
            raise PlanningError(
                f"current speed {cmag:.3g} m/s (east {c[0]:.3g}, north {c[1]:.3g}) >= USV speed "
                f"{v:.3g} m/s: the USV cannot hold a course against it"
            )
        if cmag == 0.0:  # still water: the length optimum, in seconds
            return _Query(CostModel.LENGTH, CostUnit.SECONDS, time_scale=1.0 / v)
        return _Query(CostModel.UNIFORM_CURRENT, CostUnit.SECONDS, speed=v, current=c)
    return _Query(CostModel.LENGTH, CostUnit.METRES)


# ---------------------------------------------------------------------------------------
# the search
# ---------------------------------------------------------------------------------------
def astar(
    traversable,
    start_rc,
    goal_rc,
    resolution_m: float,
    current_en=None,
    speed_mps=None,
    current_field=None,
) -> AStarResult:
    """Optimal 8-connected path between two traversable cells.

    Args:
        traversable: (H, W) bool mask (see :func:`usvswarm.planning.cost.traversable_mask`).
        start_rc, goal_rc: ``(row, col)`` cells.
        resolution_m: cell size (m).
        current_en: uniform current ``(east, north)`` m/s; the cost becomes travel time.
        speed_mps: USV speed through water (m/s), required with a current.
        current_field: gridded current, (2, H, W) ``[u_east, v_north]`` m/s (or an object
            with ``u``/``v``); a move uses the mean current of its two end cells.

    Without current the cost is the length (m), else the travel time (s). Raises
    :class:`BlockedEndpointError` for an endpoint off the map or not traversable,
    :class:`NoPathError` if none exists and :class:`PlanningError` for bad values.

    >>> import numpy as np
    >>> r = astar(np.ones((3, 4), bool), (2, 0), (0, 3), resolution_m=2.0)
    >>> r.cells.tolist(), round(r.cost, 4), str(r.cost_unit)
    ([[2, 0], [2, 1], [1, 2], [0, 3]], 7.6569, 'm')
    """
    return _astar(traversable, start_rc, goal_rc, resolution_m, current_en, speed_mps,
                  current_field)


def _astar(traversable, start_rc, goal_rc, resolution_m, current_en=None, speed_mps=None,
           current_field=None, *, search: LengthSearch | None = None,
           heuristic: TimeHeuristic = TimeHeuristic.LP_DUAL) -> AStarResult:
    """:func:`astar` with the length search forced (``search``) or another time-cost
    heuristic (``TimeHeuristic.NONE`` is Dijkstra), for tests and benchmarks."""
    mask = _as_mask(traversable)
    res = float(resolution_m)
    if not math.isfinite(res) or res <= 0:
        raise PlanningError(f"resolution must be a positive number of metres, got {resolution_m!r}")
    s = _as_cell(start_rc, "start", mask.shape, mask)
    t = _as_cell(goal_rc, "goal", mask.shape, mask)
    return _astar_padded(pad_flat(mask), mask, s, t, res, current_en, speed_mps, current_field,
                         search=search, heuristic=heuristic)


def _astar_padded(free, mask, s, t, res, current_en, speed_mps, current_field, *,
                  search: LengthSearch | None = None, stats: MaskStats | None = None,
                  heuristic: TimeHeuristic = TimeHeuristic.LP_DUAL) -> AStarResult:
    h, w = mask.shape
    wp = w + 2
    start = (s[0] + 1) * wp + s[1] + 1
    goal = (t[0] + 1) * wp + t[1] + 1
    q = _cost_query(mask, current_en, speed_mps, current_field)
    if s == t:
        return AStarResult(np.array([s], dtype=np.int64), 0.0, q.unit, 0)
    if q.model == CostModel.LENGTH and search is None:
        search = (stats if stats is not None else padded_stats(free, h, w)).search

    with WS_LOCK:
        ws = workspace(free.shape[0])
        base = ws.next_base()
        if q.model == CostModel.LENGTH:
            found, gcost, expanded = _length_search(free, wp, start, goal, s, t, search, ws,
                                                    base)
        else:
            found, gcost, expanded, ws.heap = time_cost_search(
                free, wp, start, goal, res, q.speed, ws, base, heuristic,
                current_en=q.current, u_e=q.u_e, v_n=q.v_n, field_speed_max=q.mask_speed_max,
            )
        if not found:
            raise NoPathError(
                f"no admissible path from cell (row {s[0]}, col {s[1]}) to cell "
                f"(row {t[0]}, col {t[1]}) ({expanded} cells reachable)"
            )
        cells = trace(ws.parent, start, goal, wp)

    if q.model == CostModel.LENGTH:
        d = np.abs(np.diff(cells, axis=0)).sum(axis=1)
        n_diag = int(np.count_nonzero(d == 2))
        cost = res * ((len(d) - n_diag) + SQRT2 * n_diag) * q.time_scale
    else:
        cost = float(gcost)
    return AStarResult(cells, float(cost), q.unit, int(expanded))


def _length_search(free, wp, start, goal, s, t, search: LengthSearch, ws, base):
    """Run the length search ``search`` on a held workspace: (found, g cells, expanded).

    ``OCTILE_THEN_JPS``: the bucket A* within :func:`bucket_budget` expansions, then
    jump-point search within :func:`jps_budget`, then the bucket A* to the end (each phase
    from scratch; ``expanded`` sums them)."""
    g64 = ws.g.view(np.int64)
    if search == LengthSearch.OCTILE_ASTAR:
        status, gcost, expanded, ws.pool = octile_astar_kernel(
            free, wp, start, goal, g64, ws.parent, ws.stamp, base, ws.pool, -1)
        return status == 1, gcost, expanded
    if search == LengthSearch.JPS:
        status, gcost, expanded, ws.heap = jps_kernel(
            free, wp, start, goal, ws.g, ws.parent, ws.stamp, base, ws.heap, -1)
        return status == 1, gcost, expanded
    dr, dc = abs(s[0] - t[0]), abs(s[1] - t[1])
    d = max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)
    status, gcost, spent, ws.pool = octile_astar_kernel(
        free, wp, start, goal, g64, ws.parent, ws.stamp, base, ws.pool, bucket_budget(d))
    if status < 0:
        status, gcost, expanded, ws.heap = jps_kernel(
            free, wp, start, goal, ws.g, ws.parent, ws.stamp, ws.next_base(), ws.heap,
            jps_budget(d))
        spent += expanded
    if status < 0:
        status, gcost, expanded, ws.pool = octile_astar_kernel(
            free, wp, start, goal, g64, ws.parent, ws.stamp, ws.next_base(), ws.pool, -1)
        spent += expanded
    return status == 1, gcost, spent


# ---------------------------------------------------------------------------------------
# map-level front with endpoint diagnostics
# ---------------------------------------------------------------------------------------
def nearest_admissible_xy(grid, traversable, x: float, y: float) -> tuple[float, float]:
    """Centre (x, y) m of the traversable cell nearest to the cell of point (x, y).

    Points off the map are first clamped to the nearest map cell. Uses the indices of
    ``scipy.ndimage.distance_transform_edt(~traversable)``.
    """
    from scipy import ndimage

    mask = _as_mask(traversable)
    if not mask.any():
        raise NoPathError("no admissible (traversable) cell on the map")
    # clamped in metres first: a point at 1e300 m has no integer cell
    x = min(max(float(x), 0.0), grid.width * grid.resolution_m)
    y = min(max(float(y), 0.0), grid.height * grid.resolution_m)
    r, c = grid.xy_to_cell(x, y)
    r = min(max(r, 0), mask.shape[0] - 1)
    c = min(max(c, 0), mask.shape[1] - 1)
    if mask[r, c]:
        return grid.cell_center(r, c)
    _, idx = ndimage.distance_transform_edt(~mask, return_indices=True)
    return grid.cell_center(int(idx[0, r, c]), int(idx[1, r, c]))


def _check_endpoint(grid, mask, safety_m, name, xy) -> tuple[int, int]:
    try:
        x, y = (float(v) for v in xy)
    except (TypeError, ValueError):
        raise PlanningError(f"{name} must be an (x, y) pair in metres, got {xy!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise PlanningError(f"{name} must be finite (x, y) metres, got ({x!r}, {y!r})")
    if not bool(grid.contains_xy(x, y)):
        cell = ""
        if max(abs(x), abs(y)) < 1e15:  # (1e300 m has no integer cell)
            r, c = grid.xy_to_cell(x, y)
            cell = f"; cell row {r}, col {c}"
        where = f"{name} (x {_metres(x)} m, y {_metres(y)} m{cell})"
        xm, ym = grid.width * grid.resolution_m, grid.height * grid.resolution_m
        why = f"is off the map (0-{xm:.1f} m east, 0-{ym:.1f} m north)"
    else:
        r, c = grid.xy_to_cell(x, y)
        where = f"{name} (x {x:.1f} m, y {y:.1f} m; cell row {r}, col {c})"
        if grid.land[r, c]:
            why = "is on land"
        elif not mask[r, c]:
            why = f"is {grid.clearance_m[r, c]:.1f} m from land, safety {_metres(safety_m)} m"
        else:
            return r, c
    try:
        nx, ny = nearest_admissible_xy(grid, mask, x, y)
        hint = f"nearest admissible point (x {nx:.1f} m, y {ny:.1f} m)"
    except NoPathError:
        hint = f"no admissible cell on the map with safety {_metres(safety_m)} m"
    raise BlockedEndpointError(f"{where} {why}; {hint}")


def _metres(v: float) -> str:
    """A distance for a message: 0.1 m resolution, or 3 digits past 1e9 m (1e300 m would
    print 300 of them)."""
    return f"{v:.1f}" if abs(v) < 1e9 else f"{v:.3g}"


def plan_route(
    grid,
    start_xy,
    goal_xy,
    safety_m: float = SAFETY_M_DEFAULT,
    current_en=None,
    speed_mps=None,
    current_field=None,
) -> AStarResult:
    """Constrained A* between two points (map metres) of a ``GridMap``.

    Cells closer than ``safety_m`` to land are excluded (the paper's safety circle, 72 m =
    20 px at 3.6 m). Endpoints are the cells containing the points; a blocked endpoint
    raises :class:`BlockedEndpointError` saying which, where, why and the nearest
    admissible point. The mask (padded) is cached on the grid per safety distance.
    """
    safety = float(safety_m)
    key = ("usvswarm.planning.traversable", safety)
    cached = grid._cache.get(key)
    if cached is None:
        mask = traversable_mask(grid, safety)
        free = pad_flat(mask)
        cached = (mask, free, padded_stats(free, *mask.shape))
        grid._cache[key] = cached
    mask, free, stats = cached
    s = _check_endpoint(grid, mask, safety, "start", start_xy)
    t = _check_endpoint(grid, mask, safety, "goal", goal_xy)
    return _astar_padded(free, mask, s, t, grid.resolution_m, current_en, speed_mps, current_field,
                         stats=stats)

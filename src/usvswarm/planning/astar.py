"""Constrained A* on the safety-eroded grid (issue #2), with numba kernels.

Graph (see :mod:`usvswarm.planning.cost`): traversable cells, 8-connected, a diagonal move
needs only its two end cells traversable. The cost of a path is

* its length in metres (``cost_unit="m"``) without current -- solved by jump-point search
  (Harabor & Grastien 2011, corner cutting allowed) returning the exact octile optimum and
  the full cell path;
* its travel time in seconds (``cost_unit="s"``) with a current -- solved by A* with the
  per-move cost ``length / Vg`` of the current triangle. For a uniform current the heuristic
  is the exact free-space travel time (the LP dual over the 8 move costs, see
  :func:`_free_space_vertices`); with a gridded current a move uses the mean of its two end
  cells' current and the heuristic is ``distance / (V + max |c|)``.

Kernels work on a padded flat grid (a border of blocked cells, no bounds checks), one packed
binary heap of rows ``[f, g, node]`` (ties broken towards larger ``g``) and ``g``/parent/
stamp buffers reused between queries (a query-id stamp replaces clearing the buffers).
"""

from __future__ import annotations

import enum
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numba
import numpy as np

from usvswarm.errors import BlockedEndpointError, NoPathError, PlanningError
from usvswarm.planning.cost import (
    MOVES_RC,
    check_current,
    check_speed,
    move_costs,
    move_directions_en,
    move_lengths_m,
    traversable_mask,
)

__all__ = ["AStarResult", "CostModel", "astar", "plan_route", "nearest_admissible_xy"]

SQRT2 = math.sqrt(2.0)
_DROW = np.ascontiguousarray(MOVES_RC[:, 0])
_DCOL = np.ascontiguousarray(MOVES_RC[:, 1])


class CostModel(enum.IntEnum):
    """How a query is costed (chosen from the arguments of :func:`astar`)."""

    LENGTH = 0  #: metres; jump-point search
    UNIFORM_CURRENT = 1  #: seconds; A* with 8 per-move costs and the LP-dual heuristic
    GRIDDED_CURRENT = 2  #: seconds; A* with the mean current of each move's end cells


@dataclass(frozen=True)
class AStarResult:
    """Result of one A* query.

    Attributes:
        cells: (K, 2) int64 ``[row, col]`` from start to goal (8-neighbours in sequence).
        cost: path length (m) or travel time (s), see ``cost_unit``.
        cost_unit: ``"m"`` (no current) or ``"s"`` (with a current).
        expanded: number of nodes expanded (jump points for jump-point search).
    """

    cells: np.ndarray
    cost: float
    cost_unit: str
    expanded: int

    def length_m(self, resolution_m: float) -> float:
        """Geometric length (m) of the cell path."""
        d = np.abs(np.diff(self.cells, axis=0))
        diag = int(np.count_nonzero(d.sum(axis=1) == 2))
        return float(resolution_m) * ((len(d) - diag) + SQRT2 * diag)


# ---------------------------------------------------------------------------------------
# numba: binary heap of rows [f, g, node]; a row comes first if f is smaller, or f equal
# and g larger (prefers nodes closer to the goal).
# ---------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _heap_push(heap, n, f, g, node):
    i = n
    while i > 0:
        par = (i - 1) >> 1
        pf = heap[par, 0]
        if f > pf or (f == pf and g <= heap[par, 1]):
            break
        heap[i, 0] = pf
        heap[i, 1] = heap[par, 1]
        heap[i, 2] = heap[par, 2]
        i = par
    heap[i, 0] = f
    heap[i, 1] = g
    heap[i, 2] = node
    return n + 1


@numba.njit(cache=True)
def _heap_pop(heap, n):
    """Remove the top row (read it before calling); returns the new size."""
    n -= 1
    if n == 0:
        return 0
    f = heap[n, 0]
    g = heap[n, 1]
    node = heap[n, 2]
    i = 0
    while True:
        best = 2 * i + 1
        if best >= n:
            break
        r = best + 1
        if r < n and (
            heap[r, 0] < heap[best, 0]
            or (heap[r, 0] == heap[best, 0] and heap[r, 1] > heap[best, 1])
        ):
            best = r
        bf = heap[best, 0]
        if f < bf or (f == bf and g >= heap[best, 1]):
            break
        heap[i, 0] = bf
        heap[i, 1] = heap[best, 1]
        heap[i, 2] = heap[best, 2]
        i = best
    heap[i, 0] = f
    heap[i, 1] = g
    heap[i, 2] = node
    return n


@numba.njit(cache=True)
def _heap_grow(heap):
    new = np.empty((2 * heap.shape[0], 3), dtype=np.float64)
    new[: heap.shape[0]] = heap
    return new


@numba.njit(cache=True)
def _trace(parent, start, goal, wp):
    """Parent chain goal -> start expanded into every cell, as (K, 2) unpadded [row, col]."""
    # count cells
    k = 1
    p = goal
    while p != start:
        q = parent[p]
        dr = abs(p // wp - q // wp)
        dc = abs(p % wp - q % wp)
        k += max(dr, dc)
        p = q
    out = np.empty((k, 2), dtype=np.int64)
    i = k - 1
    p = goal
    out[i, 0] = p // wp - 1
    out[i, 1] = p % wp - 1
    while p != start:
        q = parent[p]
        r, c = p // wp, p % wp
        qr, qc = q // wp, q % wp
        sr = (qr > r) - (qr < r)
        sc = (qc > c) - (qc < c)
        for _ in range(max(abs(qr - r), abs(qc - c))):
            r += sr
            c += sc
            i -= 1
            out[i, 0] = r - 1
            out[i, 1] = c - 1
        p = q
    return out


# ---------------------------------------------------------------------------------------
# numba: jump-point search (length cost, octile heuristic, corner cutting allowed)
# ---------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _jump_h(free, wp, p, dc, goal):
    """Scan east/west (dc = +-1) from p (exclusive); jump point or -1."""
    n = p + dc
    while True:
        if not free[n]:
            return -1
        if n == goal:
            return n
        if (free[n - wp + dc] and not free[n - wp]) or (free[n + wp + dc] and not free[n + wp]):
            return n
        n += dc


@numba.njit(cache=True)
def _jump_v(free, wp, p, dr, goal):
    """Scan north/south (dr = +-1) from p (exclusive); jump point or -1."""
    step = dr * wp
    n = p + step
    while True:
        if not free[n]:
            return -1
        if n == goal:
            return n
        if (free[n + step + 1] and not free[n + 1]) or (free[n + step - 1] and not free[n - 1]):
            return n
        n += step


@numba.njit(cache=True)
def _jump_d(free, wp, p, dr, dc, goal):
    """Scan diagonally (dr, dc) from p (exclusive); jump point or -1."""
    step = dr * wp + dc
    n = p + step
    while True:
        if not free[n]:
            return -1
        if n == goal:
            return n
        if (free[n + dr * wp - dc] and not free[n - dc]) or (
            free[n - dr * wp + dc] and not free[n - dr * wp]
        ):
            return n
        if _jump_h(free, wp, n, dc, goal) >= 0 or _jump_v(free, wp, n, dr, goal) >= 0:
            return n
        n += step


@numba.njit(cache=True)
def _octile(dr, dc):
    dr = abs(dr)
    dc = abs(dc)
    if dr > dc:
        return dr + (SQRT2 - 1.0) * dc
    return dc + (SQRT2 - 1.0) * dr


@numba.njit(cache=True)
def _jps_kernel(free, wp, start, goal, g, parent, stamp, base, heap):
    """Jump-point search. Returns (found, g_goal cells-units, expanded, heap)."""
    gr, gc = goal // wp, goal % wp
    seen = base
    closed = base + 1
    stamp[start] = seen
    g[start] = 0.0
    parent[start] = start
    n = _heap_push(heap, 0, _octile(start // wp - gr, start % wp - gc), 0.0, start)
    expanded = 0
    dirs_r = np.empty(8, dtype=np.int64)
    dirs_c = np.empty(8, dtype=np.int64)
    while n > 0:
        p = np.int64(heap[0, 2])
        gp = heap[0, 1]
        n = _heap_pop(heap, n)
        if stamp[p] == closed or gp > g[p]:
            continue
        stamp[p] = closed
        expanded += 1
        if p == goal:
            return True, gp, expanded, heap
        r, c = p // wp, p % wp
        # successors' directions (pruned by the incoming direction)
        m = 0
        if p == start:
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    if dr != 0 or dc != 0:
                        dirs_r[m] = dr
                        dirs_c[m] = dc
                        m += 1
        else:
            q = parent[p]
            qr, qc = q // wp, q % wp
            dr = (r > qr) - (r < qr)
            dc = (c > qc) - (c < qc)
            if dr != 0 and dc != 0:
                dirs_r[0], dirs_c[0] = dr, dc
                dirs_r[1], dirs_c[1] = 0, dc
                dirs_r[2], dirs_c[2] = dr, 0
                m = 3
                if not free[p - dc]:
                    dirs_r[m], dirs_c[m] = dr, -dc
                    m += 1
                if not free[p - dr * wp]:
                    dirs_r[m], dirs_c[m] = -dr, dc
                    m += 1
            elif dr == 0:
                dirs_r[0], dirs_c[0] = 0, dc
                m = 1
                if not free[p - wp]:
                    dirs_r[m], dirs_c[m] = -1, dc
                    m += 1
                if not free[p + wp]:
                    dirs_r[m], dirs_c[m] = 1, dc
                    m += 1
            else:
                dirs_r[0], dirs_c[0] = dr, 0
                m = 1
                if not free[p + 1]:
                    dirs_r[m], dirs_c[m] = dr, 1
                    m += 1
                if not free[p - 1]:
                    dirs_r[m], dirs_c[m] = dr, -1
                    m += 1
        for k in range(m):
            dr = dirs_r[k]
            dc = dirs_c[k]
            if dr == 0:
                jp = _jump_h(free, wp, p, dc, goal)
            elif dc == 0:
                jp = _jump_v(free, wp, p, dr, goal)
            else:
                jp = _jump_d(free, wp, p, dr, dc, goal)
            if jp < 0:
                continue
            st = stamp[jp]
            if st == closed:
                continue
            jr, jc = jp // wp, jp % wp
            ng = gp + _octile(jr - r, jc - c)
            if st != seen or ng < g[jp]:
                stamp[jp] = seen
                g[jp] = ng
                parent[jp] = p
                if n == heap.shape[0]:
                    heap = _heap_grow(heap)
                n = _heap_push(heap, n, ng + _octile(jr - gr, jc - gc), ng, jp)
    return False, np.inf, expanded, heap


# ---------------------------------------------------------------------------------------
# numba: A* with per-move time costs (uniform or gridded current)
# ---------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _h_time(de, dn, hverts, hscale):
    """Heuristic (s) for the displacement (de, dn) cells (east, north) to the goal: max over
    LP-dual vertices of w.D, or hscale * |D| if there are no vertices."""
    if hverts.shape[0] == 0:
        return hscale * math.sqrt(de * de + dn * dn)
    best = 0.0
    for k in range(hverts.shape[0]):
        v = hverts[k, 0] * de + hverts[k, 1] * dn
        if v > best:
            best = v
    return best * hscale


@numba.njit(cache=True)
def _astar_time_kernel(
    free,
    wp,
    start,
    goal,
    drow,
    dcol,
    cost8,
    dir8,
    len8,
    fu,
    fv,
    speed,
    hverts,
    hscale,
    g,
    parent,
    stamp,
    base,
    heap,
):
    """A* on travel time. Uniform current: ``cost8`` (8,) per move (inf = impossible) and
    empty ``fu``. Gridded current: ``fu``/``fv`` padded flat (east, north) m/s, the move uses
    the mean current of its two end cells. Returns (found, g_goal s, expanded, heap)."""
    gr, gc = goal // wp, goal % wp
    offs = drow * wp + dcol
    seen = base
    closed = base + 1
    field = fu.shape[0] > 0
    v2 = speed * speed
    stamp[start] = seen
    g[start] = 0.0
    parent[start] = start
    h0 = _h_time(gc - start % wp, start // wp - gr, hverts, hscale)
    n = _heap_push(heap, 0, h0, 0.0, start)
    expanded = 0
    while n > 0:
        p = np.int64(heap[0, 2])
        gp = heap[0, 1]
        n = _heap_pop(heap, n)
        if stamp[p] == closed or gp > g[p]:
            continue
        stamp[p] = closed
        expanded += 1
        if p == goal:
            return True, gp, expanded, heap
        de0 = gc - p % wp
        dn0 = p // wp - gr
        for k in range(8):
            q = p + offs[k]
            if not free[q]:
                continue
            st = stamp[q]
            if st == closed:
                continue
            if field:
                cx = 0.5 * (fu[p] + fu[q])
                cy = 0.5 * (fv[p] + fv[q])
                cd = cx * dir8[k, 0] + cy * dir8[k, 1]
                disc = v2 - (cx * cx + cy * cy) + cd * cd
                if disc < 0.0:
                    continue
                vg = cd + math.sqrt(disc)
                if vg <= 0.0:
                    continue
                w = len8[k] / vg
            else:
                w = cost8[k]
                if not w < np.inf:
                    continue
            ng = gp + w
            if st != seen or ng < g[q]:
                stamp[q] = seen
                g[q] = ng
                parent[q] = p
                if n == heap.shape[0]:
                    heap = _heap_grow(heap)
                hq = _h_time(de0 - dcol[k], dn0 + drow[k], hverts, hscale)
                n = _heap_push(heap, n, ng + hq, ng, q)
    return False, np.inf, expanded, heap


# ---------------------------------------------------------------------------------------
# workspace cache (buffers reused between queries of one padded shape)
# ---------------------------------------------------------------------------------------
class _Workspace:
    __slots__ = ("g", "parent", "stamp", "heap", "qid")

    def __init__(self, size: int):
        self.g = np.empty(size, dtype=np.float64)
        self.parent = np.empty(size, dtype=np.int64)
        self.stamp = np.zeros(size, dtype=np.int32)
        self.heap = np.empty((max(1024, size // 16), 3), dtype=np.float64)
        self.qid = 0

    def next_base(self) -> int:
        self.qid += 1
        if 2 * self.qid + 1 >= np.iinfo(np.int32).max:
            self.stamp[:] = 0
            self.qid = 1
        return 2 * self.qid


_WORKSPACES: OrderedDict = OrderedDict()
_WS_MAX = 3
_WS_LOCK = threading.Lock()


def _workspace(size: int) -> _Workspace:
    ws = _WORKSPACES.get(size)
    if ws is None:
        ws = _Workspace(size)
        _WORKSPACES[size] = ws
        while len(_WORKSPACES) > _WS_MAX:
            _WORKSPACES.popitem(last=False)
    else:
        _WORKSPACES.move_to_end(size)
    return ws


# ---------------------------------------------------------------------------------------
# Python front
# ---------------------------------------------------------------------------------------
def _pad_flat(mask: np.ndarray) -> np.ndarray:
    """(H+2)*(W+2) uint8 flat copy of a bool mask with a border of zeros."""
    h, w = mask.shape
    out = np.empty((h + 2, w + 2), dtype=np.uint8)
    out[0] = out[-1] = 0
    out[:, 0] = out[:, -1] = 0
    out[1:-1, 1:-1] = mask.view(np.uint8)
    return out.ravel()


def _free_space_vertices(cost8: np.ndarray) -> np.ndarray:
    """Vertices w of the LP dual ``{w : w.v_k <= cost_k}`` over the 8 moves.

    For a displacement D (east, north; cells) the cheapest free-space path costs
    ``min sum n_k cost_k`` s.t. ``sum n_k v_k = D, n_k >= 0``, which by LP duality equals
    ``max_w w.D`` over that polygon, i.e. the max over its vertices: an exact, consistent
    heuristic for uniform per-move costs. Requires all 8 costs finite.
    """
    v = np.column_stack([MOVES_RC[:, 1], -MOVES_RC[:, 0]]).astype(float)
    verts = []
    for i in range(8):
        for j in range(i + 1, 8):
            a = np.array([v[i], v[j]])
            if abs(np.linalg.det(a)) < 1e-12:
                continue
            w = np.linalg.solve(a, np.array([cost8[i], cost8[j]]))
            if np.all(v @ w <= cost8 * (1 + 1e-12) + 1e-300):
                verts.append(w)
    return np.unique(np.round(np.array(verts), 15), axis=0)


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
    >>> r.cells.tolist(), round(r.cost, 4), r.cost_unit
    ([[2, 0], [1, 1], [0, 2], [0, 3]], 7.6569, 'm')
    """
    mask = _as_mask(traversable)
    res = float(resolution_m)
    if not math.isfinite(res) or res <= 0:
        raise PlanningError(f"resolution must be a positive number of metres, got {resolution_m!r}")
    s = _as_cell(start_rc, "start", mask.shape, mask)
    t = _as_cell(goal_rc, "goal", mask.shape, mask)
    return _astar_padded(_pad_flat(mask), mask, s, t, res, current_en, speed_mps, current_field)


def _astar_padded(free, mask, s, t, res, current_en, speed_mps, current_field) -> AStarResult:
    h, w = mask.shape
    wp = w + 2
    start = (s[0] + 1) * wp + s[1] + 1
    goal = (t[0] + 1) * wp + t[1] + 1

    # --- choose the cost model ---------------------------------------------------------
    mode = CostModel.LENGTH
    time_scale = 1.0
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
        mode = CostModel.GRIDDED_CURRENT
    elif current_en is not None:
        c = check_current(current_en)
        v = check_speed(speed_mps)
        cmag = float(np.hypot(c[0], c[1]))
        if cmag >= v:
            raise PlanningError(
                f"current speed {cmag:.3g} m/s (east {c[0]:.3g}, north {c[1]:.3g}) >= USV speed "
                f"{v:.3g} m/s: the USV cannot hold a course against it"
            )
        if cmag == 0.0:
            time_scale = 1.0 / v  # still water: the length optimum, in seconds
        else:
            mode = CostModel.UNIFORM_CURRENT
    unit = "m" if (current_en is None and current_field is None) else "s"

    if s == t:
        return AStarResult(np.array([s], dtype=np.int64), 0.0, unit, 0)

    with _WS_LOCK:
        ws = _workspace(free.shape[0])
        base = ws.next_base()
        if mode == CostModel.LENGTH:
            found, gcost, expanded, heap = _jps_kernel(
                free, wp, start, goal, ws.g, ws.parent, ws.stamp, base, ws.heap
            )
        else:
            dir8 = move_directions_en()
            len8 = move_lengths_m(res)
            empty = np.empty(0, dtype=np.float64)
            if mode == CostModel.UNIFORM_CURRENT:
                cost8 = move_costs(res, c, v)
                fu = fv = empty
                # |c| < V makes every direction feasible, so all 8 costs are finite
                hverts = _free_space_vertices(cost8)
                hscale = 1.0 - 1e-12
            else:
                cost8 = np.zeros(8)
                fu = _pad_flat_float(u_e)
                fv = _pad_flat_float(v_n)
                hverts = np.empty((0, 2))
                hscale = res / (v + float(speed_c.max(initial=0.0))) * (1.0 - 1e-12)
            found, gcost, expanded, heap = _astar_time_kernel(
                free,
                wp,
                start,
                goal,
                _DROW,
                _DCOL,
                cost8,
                dir8,
                len8,
                fu,
                fv,
                v,
                hverts,
                hscale,
                ws.g,
                ws.parent,
                ws.stamp,
                base,
                ws.heap,
            )
        ws.heap = heap
        if not found:
            raise NoPathError(
                f"no admissible path from cell (row {s[0]}, col {s[1]}) to cell "
                f"(row {t[0]}, col {t[1]}) ({expanded} cells reachable)"
            )
        cells = _trace(ws.parent, start, goal, wp)

    if mode == CostModel.LENGTH:
        d = np.abs(np.diff(cells, axis=0)).sum(axis=1)
        n_diag = int(np.count_nonzero(d == 2))
        cost = res * ((len(d) - n_diag) + SQRT2 * n_diag) * time_scale
    else:
        cost = float(gcost)
    return AStarResult(cells, float(cost), unit, int(expanded))


def _pad_flat_float(a: np.ndarray) -> np.ndarray:
    h, w = a.shape
    out = np.zeros((h + 2, w + 2), dtype=np.float64)
    out[1:-1, 1:-1] = a
    return out.ravel()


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
    r, c = grid.xy_to_cell(x, y)
    where = f"{name} (x {x:.1f} m, y {y:.1f} m; cell row {r}, col {c})"
    if not bool(grid.contains_xy(x, y)):
        xm, ym = grid.width * grid.resolution_m, grid.height * grid.resolution_m
        why = f"is off the map (0-{xm:.1f} m east, 0-{ym:.1f} m north)"
    elif grid.land[r, c]:
        why = "is on land"
    elif not mask[r, c]:
        why = f"is {grid.clearance_m[r, c]:.1f} m from land, safety {safety_m:.1f} m"
    else:
        return r, c
    try:
        nx, ny = nearest_admissible_xy(grid, mask, x, y)
        hint = f"nearest admissible point (x {nx:.1f} m, y {ny:.1f} m)"
    except NoPathError:
        hint = f"no admissible cell on the map with safety {safety_m:.1f} m"
    raise BlockedEndpointError(f"{where} {why}; {hint}")


def plan_route(
    grid,
    start_xy,
    goal_xy,
    safety_m: float = 72.0,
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
        cached = (mask, _pad_flat(mask))
        grid._cache[key] = cached
    mask, free = cached
    s = _check_endpoint(grid, mask, safety, "start", start_xy)
    t = _check_endpoint(grid, mask, safety, "goal", goal_xy)
    return _astar_padded(free, mask, s, t, grid.resolution_m, current_en, speed_mps, current_field)

"""A* on travel time with a current (seconds), on the padded flat grid.

The per-move cost is ``length / Vg`` with the ground speed of the current triangle
(:mod:`usvswarm.planning.cost`). The heuristic is the LP dual over the 8 moves (see
:func:`free_space_vertices`): with lower bounds ``l_k`` on the cost of move ``k``, the
cheapest free-space path to a displacement ``D`` costs at least ``max_w w.D`` over the
polygon ``{w : w.v_k <= l_k}`` -- admissible and consistent (``h(p) <= l_k + h(q)``).

* Uniform current: ``l_k`` is the exact cost of move ``k``, so ``h`` is the exact free-space
  travel time.
* Gridded current (a move uses the mean current of its two end cells): ``l_k = len_k /
  (V + max_cells c.d_k)``, since ``Vg = c.d + sqrt(V^2 - |c_perp|^2) <= c.d + V`` and the
  mean of two cells' ``c.d`` is at most the largest one: the distance over the largest
  ground speed the current allows in each direction.
"""

from __future__ import annotations

import enum
import math

import numba
import numpy as np

from usvswarm.planning.cost import MOVES_RC, move_costs, move_directions_en, move_lengths_m
from usvswarm.planning.flatgrid import pad_flat_float
from usvswarm.planning.heap import heap_grow, heap_pop, heap_push

__all__ = [
    "TimeHeuristic",
    "astar_time_kernel",
    "free_space_vertices",
    "gridded_lower_costs",
    "time_cost_search",
    "time_heuristic",
]

_DROW = np.ascontiguousarray(MOVES_RC[:, 0])
_DCOL = np.ascontiguousarray(MOVES_RC[:, 1])
_BUCKETS_PER_MOVE = 1e6  # heap keys: buckets per cheapest move (merges rounding ties)

class TimeHeuristic(enum.IntEnum):
    """Heuristic of the travel-time A* (the default is the tightest; the others exist to
    measure what it saves)."""

    LP_DUAL = 0  #: LP dual of per-direction lower move costs (see the module docstring)
    EUCLIDEAN = 1  #: Euclidean distance / (V + max |c|)
    NONE = 2  #: zero: Dijkstra


#: An expanded node is reopened only if its g improves by more than a relative 1e-12 (the
#: rounding of summed costs differs by order of summation).
_REOPEN_REL = 1.0 - 1e-12
#: The travel-time search stops when every open f is at least this share of the goal's g.
_STOP_REL = 1.0 - 1e-11

#: Shrinks the heuristic by a relative 1e-12 so rounding never makes it inadmissible.
_H_SHRINK = 1.0 - 1e-12


@numba.njit(cache=True)
def h_time(de, dn, hverts, hscale):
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
def astar_time_kernel(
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
    inv_width,
    g,
    parent,
    stamp,
    base,
    heap,
):
    """A* on travel time. Uniform current: ``cost8`` (8,) per move (inf = impossible) and
    empty ``fu``. Gridded current: ``fu``/``fv`` padded flat (east, north) m/s, the move uses
    the mean current of its two end cells. Returns (found, g_goal s, expanded, heap).

    The heap is keyed on ``floor(f * inv_width)`` (buckets of ``1 / inv_width`` s), larger
    ``g`` first within a bucket: summed float costs make equal-cost paths differ by
    rounding, and an exact-``f`` order would then flood every region of near-equal ``f``
    breadth first. Within a bucket the order is not exact, so a node whose ``g`` improves
    (by more than a relative 1e-12) is reopened, and the search stops when the lowest bucket starts at or above the goal's
    ``g`` less a relative 1e-11 (``f`` is a lower bound: nothing open can still improve
    the goal by more than that; the heuristic's own 1e-12 shrink and the rounding of summed
    costs would otherwise make every node of an equal-cost region look cheaper).
    """
    gr, gc = goal // wp, goal % wp
    offs = drow * wp + dcol
    seen = base
    closed = base + 1
    field = fu.shape[0] > 0
    v2 = speed * speed
    stamp[start] = seen
    g[start] = 0.0
    parent[start] = start
    h0 = h_time(gc - start % wp, start // wp - gr, hverts, hscale)
    n = heap_push(heap, 0, math.floor(h0 * inv_width), 0.0, start)
    expanded = 0
    g_goal = np.inf
    g_stop = np.inf  # g_goal less the rounding tolerance
    while n > 0:
        if heap[0, 0] / inv_width >= g_stop:
            break
        p = np.int64(heap[0, 2])
        gp = heap[0, 1]
        n = heap_pop(heap, n)
        if gp > g[p] or (stamp[p] == closed and gp == g[p]):
            continue  # stale, or a duplicate of a node expanded with this g
        stamp[p] = closed
        expanded += 1
        de0 = gc - p % wp
        dn0 = p // wp - gr
        for k in range(8):
            q = p + offs[k]
            if not free[q]:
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
            st = stamp[q]
            if st == seen and not ng < g[q]:
                continue
            if st == closed and not ng < g[q] * _REOPEN_REL:
                continue  # reopen only for more than rounding (else noise cascades)
            stamp[q] = seen
            g[q] = ng
            parent[q] = p
            if q == goal:
                g_goal = ng
                g_stop = ng * _STOP_REL
                continue
            fq = ng + h_time(de0 - dcol[k], dn0 + drow[k], hverts, hscale)
            if fq >= g_stop:
                continue
            if n == heap.shape[0]:
                heap = heap_grow(heap)
            n = heap_push(heap, n, math.floor(fq * inv_width), ng, q)
    return g_goal < np.inf, g_goal, expanded, heap




def free_space_vertices(cost8: np.ndarray) -> np.ndarray:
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




def gridded_lower_costs(u_e: np.ndarray, v_n: np.ndarray, speed_mps: float, res: float):
    """(8,) lower bounds (s) on the cost of each move under a gridded current.

    ``len_k / (V + max c.d_k)`` over the given (traversable) cells' currents; a direction
    with no possible move anywhere (``V + max c.d_k <= 0``) gets ``len_k / (1e-3 V)``, any
    finite value being a valid bound there.
    """
    d = move_directions_en()
    u = np.asarray(u_e, float).ravel()
    v = np.asarray(v_n, float).ravel()
    if u.size == 0:
        vmax = np.full(8, speed_mps)
    else:
        # c.d_k for the 8 directions from 8 reductions (d_k has components 0, +-1, +-1/sqrt2)
        m_u, m_nu = float(u.max()), float(-u.min())
        m_v, m_nv = float(v.max()), float(-v.min())
        s = u + v
        t = u - v
        m_s, m_ns, m_t, m_nt = float(s.max()), float(-s.min()), float(t.max()), float(-t.min())
        r = 1.0 / math.sqrt(2.0)
        best = {(1, 0): m_u, (-1, 0): m_nu, (0, 1): m_v, (0, -1): m_nv,
                (1, 1): r * m_s, (-1, -1): r * m_ns, (1, -1): r * m_t, (-1, 1): r * m_nt}
        vmax = np.array([speed_mps + best[(int(np.sign(e)), int(np.sign(n)))] for e, n in d])
    lengths = move_lengths_m(res)
    return np.where(vmax > 0.0, lengths / np.maximum(vmax, 1e-300), lengths / (1e-3 * speed_mps))


def time_heuristic(lower_costs: np.ndarray | None, scale_s_per_cell: float = 0.0):
    """``(hverts, hscale)`` for :func:`h_time`: the LP-dual vertices of ``lower_costs``
    (8,) s per move, or, with ``None``, no vertices and ``hscale`` s per cell of Euclidean
    distance (0 gives Dijkstra)."""
    if lower_costs is None:
        return np.empty((0, 2)), float(scale_s_per_cell) * _H_SHRINK
    return free_space_vertices(np.asarray(lower_costs, float)), _H_SHRINK


def time_cost_search(free, wp, start, goal, res, speed, ws, base,
                     heuristic: TimeHeuristic = TimeHeuristic.LP_DUAL, *, current_en=None,
                     u_e=None, v_n=None, field_speed_max: float = 0.0):
    """Travel-time A* on a held workspace ``ws`` (see :mod:`usvswarm.planning.flatgrid`)
    with a uniform current ``current_en`` (east, north) m/s, or a gridded one ``u_e``,
    ``v_n`` (H, W) m/s, zero off the traversable cells, whose largest speed there is
    ``field_speed_max``. Returns (found, g_goal s, expanded, heap)."""
    dir8 = move_directions_en()
    len8 = move_lengths_m(res)
    empty = np.empty(0, dtype=np.float64)
    if current_en is not None:
        cost8 = move_costs(res, current_en, speed)
        fu = fv = empty
        # |c| < V makes every direction feasible, so all 8 costs are finite
        if heuristic == TimeHeuristic.NONE:
            hverts, hscale = time_heuristic(None, 0.0)
        elif heuristic == TimeHeuristic.EUCLIDEAN:
            hverts, hscale = time_heuristic(None, res / (speed + float(np.hypot(*current_en))))
        else:
            hverts, hscale = time_heuristic(cost8)
        min_cost = float(cost8.min())
    else:
        cost8 = np.zeros(8)
        fu = pad_flat_float(u_e)
        fv = pad_flat_float(v_n)
        if heuristic == TimeHeuristic.LP_DUAL:
            free2d = free.reshape(-1, wp)[1:-1, 1:-1].view(bool)
            hverts, hscale = time_heuristic(gridded_lower_costs(u_e[free2d], v_n[free2d],
                                                                speed, res))
        elif heuristic == TimeHeuristic.EUCLIDEAN:
            hverts, hscale = time_heuristic(None, res / (speed + field_speed_max))
        else:
            hverts, hscale = time_heuristic(None, 0.0)
        min_cost = res / (speed + field_speed_max)  # the cheapest move any cell allows
    return astar_time_kernel(
        free, wp, start, goal, _DROW, _DCOL, cost8, dir8, len8, fu, fv, speed, hverts, hscale,
        _BUCKETS_PER_MOVE / min_cost, ws.g, ws.parent, ws.stamp, base, ws.heap,
    )

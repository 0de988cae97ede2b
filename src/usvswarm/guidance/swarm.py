"""Swarm aggregation, collision and shore terms, and the whole-swarm guidance step.

Singh et al. (2020) Eqs. (11)-(18) (Gazi-Passino aggregation) for all N vehicles at once::

    S_i   = sum_{j in N_i} g(x_i - x_j),   N_i = {j != i : ||x_i - x_j|| <= visibility_m}  (13)
    g(y)  = -y [alpha - beta / max(d - 2 eta, eps)],  d = ||y||                           (14),(17)
    u_i^s = k_sat S_i / (1 + ||S_i||)                                                      (16)
    v_i   = u^g_i + u_i^s + f_i            (Eq. 11 plus the shore term f_i outside (16))

Decisions on the pitfalls of ``NOTES.md``:

* **Eq. (18)** as printed breaks the pair equilibrium (additive reading settles at 3.5 m;
  g_ca alone sticks at 6 m). We use the sound reading: ``d - 2 eta`` is floored at ``eps_m``
  and the same ``g`` is used for every ``d``, so ``g`` is repulsive for all ``d < 2 eta +
  beta/alpha = 12 m`` and strongly so below ``2 eta``; the saturation (16) keeps it finite.
  A pair settles at 12 m from any start.
* **d near 0**: ``d`` itself is floored at ``eps_m`` (``y`` scaled to length ``eps_m``,
  keeping its direction). Exactly coincident vehicles ``i < j`` get a deterministic push
  direction ``+/-(cos t, sin t)``, ``t = GOLDEN_ANGLE * (i + j)`` (i along +, j along -), so the
  pair term is ``(beta - alpha eps) * unit``: finite, never NaN.
* **Visibility range** R is not given in the paper: ``visibility_m = 60`` m (5 equilibrium
  spacings) by default; edges are ``d <= R`` (inclusive, both kernels).
* **Inactive (lost) vehicles** are not steered (``speed_ref = 0``, heading kept, ``S = 0``)
  and are left out of the barycentre, but stay obstacles: active vehicles get only the
  repulsive part of their pair term, ``-y min(alpha - beta/max(d - 2 eta, eps), 0)``
  (repulsion inside 12 m, no attraction).
* **Shore** (the paper's ``f = -(5 eta - d)/d`` without direction): land cell centres are
  fixed repulsive points. ``d`` is the distance to the nearest land cell centre, found
  from the map's nearest-land index over the vehicle's cell and its 8 neighbours. For
  ``d < 5 eta``: ``f = shore_gain (5 eta - d)/d (x_i - x_land)`` (away from shore, magnitude
  ``shore_gain (5 eta - d)``), added **outside** the saturation (inside it the term is
  < k_sat and cannot stop a vehicle driven by u* = 1 m/s), and the shoreward component of
  ``u^g`` is removed for that vehicle; ``shore_active`` flags it. Vehicles exactly on a
  land centre are pushed along +x. Vehicles off the map use the nearest in-map cell.
* **Current compensation** (beyond the paper): with ``compensate_current`` the desired
  ground velocity is turned into a through-water one, ``w_i = v_i - c_i``, before speed and
  heading references are formed (the vehicle crabs). Without it (paper) the reference is
  ``v_i`` itself.
* **References**: ``speed_ref = clip(|w_i|, speed_min, speed_max)`` (paper bounds
  [0.2, 1.5] m/s), ``heading_ref = atan2(w_y, w_x)`` in (-pi, pi]; if ``|w_i| < 1e-9`` m/s
  the current heading is kept.
* **Neighbour search** (issue #4): exact all-pairs O(N^2) (reference, small N) or a cell
  list (uniform bins of ``visibility_m``, counting-sorted row-major, each vehicle scanning
  the three contiguous slot ranges of its 3 x 3 bins; binary search instead of a dense bin
  table when the swarm is spread over > max(4 N, 4096) bins) O(N K); automatic switch above
  ``cell_list_above_n`` vehicles. The inner loop is branch-free so LLVM vectorises it: one
  sqrt and one divide per candidate (about 9/pi candidates per in-range pair). Symmetric
  evaluation (each pair once, added to both) was measured slower here, because the
  scatter to the second vehicle stops vectorisation, so each vehicle sums its own
  neighbours: no cross-thread reductions, so the threaded step equals the serial one bit
  for bit. Sums are reassociated (fastmath ``reassoc``; no ``nnan``/``ninf``), so
  all-pairs and cell list agree to rounding (1e-12), not bit for bit.
* **Threads**: every per-vehicle loop is a ``numba.prange`` in a kernel marked
  ``inline="always"``. Called from Python or a serial kernel it is a plain loop; inlined
  into a ``parallel=True`` entry point (the engine's threaded step,
  :func:`interaction_sum_cell_list_parallel`) it runs on all numba threads. Only such
  top-level entry points are ``parallel=True``, which keeps numba's on-disk cache safe
  (a cached kernel calling a separately compiled ``parallel=True`` kernel can crash).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import IntEnum

import numba
import numpy as np

from usvswarm.guidance.virtual_target import (
    VT_COMPENSATE,
    VT_NPARAMS,
    VT_SPEED,
    GuidanceError,
    VirtualTargetParams,
    _table_arrays,
    vt_guidance,
)

GOLDEN_ANGLE_RAD = math.pi * (3.0 - math.sqrt(5.0))
# reassociation lets LLVM vectorise the pair sums (fixed order per input: deterministic);
# no 'nnan'/'ninf', so NaN/inf keep IEEE semantics.
_FASTMATH = {"reassoc", "contract", "arcp", "nsz"}

# indices of SwarmParams.as_array()
SW_ALPHA = 0
SW_BETA = 1
SW_ETA = 2
SW_KSAT = 3
SW_VISIBILITY = 4
SW_EPS = 5
SW_SHORE_GAIN = 6
SW_SPEED_MIN = 7
SW_SPEED_MAX = 8
SW_METHOD = 9
SW_CELL_LIST_ABOVE_N = 10
SW_NPARAMS = 11


class NeighbourMethod(IntEnum):
    """Neighbour search of the interaction kernel (``SwarmParams.as_array()[SW_METHOD]``)."""

    AUTO = -1
    ALL_PAIRS = 0
    CELL_LIST = 1


@dataclass(frozen=True)
class SwarmParams:
    """Aggregation, collision, shore and reference-bound parameters, Eqs. (13)-(18).

    alpha: attraction g_a = alpha of Eq. (17), 1/s (paper 0.2).
    beta: repulsion g_r = beta/(d - 2 eta) of Eq. (17), m/s (paper 1.2).
    eta_m: vehicle radius eta, m (paper 3, unit not stated; metres chosen: 2 eta = 6 m
        minimum separation, pair equilibrium 2 eta + beta/alpha = 12 m, shore range 5 eta).
    k_sat: saturation gain of Eq. (16), m/s (paper 0.5): ||u^s|| < k_sat.
    visibility_m: proximity-graph range R, m (not in the paper).
    eps_m: floor of d - 2 eta and of d, m.
    shore_gain: scale of the shore term, 1/s (1.0 gives the paper's (5 eta - d)).
    speed_min_mps, speed_max_mps: reference speed bounds, m/s (paper 0.2, 1.5).
    use_cell_list: None = automatic (cell list above ``cell_list_above_n`` vehicles).
    cell_list_above_n: automatic switch size.

    ``as_array()`` layout: indices ``SW_*`` of this module.
    """

    alpha: float = 0.2
    beta: float = 1.2
    eta_m: float = 3.0
    k_sat: float = 0.5
    visibility_m: float = 60.0
    eps_m: float = 0.05
    shore_gain: float = 1.0
    speed_min_mps: float = 0.2
    speed_max_mps: float = 1.5
    use_cell_list: bool | None = None
    cell_list_above_n: int = 64

    def __post_init__(self):
        for name in ("alpha", "beta", "eta_m", "k_sat", "visibility_m", "eps_m", "speed_max_mps"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise GuidanceError(f"SwarmParams.{name} must be a positive number, got {v!r}")
        for name in ("shore_gain", "speed_min_mps"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise GuidanceError(f"SwarmParams.{name} must be a number >= 0, got {v!r}")
        if self.speed_min_mps > self.speed_max_mps:
            raise GuidanceError(
                f"SwarmParams.speed_min_mps={self.speed_min_mps!r} exceeds speed_max_mps={self.speed_max_mps!r}"
            )
        if self.use_cell_list not in (None, True, False):
            raise GuidanceError(f"SwarmParams.use_cell_list must be None, True or False, got {self.use_cell_list!r}")
        if not (isinstance(self.cell_list_above_n, int) and self.cell_list_above_n >= 0):
            raise GuidanceError(
                f"SwarmParams.cell_list_above_n must be an int >= 0, got {self.cell_list_above_n!r}"
            )

    @property
    def equilibrium_spacing_m(self) -> float:
        """Pair equilibrium distance 2 eta + beta/alpha (m), 12 m with the paper's values."""
        return 2.0 * self.eta_m + self.beta / self.alpha

    @property
    def shore_range_m(self) -> float:
        """Range 5 eta (m) of the shore term."""
        return 5.0 * self.eta_m

    def as_array(self) -> np.ndarray:
        """float64 (11,) array for the numba kernels (indices ``SW_*``)."""
        a = np.empty(SW_NPARAMS)
        a[SW_ALPHA] = self.alpha
        a[SW_BETA] = self.beta
        a[SW_ETA] = self.eta_m
        a[SW_KSAT] = self.k_sat
        a[SW_VISIBILITY] = self.visibility_m
        a[SW_EPS] = self.eps_m
        a[SW_SHORE_GAIN] = self.shore_gain
        a[SW_SPEED_MIN] = self.speed_min_mps
        a[SW_SPEED_MAX] = self.speed_max_mps
        if self.use_cell_list is None:
            a[SW_METHOD] = float(NeighbourMethod.AUTO)
        else:
            a[SW_METHOD] = float(NeighbourMethod.CELL_LIST if self.use_cell_list else NeighbourMethod.ALL_PAIRS)
        a[SW_CELL_LIST_ABOVE_N] = float(self.cell_list_above_n)
        return a

    def to_dict(self) -> dict:
        return asdict(self)


# ----------------------------------------------------------------------------------------
# pair interaction kernels
# ----------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _coincident_term(i, j, dx, dy, d2, cap_j, alpha, beta, two_eta, eps):
    """Pair term of vehicle i from j for d < eps: d floored at eps (direction kept or by index)."""
    if d2 > 0.0:
        d = math.sqrt(d2)
        ux = dx / d
        uy = dy / d
    else:
        t = GOLDEN_ANGLE_RAD * (i + j)
        sgn = 1.0 if i < j else -1.0
        ux = sgn * math.cos(t)
        uy = sgn * math.sin(t)
    w = alpha - beta / max(eps - two_eta, eps)
    w = min(w, cap_j)
    return -eps * ux * w, -eps * uy * w


@numba.njit(cache=True)
def _caps(active):
    """Per-vehicle cap on the pair weight: +inf (active: full g) or 0 (inactive: repulsion only)."""
    n = active.shape[0]
    cap = np.empty(n)
    for j in range(n):
        cap[j] = np.inf if active[j] else 0.0
    return cap


@numba.njit(cache=True, fastmath=_FASTMATH, error_model="numpy")
def _span(i, xi, yi, lo, hi, xs, ys, caps, alpha, beta, two_eta, r2, eps, eps2):
    """Sum over slots [lo, hi) of g(x_i - x_m) for eps <= d <= R; count of slots with d < eps.

    Branch-free so that LLVM vectorises it (one sqrt and one divide per candidate).
    """
    sx = 0.0
    sy = 0.0
    nc = 0
    for m in range(lo, hi):
        dx = xi - xs[m]
        dy = yi - ys[m]
        d2 = dx * dx + dy * dy
        d = math.sqrt(d2)
        w = min(alpha - beta / max(d - two_eta, eps), caps[m])
        w = w if ((d2 <= r2) & (d2 >= eps2)) else 0.0
        sx -= dx * w
        sy -= dy * w
        nc += d2 < eps2
    return sx, sy, nc


@numba.njit(cache=True)
def _span_coincident(i, k, xi, yi, lo, hi, xs, ys, caps, ids, alpha, beta, two_eta, eps2, eps):
    """Coincident-pair terms (d < eps) of vehicle i (slot k) from slots [lo, hi)."""
    sx = 0.0
    sy = 0.0
    for m in range(lo, hi):
        if m == k:
            continue
        dx = xi - xs[m]
        dy = yi - ys[m]
        d2 = dx * dx + dy * dy
        if d2 < eps2:
            gx, gy = _coincident_term(i, ids[m], dx, dy, d2, caps[m], alpha, beta, two_eta, eps)
            sx += gx
            sy += gy
    return sx, sy


@numba.njit(cache=True, inline="always")
def interaction_sum_all_pairs(positions, active, swarm_params, out):
    """Exact O(N^2) S_i = sum_j g(x_i - x_j) of Eqs. (13), (14), (17) into ``out`` (N, 2).

    Reference kernel. Inactive vehicles get S = 0; inactive neighbours only repel.
    """
    alpha = swarm_params[SW_ALPHA]
    beta = swarm_params[SW_BETA]
    two_eta = 2.0 * swarm_params[SW_ETA]
    r2 = swarm_params[SW_VISIBILITY] ** 2
    eps = swarm_params[SW_EPS]
    eps2 = eps * eps
    n = positions.shape[0]
    caps = _caps(active)
    xs = np.ascontiguousarray(positions[:, 0])
    ys = np.ascontiguousarray(positions[:, 1])
    ids = np.arange(n)
    for i in numba.prange(n):
        sx = 0.0
        sy = 0.0
        if active[i]:
            sx, sy, nc = _span(i, xs[i], ys[i], 0, n, xs, ys, caps, alpha, beta, two_eta, r2, eps, eps2)
            if nc > 1:  # the vehicle itself counts once
                gx, gy = _span_coincident(i, i, xs[i], ys[i], 0, n, xs, ys, caps, ids, alpha, beta,
                                          two_eta, eps2, eps)
                sx += gx
                sy += gy
        out[i, 0] = sx
        out[i, 1] = sy


@numba.njit(cache=True)
def _build_cells(positions, cell_m):
    """Counting sort of the finite vehicles into row-major square bins of side ``cell_m``.

    Returns (perm, xs, ys, cx, cy, ncx, ncy, start, sorted_keys, dense): ``perm[k]`` is the
    vehicle at sorted slot k; ``start`` (ncells + 1) indexes the slots of each bin when
    ``dense``; otherwise (bins > max(4 N, 4096), widely spread swarm) the slots are sorted by
    key and bin ranges are found by binary search in ``sorted_keys``.
    """
    n = positions.shape[0]
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    nf = 0
    for i in range(n):
        x = positions[i, 0]
        y = positions[i, 1]
        if math.isfinite(x) and math.isfinite(y):
            nf += 1
            xmin = min(xmin, x)
            xmax = max(xmax, x)
            ymin = min(ymin, y)
            ymax = max(ymax, y)
    if nf == 0:
        xmin = 0.0
        ymin = 0.0
        xmax = 0.0
        ymax = 0.0
    ncx = int((xmax - xmin) / cell_m) + 1
    ncy = int((ymax - ymin) / cell_m) + 1
    ncells = ncx * ncy
    dense = ncells <= max(4 * n, 4096)
    keys = np.empty(n, np.int64)
    ccx = np.empty(n, np.int64)
    ccy = np.empty(n, np.int64)
    for i in range(n):
        x = positions[i, 0]
        y = positions[i, 1]
        if math.isfinite(x) and math.isfinite(y):
            a = min(int((x - xmin) / cell_m), ncx - 1)
            b = min(int((y - ymin) / cell_m), ncy - 1)
            ccx[i] = a
            ccy[i] = b
            keys[i] = b * ncx + a
        else:
            ccx[i] = -1
            ccy[i] = -1
            keys[i] = -1
    perm = np.empty(nf, np.int64)
    if dense:
        start = np.zeros(ncells + 1, np.int64)
        for i in range(n):
            if keys[i] >= 0:
                start[keys[i] + 1] += 1
        for c in range(ncells):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        for i in range(n):
            k = keys[i]
            if k >= 0:
                perm[fill[k]] = i
                fill[k] += 1
        sorted_keys = np.empty(0, np.int64)
    else:
        start = np.zeros(1, np.int64)
        order = np.argsort(keys, kind="mergesort")  # stable: deterministic slot order
        m = 0
        for t in range(n):
            i = order[t]
            if keys[i] >= 0:
                perm[m] = i
                m += 1
        sorted_keys = np.empty(nf, np.int64)
        for k in range(nf):
            sorted_keys[k] = keys[perm[k]]
    xs = np.empty(nf)
    ys = np.empty(nf)
    cxs = np.empty(nf, np.int64)
    cys = np.empty(nf, np.int64)
    for k in range(nf):
        i = perm[k]
        xs[k] = positions[i, 0]
        ys[k] = positions[i, 1]
        cxs[k] = ccx[i]
        cys[k] = ccy[i]
    return perm, xs, ys, cxs, cys, ncx, ncy, start, sorted_keys, dense


@numba.njit(cache=True)
def _sparse_row_range(row, c0, c1, ncx, sorted_keys):
    """Slots [lo, hi) of bins (c0..c1, row) by binary search (sparse layout)."""
    lo = np.searchsorted(sorted_keys, row * ncx + c0, side="left")
    hi = np.searchsorted(sorted_keys, row * ncx + c1, side="right")
    return lo, hi


@numba.njit(cache=True)
def _cell_coincident(k, perm, xs, ys, caps, cxs, cys, ncx, ncy, start, sorted_keys, dense, prm):
    """Coincident-pair terms (rare path) of the vehicle in slot k over its 3 x 3 bins."""
    cx = cxs[k]
    cy = cys[k]
    c0 = max(cx - 1, 0)
    c1 = min(cx + 1, ncx - 1)
    sx = 0.0
    sy = 0.0
    eps = prm[SW_EPS]
    for row in range(max(cy - 1, 0), min(cy + 1, ncy - 1) + 1):
        if dense:
            lo = start[row * ncx + c0]
            hi = start[row * ncx + c1 + 1]
        else:
            lo, hi = _sparse_row_range(row, c0, c1, ncx, sorted_keys)
        gx, gy = _span_coincident(perm[k], k, xs[k], ys[k], lo, hi, xs, ys, caps, perm, prm[SW_ALPHA],
                                  prm[SW_BETA], 2.0 * prm[SW_ETA], eps * eps, eps)
        sx += gx
        sy += gy
    return sx, sy


@numba.njit(cache=True)
def _cell_setup(positions, active, swarm_params, out):
    perm, xs, ys, cxs, cys, ncx, ncy, start, sorted_keys, dense = _build_cells(
        positions, swarm_params[SW_VISIBILITY]
    )
    nf = perm.shape[0]
    caps = np.empty(nf)
    act = np.empty(nf, np.bool_)
    for k in range(nf):
        act[k] = active[perm[k]]
        caps[k] = np.inf if act[k] else 0.0
    out[:, :] = 0.0  # inactive and non-finite vehicles: S = 0
    return perm, xs, ys, caps, act, cxs, cys, ncx, ncy, start, sorted_keys, dense


@numba.njit(cache=True, inline="always")
def interaction_sum_cell_list(positions, active, swarm_params, out):
    """Cell-list S_i of Eqs. (13), (14), (17) into ``out`` (N, 2): O(N K).

    Each vehicle scans the three row ranges of its 3 x 3 bins (contiguous slots); the loop
    over vehicles is a ``prange`` (threads when inlined into a ``parallel=True`` caller).
    """
    perm, xs, ys, caps, act, cxs, cys, ncx, ncy, start, sorted_keys, dense = _cell_setup(
        positions, active, swarm_params, out
    )
    alpha = swarm_params[SW_ALPHA]
    beta = swarm_params[SW_BETA]
    two_eta = 2.0 * swarm_params[SW_ETA]
    r2 = swarm_params[SW_VISIBILITY] ** 2
    eps = swarm_params[SW_EPS]
    eps2 = eps * eps
    for k in numba.prange(perm.shape[0]):
        if not act[k]:
            continue
        xi = xs[k]
        yi = ys[k]
        cx = cxs[k]
        cy = cys[k]
        c0 = max(cx - 1, 0)
        c1 = min(cx + 1, ncx - 1)
        sx = 0.0
        sy = 0.0
        nc = 0
        for row in range(max(cy - 1, 0), min(cy + 1, ncy - 1) + 1):
            if dense:
                lo = start[row * ncx + c0]
                hi = start[row * ncx + c1 + 1]
            else:
                lo, hi = _sparse_row_range(row, c0, c1, ncx, sorted_keys)
            gx, gy, c = _span(k, xi, yi, lo, hi, xs, ys, caps, alpha, beta, two_eta, r2, eps, eps2)
            sx += gx
            sy += gy
            nc += c
        if nc > 1:  # the vehicle itself counts once: other coincident vehicles present
            gx, gy = _cell_coincident(k, perm, xs, ys, caps, cxs, cys, ncx, ncy, start, sorted_keys,
                                      dense, swarm_params)
            sx += gx
            sy += gy
        out[perm[k], 0] = sx
        out[perm[k], 1] = sy


@numba.njit(cache=True, parallel=True)
def interaction_sum_cell_list_parallel(positions, active, swarm_params, out):
    """:func:`interaction_sum_cell_list` on all numba threads (its ``prange`` over vehicles).

    Deterministic: each vehicle sums its own neighbours in a fixed order (no cross-thread
    reductions), so the result equals the serial kernel's bit for bit.
    """
    interaction_sum_cell_list(positions, active, swarm_params, out)


@numba.njit(cache=True, inline="always")
def interaction_sum_kernel(positions, active, swarm_params, out):
    """S_i into ``out`` with the method of ``swarm_params`` (auto: cell list above N)."""
    n = positions.shape[0]
    method = int(swarm_params[SW_METHOD])
    if method < 0:
        method = 1 if n > swarm_params[SW_CELL_LIST_ABOVE_N] else 0
    if method == 0:
        interaction_sum_all_pairs(positions, active, swarm_params, out)
    else:
        interaction_sum_cell_list(positions, active, swarm_params, out)


@numba.njit(cache=True, inline="always")
def _saturate(sx, sy, k_sat):
    """Eq. (16) for one vehicle: k_sat S / (1 + ||S||)."""
    f = k_sat / (1.0 + math.sqrt(sx * sx + sy * sy))
    return f * sx, f * sy


@numba.njit(cache=True, inline="always")
def saturate_kernel(s, k_sat, out):
    """Eq. (16): out_i = k_sat S_i / (1 + ||S_i||), so ||out_i|| < k_sat."""
    for i in numba.prange(s.shape[0]):
        out[i, 0], out[i, 1] = _saturate(s[i, 0], s[i, 1], k_sat)


# ----------------------------------------------------------------------------------------
# shore
# ----------------------------------------------------------------------------------------
@numba.njit(cache=True)
def nearest_land_point(x, y, land_index, resolution_m):
    """(distance m, x_land, y_land) of the nearest land cell centre to (x, y).

    Uses the map's nearest-land index (2, H, W) over the point's cell and its 8
    neighbours (exact within the grid's accuracy); ``inf`` distance if the map has no land.
    """
    h = land_index.shape[1]
    w = land_index.shape[2]
    col = int(math.floor(x / resolution_m))
    row = h - 1 - int(math.floor(y / resolution_m))
    col = min(max(col, 0), w - 1)
    row = min(max(row, 0), h - 1)
    best = np.inf
    bx = np.nan
    by = np.nan
    for dr in range(-1, 2):
        r = min(max(row + dr, 0), h - 1)
        for dc in range(-1, 2):
            c = min(max(col + dc, 0), w - 1)
            lr = land_index[0, r, c]
            lc = land_index[1, r, c]
            if lr < 0:
                continue
            lx = (lc + 0.5) * resolution_m
            ly = (h - lr - 0.5) * resolution_m
            d2 = (x - lx) * (x - lx) + (y - ly) * (y - ly)
            if d2 < best:
                best = d2
                bx = lx
                by = ly
    return math.sqrt(best), bx, by


@numba.njit(cache=True)
def _shore_distances(positions, land_index, resolution_m):
    d = np.empty(positions.shape[0])
    for i in range(positions.shape[0]):
        d[i] = nearest_land_point(positions[i, 0], positions[i, 1], land_index, resolution_m)[0]
    return d


@numba.njit(cache=True, inline="always")
def shore_kernel(positions, active, land_index, resolution_m, eta_m, shore_gain, f_out, n_out, on_out):
    """Shore term f_i = shore_gain (5 eta - d)/d (x_i - x_land) for d < 5 eta, else 0.

    Also writes the unit outward normal ``n_out`` (zero when inactive) and the flag ``on_out``.
    """
    for i in numba.prange(positions.shape[0]):
        fx, fy, nx, ny, on = _shore_one(positions[i, 0], positions[i, 1], active[i], land_index,
                                        resolution_m, eta_m, shore_gain)
        f_out[i, 0] = fx
        f_out[i, 1] = fy
        n_out[i, 0] = nx
        n_out[i, 1] = ny
        on_out[i] = on


@numba.njit(cache=True, inline="always")
def _shore_one(x, y, active, land_index, resolution_m, eta_m, shore_gain):
    """Shore term of one vehicle: (f_x, f_y, n_x, n_y, on); zeros when inactive or far."""
    if not active:
        return 0.0, 0.0, 0.0, 0.0, False
    rng = 5.0 * eta_m
    d, lx, ly = nearest_land_point(x, y, land_index, resolution_m)
    if d >= rng:
        return 0.0, 0.0, 0.0, 0.0, False
    if d > 0.0:
        nx = (x - lx) / d
        ny = (y - ly) / d
    else:
        nx = 1.0
        ny = 0.0
    mag = shore_gain * (rng - d)
    return mag * nx, mag * ny, nx, ny, True


# ----------------------------------------------------------------------------------------
# the whole-swarm step
# ----------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def guidance_step(positions, velocities, headings, active, s_m, path_ds_m, path_x, path_y,
                  path_psi, land_index, resolution_m, current_en, vt_params, swarm_params):
    """One guidance step for the whole swarm (Eqs. 8-18); see ``usvswarm.guidance`` for I/O."""
    n = positions.shape[0]
    speed_ref = np.zeros(n)
    heading_ref = np.empty(n)
    shore_active = np.zeros(n, np.bool_)
    # barycentre of the active vehicles and its measured ground velocity
    na = 0
    bx = 0.0
    by = 0.0
    bvx = 0.0
    bvy = 0.0
    for i in range(n):
        heading_ref[i] = headings[i]
        if active[i]:
            na += 1
            bx += positions[i, 0]
            by += positions[i, 1]
            bvx += velocities[i, 0]
            bvy += velocities[i, 1]
    if na == 0:
        return 0.0, 0.0, 0.0, 0.0, speed_ref, heading_ref, shore_active, False
    bx /= na
    by /= na
    bvx /= na
    bvy /= na
    s_dot, rho, nu, psi_star, arrived = vt_guidance(
        bx, by, bvx, bvy, s_m, path_ds_m, path_x, path_y, path_psi, vt_params
    )
    u_star = vt_params[VT_SPEED]
    psi_g = psi_star
    if vt_params.shape[0] > VT_NPARAMS and math.isfinite(vt_params[VT_NPARAMS]):
        psi_g = vt_params[VT_NPARAMS]  # course held for COLREGs (usvswarm.sim.traffic_hooks)
    if arrived:
        ugx = 0.0
        ugy = 0.0
    else:
        ugx = u_star * math.cos(psi_g)  # Eq. (12)
        ugy = u_star * math.sin(psi_g)
    # aggregation, Eqs. (13)-(17), saturated by Eq. (16)
    s = np.empty((n, 2))
    interaction_sum_kernel(positions, active, swarm_params, s)
    k_sat = swarm_params[SW_KSAT]
    eta = swarm_params[SW_ETA]
    shore_gain = swarm_params[SW_SHORE_GAIN]
    comp = vt_params[VT_COMPENSATE] != 0.0
    stride = 0 if current_en.shape[0] == 1 else 1  # current row: 0 (shared) or i
    vmin = swarm_params[SW_SPEED_MIN]
    vmax = swarm_params[SW_SPEED_MAX]
    for i in numba.prange(n):
        if not active[i]:
            continue
        # saturated aggregation (16); shore term outside the saturation
        usx, usy = _saturate(s[i, 0], s[i, 1], k_sat)
        fx, fy, nx, ny, on = _shore_one(positions[i, 0], positions[i, 1], True, land_index,
                                        resolution_m, eta, shore_gain)
        shore_active[i] = on
        gx = ugx
        gy = ugy
        if on:
            toward = gx * nx + gy * ny
            if toward < 0.0:  # remove the shoreward component of u^g
                gx -= toward * nx
                gy -= toward * ny
        vx = gx + usx + fx
        vy = gy + usy + fy
        if comp:
            r = i * stride
            vx -= current_en[r, 0]
            vy -= current_en[r, 1]
        sp = math.sqrt(vx * vx + vy * vy)
        if sp > 1e-9:
            heading_ref[i] = math.atan2(vy, vx)
        speed_ref[i] = min(max(sp, vmin), vmax)
    return s_dot, rho, nu, psi_star, speed_ref, heading_ref, shore_active, arrived


# ----------------------------------------------------------------------------------------
# Python fronts
# ----------------------------------------------------------------------------------------
def _positions(positions, name="positions") -> np.ndarray:
    p = np.ascontiguousarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise GuidanceError(f"{name} must be an (N, 2) array of metres, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
        raise GuidanceError(f"{name} must be finite; vehicle {bad} has {p[bad].tolist()}")
    return p


def _active(active, n) -> np.ndarray:
    if active is None:
        return np.ones(n, np.bool_)
    a = np.ascontiguousarray(active, dtype=np.bool_)
    if a.shape != (n,):
        raise GuidanceError(f"active must be a ({n},) bool array, got shape {a.shape}")
    return a


def _with_method(params: SwarmParams, method: NeighbourMethod | None) -> np.ndarray:
    arr = params.as_array()
    if method is not None:
        arr[SW_METHOD] = float(NeighbourMethod(method))
    return arr


def interaction_sum(positions, params: SwarmParams | None = None, active=None,
                    method: NeighbourMethod | None = None) -> np.ndarray:
    """S_i = sum over neighbours of g(x_i - x_j), Eqs. (13), (14), (17), before saturation.

    >>> s = interaction_sum([[0.0, 0.0], [20.0, 0.0]])
    >>> bool(s[0, 0] > 0)  # 20 m > 12 m: vehicle 0 is attracted towards +x
    True
    """
    params = SwarmParams() if params is None else params
    p = _positions(positions)
    out = np.empty_like(p)
    interaction_sum_kernel(p, _active(active, p.shape[0]), _with_method(params, method), out)
    return out


def saturate(s, k_sat: float) -> np.ndarray:
    """Eq. (16) applied row-wise to an (N, 2) array."""
    s = np.ascontiguousarray(s, dtype=np.float64).reshape(-1, 2)
    out = np.empty_like(s)
    saturate_kernel(s, float(k_sat), out)
    return out


def swarm_velocity(positions, params: SwarmParams | None = None, active=None,
                   method: NeighbourMethod | None = None) -> np.ndarray:
    """u_i^s = k_sat S_i / (1 + ||S_i||) (Eq. 16), (N, 2) m/s."""
    params = SwarmParams() if params is None else params
    return saturate(interaction_sum(positions, params, active, method), params.k_sat)


def land_lookup(grid=None) -> tuple[np.ndarray, float]:
    """(land_index (2, H, W) int64, resolution_m) for :func:`guidance_step`.

    ``grid`` is a :class:`usvswarm.maps.grid.GridMap` or None (no shore: a (2, 1, 1) array of -1).
    """
    if grid is None or not np.any(grid.land):
        return np.full((2, 1, 1), -1, np.int64), 1.0
    return np.ascontiguousarray(grid.nearest_land_index, dtype=np.int64), float(grid.resolution_m)


def shore_repulsion(positions, grid, params: SwarmParams | None = None, active=None):
    """Shore term outside the saturation: returns (f (N, 2) m/s, shore_active (N,), d_m (N,)).

    ``d_m`` is the distance to the nearest land cell centre (inf without land).
    """
    params = SwarmParams() if params is None else params
    p = _positions(positions)
    n = p.shape[0]
    idx, res = land_lookup(grid)
    f = np.empty((n, 2))
    nrm = np.empty((n, 2))
    on = np.empty(n, np.bool_)
    shore_kernel(p, _active(active, n), idx, res, params.eta_m, params.shore_gain, f, nrm, on)
    return f, on, _shore_distances(p, idx, res)


@dataclass(frozen=True)
class GuidanceOutput:
    """Result of :func:`guidance` (one step): VT scalars and per-vehicle references.

    s_dot_mps: VT speed (m/s); rho_m, nu_m: barycentre errors (m); psi_star_rad: Eq. (10);
    speed_ref_mps (N,), heading_ref_rad (N,), shore_active (N,); arrived: path end reached.
    """

    s_dot_mps: float
    rho_m: float
    nu_m: float
    psi_star_rad: float
    speed_ref_mps: np.ndarray
    heading_ref_rad: np.ndarray
    shore_active: np.ndarray
    arrived: bool

    @property
    def velocity_ref(self) -> np.ndarray:
        """(N, 2) through-water velocity reference speed_ref [cos, sin] heading_ref (m/s)."""
        return self.speed_ref_mps[:, None] * np.column_stack(
            [np.cos(self.heading_ref_rad), np.sin(self.heading_ref_rad)]
        )


def guidance(positions, velocities, headings, s_m, path_table, vt_params: VirtualTargetParams | None = None,
             swarm_params: SwarmParams | None = None, active=None, grid=None, current_en=None) -> GuidanceOutput:
    """Python front of :func:`guidance_step` with validated inputs.

    ``current_en`` is None, (2,) (uniform) or (N, 2) (at each vehicle), m/s.
    """
    vt_params = VirtualTargetParams() if vt_params is None else vt_params
    swarm_params = SwarmParams() if swarm_params is None else swarm_params
    p = _positions(positions)
    n = p.shape[0]
    v = _positions(velocities, "velocities")
    if v.shape != p.shape:
        raise GuidanceError(f"velocities must have shape {p.shape}, got {v.shape}")
    h = np.ascontiguousarray(headings, dtype=np.float64)
    if h.shape != (n,):
        raise GuidanceError(f"headings must be a ({n},) array of radians, got shape {h.shape}")
    c = np.zeros((1, 2)) if current_en is None else np.ascontiguousarray(current_en, dtype=np.float64)
    if c.shape == (2,):
        c = c.reshape(1, 2)
    if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] not in (1, n):
        raise GuidanceError(f"current_en must be (2,) or ({n}, 2) m/s, got shape {c.shape}")
    s_m = float(s_m)
    if not math.isfinite(s_m):
        raise GuidanceError(f"s_m must be finite, got {s_m!r}")
    ds, x, y, psi = _table_arrays(path_table)
    idx, res = land_lookup(grid)
    out = guidance_step(p, v, h, _active(active, n), s_m, ds, x, y, psi, idx, res, c,
                        vt_params.as_array(), swarm_params.as_array())
    s_dot, rho, nu, psi_star, speed_ref, heading_ref, shore_active, arrived = out
    return GuidanceOutput(float(s_dot), float(rho), float(nu), float(psi_star), speed_ref,
                          heading_ref, shore_active, bool(arrived))


def adjacency(positions, visibility_m: float) -> np.ndarray:
    """(N, N) bool proximity graph: i ~ j iff i != j and ||x_i - x_j|| <= visibility_m."""
    from scipy.spatial.distance import cdist

    p = _positions(positions)
    r = float(visibility_m)
    if not (math.isfinite(r) and r > 0):
        raise GuidanceError(f"visibility_m must be a positive number of metres, got {visibility_m!r}")
    d2 = cdist(p, p, "sqeuclidean")
    a = d2 <= r * r
    np.fill_diagonal(a, False)
    return a


def laplacian(positions, visibility_m: float) -> np.ndarray:
    """(N, N) graph Laplacian L = Delta - A of the proximity graph (float)."""
    a = adjacency(positions, visibility_m).astype(float)
    return np.diag(a.sum(axis=1)) - a

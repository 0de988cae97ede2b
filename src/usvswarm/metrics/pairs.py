"""Pairwise distances of a recorded swarm, vectorised over time (no loop over instants).

Two methods, chosen by swarm size, give the same numbers:

* up to :data:`BRUTE_MAX_N` vehicles, every pair at every instant of a chunk of instants in
  one numpy expression (O(N^2) per instant, tiny N);
* above, one KD-tree per chunk of instants on the points ``(x, y, k * gap)``, where ``k`` is
  the instant within the chunk and ``gap`` exceeds every distance that can occur inside one
  instant, so neighbours are only ever found within their own instant: O(N log N) per
  instant, O(N * neighbours) pairs.

Chunks bound the memory to a few tens of MB whatever T and N. Distances are
``sqrt(dx * dx + dy * dy)``, the expression the KD-tree evaluates, so both methods agree
bit for bit.
"""

from __future__ import annotations

import numpy as np

#: Largest swarm for which every pair is evaluated directly.
BRUTE_MAX_N = 40
#: Pair distances per chunk of the direct method (memory bound: ~8 bytes each, a few arrays).
_BRUTE_ELEMS = 1 << 20
#: Points per KD-tree chunk (measured at N = 1000: small chunks of unbalanced trees build
#: and query fastest, within ~15 % of one 2-D tree per instant).
_TREE_POINTS = 1 << 14


def _chunks(T: int, per_instant: int, budget: int):
    step = max(1, budget // max(per_instant, 1))
    for k0 in range(0, T, step):
        yield k0, min(k0 + step, T)


def _stacked(p: np.ndarray, extra_m: float = 0.0) -> np.ndarray:
    """(Tc * N, 3) points (x, y, k * gap): instants of the chunk ``p`` (Tc, N, 2) kept apart."""
    Tc, N, _ = p.shape
    flat = p.reshape(-1, 2)
    span = float(np.max(np.ptp(flat, axis=0))) if len(flat) else 0.0
    gap = 1.0 + 2.0 * span + 2.0 * float(extra_m)  # > any distance within one instant
    z = np.repeat(np.arange(Tc, dtype=float) * gap, N)
    return np.column_stack([flat, z])


def _tree(pts: np.ndarray):
    from scipy.spatial import cKDTree

    return cKDTree(pts, balanced_tree=False, compact_nodes=False)


def nearest_neighbour_distances(positions: np.ndarray) -> np.ndarray:
    """(T, N) distance from each vehicle to its nearest other vehicle, m (inf if N < 2)."""
    pos = np.asarray(positions, float)
    T, N, _ = pos.shape
    nn = np.full((T, N), np.inf)
    if N < 2 or T == 0:
        return nn
    if N <= BRUTE_MAX_N:
        for k0, k1 in _chunks(T, N * N, _BRUTE_ELEMS):
            # time as the last, contiguous axis: the minimum over j is elementwise
            x = np.ascontiguousarray(pos[k0:k1, :, 0].T)
            y = np.ascontiguousarray(pos[k0:k1, :, 1].T)
            dx = x[:, None, :] - x[None, :, :]
            dy = y[:, None, :] - y[None, :, :]
            d = np.sqrt(dx * dx + dy * dy)
            d[np.arange(N), np.arange(N)] = np.inf
            nn[k0:k1] = d.min(axis=1).T
        return nn
    for k0, k1 in _chunks(T, N, _TREE_POINTS):
        pts = _stacked(pos[k0:k1])
        d, _ = _tree(pts).query(pts, k=2)
        nn[k0:k1] = d[:, 1].reshape(k1 - k0, N)
    return nn


def _close_pair_keys(pos: np.ndarray, k0: int, k1: int, threshold_m: float) -> np.ndarray:
    """Sorted int64 keys ``k * N^2 + a * N + b`` (a < b) of pairs within the threshold
    (distance <= threshold_m) at instants k0 <= k < k1."""
    T, N, _ = pos.shape
    p = pos[k0:k1]
    if N <= BRUTE_MAX_N:
        a, b = np.triu_indices(N, 1)
        dx = p[:, a, 0] - p[:, b, 0]
        dy = p[:, a, 1] - p[:, b, 1]
        k, q = np.nonzero(np.sqrt(dx * dx + dy * dy) <= threshold_m)
        keys = (k + k0).astype(np.int64) * (N * N) + a[q] * N + b[q]
        return keys  # row-major nonzero: already sorted
    pts = _stacked(p, threshold_m)
    # a slightly larger radius: a superset, then the same test as the direct method
    ij = _tree(pts).query_pairs(threshold_m * (1.0 + 1e-12), output_type="ndarray")
    if len(ij) == 0:
        return np.zeros(0, np.int64)
    i, j = ij[:, 0], ij[:, 1]
    d = pts[i, :2] - pts[j, :2]
    keep = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) <= threshold_m
    i, j = i[keep], j[keep]
    k = i // N
    a = np.minimum(i, j) % N
    b = np.maximum(i, j) % N
    keys = (k + k0).astype(np.int64) * (N * N) + a * N + b
    return np.sort(keys)


def count_pair_entries(positions: np.ndarray, threshold_m: float, *,
                       count_initial: bool = False, rel_tol: float = 0.0) -> int:
    """Times a pair of vehicles comes within ``threshold_m`` (distance <= it): entries.

    A pair counts once per entry, however long it stays close. A pair already within at the
    first sample is an entry only with ``count_initial`` (a swarm that starts at, or inside,
    the threshold has not come closer): it counts again only after it has left. ``rel_tol``
    widens the threshold by that fraction, so that a placement at exactly the threshold, off
    by rounding, is "at" it. Chunks overlap by one instant so that an entry is judged
    against the previous instant wherever the chunk starts.
    """
    pos = np.asarray(positions, float)
    T, N, _ = pos.shape
    if N < 2 or T == 0 or not threshold_m > 0:
        return 0
    threshold_m = float(threshold_m) * (1.0 + float(rel_tol))
    nn2 = N * N
    budget = _BRUTE_ELEMS if N <= BRUTE_MAX_N else _TREE_POINTS
    per = N * (N - 1) // 2 if N <= BRUTE_MAX_N else N
    events = 0
    for k0, k1 in _chunks(T, per, budget):
        lo = max(k0 - 1, 0)
        keys = _close_pair_keys(pos, lo, k1, threshold_m)
        if len(keys) == 0:
            continue
        new = keys[keys >= k0 * nn2]  # instants k0..k1-1
        prev = np.isin(new - nn2, keys, assume_unique=True)
        entry = ~prev
        if k0 == 0 and not count_initial:
            entry &= new >= nn2  # the first instant is the start, not an entry
        events += int(np.count_nonzero(entry))
    return events

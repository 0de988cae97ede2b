"""The padded flat grid the searches run on, their reusable buffers and the path trace.

A (H, W) mask becomes a flat (H+2)*(W+2) uint8 array with a border of blocked cells, so a
kernel steps to a neighbour by adding an offset (``+-1``, ``+-wp``) without bounds checks.
``g``/parent/stamp buffers of one padded size are kept between queries (a query-id stamp
replaces clearing them), at most :data:`_WS_MAX` sizes, behind one lock.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import numba
import numpy as np

__all__ = ["WS_LOCK", "pad_flat", "pad_flat_float", "trace", "workspace"]


def pad_flat(mask: np.ndarray) -> np.ndarray:
    """(H+2)*(W+2) uint8 flat copy of a bool mask with a border of zeros."""
    h, w = mask.shape
    out = np.empty((h + 2, w + 2), dtype=np.uint8)
    out[0] = out[-1] = 0
    out[:, 0] = out[:, -1] = 0
    out[1:-1, 1:-1] = mask.view(np.uint8)
    return out.ravel()


def pad_flat_float(a: np.ndarray) -> np.ndarray:
    """(H+2)*(W+2) float64 flat copy of a (H, W) array with a border of zeros."""
    h, w = a.shape
    out = np.zeros((h + 2, w + 2), dtype=np.float64)
    out[1:-1, 1:-1] = a
    return out.ravel()


@numba.njit(cache=True)
def trace(parent, start, goal, wp):
    """Parent chain goal -> start expanded into every cell, as (K, 2) unpadded [row, col].

    A parent may be several cells away along one of the 8 directions (a jump point); the
    cells in between are filled in.
    """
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


class Workspace:
    """Search buffers for one padded grid size: ``g`` (float64; the octile A* stores its
    exact integer move counts in the same 8 bytes), parent, stamp, the heap (JPS and the
    time-cost A*) and the bucket-list pool (octile A*)."""

    __slots__ = ("g", "parent", "stamp", "heap", "pool", "qid")

    def __init__(self, size: int):
        self.g = np.empty(size, dtype=np.float64)
        idx = np.int32 if size < 2**31 else np.int64  # node indices: int32 unless huge
        self.parent = np.empty(size, dtype=idx)
        self.stamp = np.zeros(size, dtype=np.int32)
        self.heap = np.empty((max(1024, size // 16), 3), dtype=np.float64)
        self.pool = np.empty((max(1024, size // 64), 2), dtype=idx)
        self.qid = 0

    def next_base(self) -> int:
        """Stamp base of a new query: ``base`` = seen, ``base + 1`` = closed."""
        self.qid += 1
        if 2 * self.qid + 1 >= np.iinfo(np.int32).max:
            self.stamp[:] = 0
            self.qid = 1
        return 2 * self.qid


_WORKSPACES: OrderedDict = OrderedDict()
_WS_MAX = 3
#: Held while a query uses a workspace (the buffers are shared between threads).
WS_LOCK = threading.Lock()


def workspace(size: int) -> Workspace:
    """The (least recently used, bounded) workspace of padded size ``size``; hold WS_LOCK."""
    ws = _WORKSPACES.get(size)
    if ws is None:
        ws = Workspace(size)
        _WORKSPACES[size] = ws
        while len(_WORKSPACES) > _WS_MAX:
            _WORKSPACES.popitem(last=False)
    else:
        _WORKSPACES.move_to_end(size)
    return ws

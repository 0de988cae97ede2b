"""Binary min-heap of rows ``[f, g, node]`` for the numba grid searches.

A row comes first if its ``f`` is smaller, or ``f`` is equal and ``g`` larger (among equal
estimates the node nearer the goal is expanded first, so an A* in open water runs down one
optimal path instead of flooding the tie region). Rows are float64; ``node`` is an exact
integer below 2**53. The caller grows the array with :func:`heap_grow` when it is full.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["heap_grow", "heap_pop", "heap_push"]


@numba.njit(cache=True)
def heap_push(heap, n, f, g, node):
    """Insert the row ``[f, g, node]`` into the heap of size ``n``; returns ``n + 1``."""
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
def heap_pop(heap, n):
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
def heap_grow(heap):
    """A copy of ``heap`` with twice the rows."""
    new = np.empty((2 * heap.shape[0], 3), dtype=np.float64)
    new[: heap.shape[0]] = heap
    return new

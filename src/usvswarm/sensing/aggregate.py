"""Eqs. (13)-(17) over perceived neighbours: S_i = sum_j g(x_i - x^_ij), d <= visibility.

The same pair function as :mod:`usvswarm.guidance` (g(y) = -y [alpha - beta /
max(d - 2 eta, eps)], d floored at eps keeping the direction; lost neighbours only repel),
evaluated against where vehicle i believes neighbour j is (``usvswarm.sensing.comm``)
instead of one shared position array. Neighbours i does not know are left out.
"""

from __future__ import annotations

import math

import numba

from usvswarm.params.guidance import SW_ALPHA, SW_BETA, SW_EPS, SW_PAIR_FLOOR, SW_VISIBILITY

GOLDEN_ANGLE_RAD = math.pi * (3.0 - math.sqrt(5.0))


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def pair_term(i, j, dx, dy, alpha, beta, two_eta, eps, cap):
    """g(x_i - x_j) for y = (dx, dy) = x_i - x_j, Eqs. (14), (17), singularities floored."""
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    if d < eps:
        if d2 > 0.0:
            ux = dx / d
            uy = dy / d
        else:  # coincident: a deterministic direction per pair (i along +, j along -)
            t = GOLDEN_ANGLE_RAD * (i + j)
            sgn = 1.0 if i < j else -1.0
            ux = sgn * math.cos(t)
            uy = sgn * math.sin(t)
        dx = eps * ux
        dy = eps * uy
        d = eps
    w = min(alpha - beta / max(d - two_eta, eps), cap)
    return -dx * w, -dy * w


@numba.njit(cache=True, inline="always")
def aggregate_perceived(meas, active, offsets, index, p_pos, p_ok, p_act, swarm_params, out):
    """S_i (N, 2) into ``out`` from the perceived neighbours of each active vehicle."""
    alpha = swarm_params[SW_ALPHA]
    beta = swarm_params[SW_BETA]
    two_eta = swarm_params[SW_PAIR_FLOOR]
    eps = swarm_params[SW_EPS]
    r2 = swarm_params[SW_VISIBILITY] ** 2
    for i in numba.prange(offsets.shape[0] - 1):
        sx = 0.0
        sy = 0.0
        if active[i]:
            for e in range(offsets[i], offsets[i + 1]):
                if not p_ok[e]:
                    continue
                dx = meas[i, 0] - p_pos[e, 0]
                dy = meas[i, 1] - p_pos[e, 1]
                if dx * dx + dy * dy > r2:
                    continue
                cap = math.inf if p_act[e] else 0.0
                gx, gy = pair_term(i, index[e], dx, dy, alpha, beta, two_eta, eps, cap)
                sx += gx
                sy += gy
        out[i, 0] = sx
        out[i, 1] = sy

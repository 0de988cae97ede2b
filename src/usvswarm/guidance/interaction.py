"""Pair interaction of the swarm: g of Eqs. (14), (17), (18), the all-pairs sum and Eq. (16).

Singh et al. (2020) Eqs. (13)-(17) for all N vehicles at once::

    S_i   = sum_{j in N_i} g(x_i - x_j),   N_i = {j != i : ||x_i - x_j|| <= visibility_m}  (13)
    g(y)  = -y [alpha - beta / max(d - 2 eta, eps)],  d = ||y||                           (14),(17)
    u_i^s = k_sat S_i / (1 + ||S_i||)                                                      (16)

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
  spacings) by default; edges are ``d <= R`` (inclusive, every kernel).
* **Inactive (lost) vehicles** are not steered (``S = 0``) but stay obstacles: active
  vehicles get only the repulsive part of their pair term,
  ``-y min(alpha - beta/max(d - 2 eta, eps), 0)`` (repulsion inside 12 m, no attraction).
* **Vectorised sums**: the inner loops are branch-free so LLVM vectorises them (one sqrt
  and one divide per candidate); sums are reassociated (fastmath ``reassoc``; no
  ``nnan``/``ninf``), so the neighbour searches agree to rounding (1e-12), not bit for bit.
  Each vehicle sums its own neighbours (no cross-thread reductions).

The neighbour searches built on these terms: :mod:`usvswarm.guidance.cell_list` and
:mod:`usvswarm.guidance.verlet`; their dispatch: :mod:`usvswarm.guidance.step`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.params.guidance import SW_ALPHA, SW_BETA, SW_EPS, SW_PAIR_FLOOR, SW_VISIBILITY

GOLDEN_ANGLE_RAD = math.pi * (3.0 - math.sqrt(5.0))
# reassociation lets LLVM vectorise the pair sums (fixed order per input: deterministic);
# no 'nnan'/'ninf', so NaN/inf keep IEEE semantics.
_FASTMATH = {"reassoc", "contract", "arcp", "nsz"}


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


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def pair_params(swarm_params):
    """(alpha, beta, 2 eta, R^2, eps, eps^2) of Eqs. (14), (17) from the packed parameters
    (2 eta: ``SW_PAIR_FLOOR``, which the barrier law may raise)."""
    eps = swarm_params[SW_EPS]
    return (swarm_params[SW_ALPHA], swarm_params[SW_BETA], swarm_params[SW_PAIR_FLOOR],
            swarm_params[SW_VISIBILITY] ** 2, eps, eps * eps)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def g_weight(d2, cap, alpha, beta, two_eta, r2, eps, eps2):
    """w of the pair term g(y) = -y w (Eqs. 14, 17) at |y|^2 = d2: alpha - beta / max(d -
    2 eta, eps) capped at ``cap`` for eps <= d <= R, else 0 (branch-free: the sums over
    candidates that call it vectorise)."""
    d = math.sqrt(d2)
    w = min(alpha - beta / max(d - two_eta, eps), cap)
    return w if ((d2 <= r2) & (d2 >= eps2)) else 0.0


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def coincident_or_zero(i, j, dx, dy, cap, alpha, beta, two_eta, eps, eps2):
    """:func:`_coincident_term` of the pair (i, j) if d < eps, else (0, 0)."""
    d2 = dx * dx + dy * dy
    if d2 < eps2:
        return _coincident_term(i, j, dx, dy, d2, cap, alpha, beta, two_eta, eps)
    return 0.0, 0.0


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
        w = g_weight(d2, caps[m], alpha, beta, two_eta, r2, eps, eps2)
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
        if m != k:
            gx, gy = coincident_or_zero(i, ids[m], xi - xs[m], yi - ys[m], caps[m], alpha, beta,
                                        two_eta, eps, eps2)
            sx += gx
            sy += gy
    return sx, sy


@numba.njit(cache=True, inline="always")
def interaction_sum_all_pairs(positions, active, swarm_params, out):
    """Exact O(N^2) S_i = sum_j g(x_i - x_j) of Eqs. (13), (14), (17) into ``out`` (N, 2).

    Reference kernel. Inactive vehicles get S = 0; inactive neighbours only repel.
    """
    alpha, beta, two_eta, r2, eps, eps2 = pair_params(swarm_params)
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


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _saturate(sx, sy, k_sat):
    """Eq. (16) for one vehicle: k_sat S / (1 + ||S||)."""
    f = k_sat / (1.0 + math.sqrt(sx * sx + sy * sy))
    return f * sx, f * sy


@numba.njit(cache=True, inline="always")
def saturate_kernel(s, k_sat, out):
    """Eq. (16): out_i = k_sat S_i / (1 + ||S_i||), so ||out_i|| < k_sat."""
    for i in numba.prange(s.shape[0]):
        out[i, 0], out[i, 1] = _saturate(s[i, 0], s[i, 1], k_sat)


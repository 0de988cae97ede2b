"""Ship hull and ship domain ellipses, and the per-vehicle last-resort domain repulsion.

* Hull: the ellipse with semi-axes L/2 (along the course) and B/2 (across), centred on
  the ship's position.
* Domain: Fujii & Tanaka (1971), "Traffic capacity", J. Navigation 24(4): the area other
  ships keep clear of is an ellipse of 8 L by 3.2 L, i.e. semi-axes ``a = 4 L`` along the
  course and ``b = 1.6 L`` across, centred on the ship (factors configurable in
  ``[traffic]``; Coldwell 1983 and Goodwin 1975 give off-centre variants). The domain never
  shrinks below the hull. A ship at rest (moored, anchored: speed < 0.2 m/s) has no
  published domain; we use its hull grown by half a length on every side (semi-axes
  ``L``, ``B/2 + L/2``), so the swarm may pass a moored ferry at a pontoon.

Distances are expressed in the ship frame (x along the course, y to port). The *normalised
elliptic distance* of a point is ``e = sqrt((x/a)^2 + (y/b)^2)`` (< 1 inside).

Last-resort term (outside the saturation, like the shore term of
:mod:`usvswarm.guidance.swarm`): for a vehicle inside a domain (e < 1), the component of
its velocity reference towards the ship is removed and ``gain (1 - e) D`` is added along
the outward normal of the ellipse level set through the vehicle, ``D = b`` (m/s for gain
1/s): zero on the domain boundary, growing to ``gain b`` at the ship. The reference speed
is then clipped to [speed_min, speed_max] again.
"""

from __future__ import annotations

import math

import numba
import numpy as np


def domain_axes(length_m, beam_m, length_factor: float = 4.0, beam_factor: float = 1.6):
    """Semi-axes (a, b) of the ship domain, m (Fujii & Tanaka 1971: 4 L and 1.6 L)."""
    L = np.asarray(length_m, float)
    B = np.asarray(beam_m, float)
    return np.maximum(length_factor * L, 0.5 * L), np.maximum(beam_factor * L, 0.5 * B)


REST_SPEED_MPS = 0.2


def domain_table(length_m, beam_m, length_factor: float = 4.0, beam_factor: float = 1.6):
    """(S, 4) [a, b, a_rest, b_rest]: domain semi-axes under way and at rest, m."""
    L = np.asarray(length_m, float).reshape(-1)
    B = np.asarray(beam_m, float).reshape(-1)
    a, b = domain_axes(L, B, length_factor, beam_factor)
    return np.ascontiguousarray(np.column_stack([a, b, L, 0.5 * B + 0.5 * L]))


def axes_for(table, speed_mps):
    """Domain semi-axes (a, b) for ships of ``table`` (S, 4) at speeds (..., S)."""
    sp = np.asarray(speed_mps, float)
    rest = sp < REST_SPEED_MPS
    return (np.where(rest, table[:, 2], table[:, 0]), np.where(rest, table[:, 3], table[:, 1]))


def to_ship_frame(points, ship_xy, ship_course):
    """Points (..., 2) in the frames of ships (x along the course, y to port)."""
    d = np.asarray(points, float) - np.asarray(ship_xy, float)
    c = np.cos(ship_course)
    s = np.sin(ship_course)
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def elliptic_distance(local, a, b):
    """Normalised elliptic distance sqrt((x/a)^2 + (y/b)^2) of ship-frame points."""
    return np.hypot(local[..., 0] / a, local[..., 1] / b)


def ellipse_distance(local, a, b, iterations: int = 48):
    """Euclidean distance (m) from ship-frame points (..., 2) to the ellipse (a, b) boundary
    region: 0 inside, else the distance to the boundary (Eberly's root finding, bisection).
    """
    x = np.abs(np.asarray(local[..., 0], float))
    y = np.abs(np.asarray(local[..., 1], float))
    a = np.broadcast_to(np.asarray(a, float), x.shape)
    b = np.broadcast_to(np.asarray(b, float), x.shape)
    # make a >= b by swapping axes where needed
    swap = b > a
    x, y = np.where(swap, y, x), np.where(swap, x, y)
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    inside = (x / a) ** 2 + (y / b) ** 2 <= 1.0
    # F(t) = (a x/(t + a^2))^2 + (b y/(t + b^2))^2 - 1 = 0 on t >= -b^2 (outside: t > 0)
    lo = np.zeros_like(x)
    hi = np.maximum(a * x, b * y) + 1.0
    hi = np.maximum(hi, np.hypot(a * x, b * y))
    for _ in range(iterations):
        t = 0.5 * (lo + hi)
        f = (a * x / (t + a * a)) ** 2 + (b * y / (t + b * b)) ** 2 - 1.0
        lo = np.where(f > 0, t, lo)
        hi = np.where(f > 0, hi, t)
    t = 0.5 * (lo + hi)
    px = a * a * x / (t + a * a)
    py = b * b * y / (t + b * b)
    d = np.hypot(x - px, y - py)
    return np.where(inside, 0.0, d)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _repel_one(x, y, ships_row, dom, gain):
    """Sum over ships of the domain repulsion at (x, y): (fx, fy, inside_any, nx, ny)."""
    fx = 0.0
    fy = 0.0
    nx = 0.0
    ny = 0.0
    worst = 1.0
    for k in range(ships_row.shape[0]):
        sx = ships_row[k, 0]
        if not math.isfinite(sx):
            continue
        rest = ships_row[k, 3] < REST_SPEED_MPS
        a = dom[k, 2] if rest else dom[k, 0]
        b = dom[k, 3] if rest else dom[k, 1]
        dx = x - sx
        dy = y - ships_row[k, 1]
        r_out = max(a, b)
        if dx * dx + dy * dy >= r_out * r_out:  # outside the bounding circle: no trig
            continue
        c = math.cos(ships_row[k, 2])
        s = math.sin(ships_row[k, 2])
        lx = c * dx + s * dy
        ly = -s * dx + c * dy
        e = math.sqrt((lx / a) ** 2 + (ly / b) ** 2)
        if e >= 1.0:
            continue
        # outward normal of the level set (gradient of (x/a)^2 + (y/b)^2), map frame
        gx = lx / (a * a)
        gy = ly / (b * b)
        g = math.sqrt(gx * gx + gy * gy)
        if g > 0.0:
            gx /= g
            gy /= g
        else:
            gx = 0.0
            gy = 1.0  # at the centre: to port
        mx = c * gx - s * gy
        my = s * gx + c * gy
        mag = gain * (1.0 - e) * b
        fx += mag * mx
        fy += mag * my
        if e < worst:
            worst = e
            nx = mx
            ny = my
    return fx, fy, worst < 1.0, nx, ny


@numba.njit(cache=True, inline="always")
def ship_repulsion_kernel(positions, active, ships_row, dom, gain, vmin, vmax, speed_ref,
                          heading_ref, flag):
    """Last-resort ship-domain term on the references of every active vehicle (in place).

    ``ships_row`` (S, 4) ship states (NaN = absent), ``dom`` (S, 4) :func:`domain_table`;
    ``flag`` (N,) bool set where a vehicle is inside a domain.
    """
    for i in numba.prange(positions.shape[0]):
        flag[i] = False
        if not active[i]:
            continue
        fx, fy, inside, nx, ny = _repel_one(positions[i, 0], positions[i, 1], ships_row, dom, gain)
        if not inside:
            continue
        flag[i] = True
        sp = speed_ref[i]
        wx = sp * math.cos(heading_ref[i])
        wy = sp * math.sin(heading_ref[i])
        toward = wx * nx + wy * ny
        if toward < 0.0:  # remove the shipward component
            wx -= toward * nx
            wy -= toward * ny
        wx += fx
        wy += fy
        sp = math.sqrt(wx * wx + wy * wy)
        if sp > 1e-9:
            heading_ref[i] = math.atan2(wy, wx)
        speed_ref[i] = min(max(sp, vmin), vmax)


def ship_repulsion(positions, ship_states, domain_ab, gain=1.0, speed_ref=None, heading_ref=None,
                   speed_min_mps=0.2, speed_max_mps=1.5, active=None):
    """Python front of :func:`ship_repulsion_kernel`: returns (speed_ref, heading_ref, inside).

    ``domain_ab`` (S, 4) as from :func:`domain_table`."""
    p = np.ascontiguousarray(positions, float).reshape(-1, 2)
    n = p.shape[0]
    sr = np.zeros(n) if speed_ref is None else np.array(speed_ref, float)
    hr = np.zeros(n) if heading_ref is None else np.array(heading_ref, float)
    act = np.ones(n, np.bool_) if active is None else np.asarray(active, np.bool_)
    flag = np.zeros(n, np.bool_)
    ship_repulsion_kernel(p, act, np.ascontiguousarray(ship_states, float).reshape(-1, 4),
                          np.ascontiguousarray(domain_ab, float).reshape(-1, 4), float(gain),
                          float(speed_min_mps), float(speed_max_mps), sr, hr, flag)
    return sr, hr, flag

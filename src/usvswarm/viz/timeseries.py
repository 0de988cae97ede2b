"""Time-series figures of a run: reference speeds, speed/heading tracking, path-following errors.

Control quantities are drawn while a vehicle responds (``SimResult.while_active``), the one
rule of :mod:`usvswarm.metrics.series`.
"""

from __future__ import annotations

import numpy as np

from usvswarm.geometry import wrap_angle
from usvswarm.viz.canvas import (
    LARGE_N,
    SPEED_MAX_MPS,
    SPEED_MIN_MPS,
    check_result,
    draw_lines,
    new_figure,
    pick_vehicles,
    time_stride,
    vehicle_colors,
)


def masked(result, values) -> np.ndarray:
    """``values`` (T, N) as floats, NaN where the vehicle no longer responds (the one rule
    for control quantities, ``SimResult.while_active``)."""
    return result.while_active(values)


def _nanmedian_rows(a: np.ndarray) -> np.ndarray:
    """Median over vehicles at each instant, for the summary line of a large swarm."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(a, axis=1)


# -- reference speeds (paper Figs. 13 / 16) -------------------------------------------------
def plot_speed_refs(result, speed_min_mps: float = SPEED_MIN_MPS,
                    speed_max_mps: float = SPEED_MAX_MPS, *, figsize=(7.5, 4.0),
                    dpi: float = 100.0):
    """Reference speed ||x_i'|| of each vehicle vs time with the [0.2, 1.5] m/s bounds."""
    import matplotlib

    T, N = check_result(result)
    t = np.asarray(result.t, float)
    v = masked(result, result.speed_ref)
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    if N > LARGE_N:
        idx = time_stride(T, 1000)
        draw_lines(ax, t[idx], v[idx], cmap=matplotlib.colormaps["viridis"], lw=0.3, alpha=0.15)
        med = _nanmedian_rows(v[idx])
        ax.plot(t[idx], med, color="k", lw=1.2, label=f"median over {N} vehicles")
    else:
        for i, c in enumerate(vehicle_colors(N)):
            ax.plot(t, v[:, i], color=c, lw=0.9, label=f"USV {i + 1}")
    ax.axhline(speed_min_mps, color="tab:red", ls="--", lw=1.0,
               label=f"bounds [{speed_min_mps:g}, {speed_max_mps:g}] m/s")
    ax.axhline(speed_max_mps, color="tab:red", ls="--", lw=1.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("reference speed (m/s)")
    ax.set_ylim(0.0, max(speed_max_mps * 1.15, float(np.nanmax(v)) * 1.05
                         if np.isfinite(v).any() else speed_max_mps * 1.15))
    ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    ax.legend(loc="upper right", fontsize=7, ncol=2 if N > 6 else 1)
    ax.set_title(f"Reference speed per vehicle, N = {N} (cf. paper Fig. 13 / Fig. 16)",
                 fontsize=10)
    return fig


# -- speed and heading tracking (paper Figs. 14 / 17) ---------------------------------------
wrap_pi = wrap_angle  #: angle(s) wrapped to [-pi, pi) (usvswarm.geometry)


def unwrap_pair(actual, reference):
    """Unwrap ``actual`` along axis 0; put ``reference`` on the same branch (rad).

    The reference is drawn as ``actual + wrap(reference - actual)``, so the plotted gap is
    the true tracking error and neither curve jumps by 360 deg.
    """
    act = np.asarray(actual, float)
    ref = np.asarray(reference, float)
    good = np.isfinite(act)
    act_u = np.full(act.shape, np.nan)
    if good.any():
        act_u[good] = np.unwrap(act[good])
    return act_u, act_u + wrap_pi(ref - act_u)


def plot_tracking(result, max_vehicles: int = 4, *, figsize=None, dpi: float = 100.0):
    """Actual vs reference surge speed and heading per vehicle (paper Figs. 14/17).

    All vehicles up to ``max_vehicles``; otherwise ``max_vehicles`` spread over the swarm,
    as the title says. Actual in blue, reference in red, as in the paper.
    """
    T, N = check_result(result)
    vis = pick_vehicles(N, max(int(max_vehicles), 1))
    t = np.asarray(result.t, float)
    u = masked(result, result.speeds)
    u_ref = masked(result, result.speed_ref)
    psi = masked(result, result.headings)
    psi_ref = masked(result, result.heading_ref)
    rows = len(vis)
    fig = new_figure(figsize or (9.0, 1.0 + 1.7 * rows), dpi)
    axes = fig.subplots(rows, 2, sharex=True, squeeze=False)
    for r, i in enumerate(vis):
        a_u, a_psi = axes[r]
        a_u.plot(t, u[:, i], color="tab:blue", lw=0.9, label="actual")
        a_u.plot(t, u_ref[:, i], color="tab:red", lw=0.8, alpha=0.8, label="reference")
        a_u.set_ylabel(f"u_{i + 1} (m/s)")
        act, ref = unwrap_pair(psi[:, i], psi_ref[:, i])
        a_psi.plot(t, np.degrees(act), color="tab:blue", lw=0.9, label="actual")
        a_psi.plot(t, np.degrees(ref), color="tab:red", lw=0.8, alpha=0.8, label="reference")
        a_psi.set_ylabel(f"psi_{i + 1} (deg)")
        if r == 0:
            a_u.legend(loc="upper right", fontsize=7)
            a_u.set_title("surge speed", fontsize=9)
            a_psi.set_title("heading (unwrapped)", fontsize=9)
    for a in axes[-1]:
        a.set_xlabel("time (s)")
    if N > len(vis):
        shown = ", ".join(str(i + 1) for i in vis)
        sub = f"showing {len(vis)} of N = {N} vehicles (USV {shown})"
    else:
        sub = f"N = {N}"
    fig.suptitle(f"Speed and heading tracking, {sub} (cf. paper Fig. 14 / Fig. 17)",
                 fontsize=10)
    return fig


# -- path-following errors (Eq. 8) -----------------------------------------------------------
def plot_cross_track(result, *, figsize=(7.5, 4.5), dpi: float = 100.0):
    """Barycentre cross-track error nu and along-track error rho vs time (Eq. 8 errors)."""
    t = np.asarray(result.t, float)
    nu = np.asarray(result.cross_track_m, float)
    rho = np.asarray(result.along_track_m, float)
    fig = new_figure(figsize, dpi)
    a_nu, a_rho = fig.subplots(2, 1, sharex=True)
    a_nu.plot(t, nu, color="tab:blue", lw=1.0, label="nu (left of path positive)")
    a_nu.axhline(0.0, color="0.5", lw=0.6)
    a_nu.set_ylabel("cross-track nu (m)")
    a_nu.legend(loc="upper right", fontsize=7)
    a_rho.plot(t, rho, color="tab:green", lw=1.0, label="rho (along the path tangent)")
    a_rho.axhline(0.0, color="0.5", lw=0.6)
    a_rho.set_ylabel("along-track rho (m)")
    a_rho.set_xlabel("time (s)")
    a_rho.legend(loc="upper right", fontsize=7)
    final = f"final |nu| = {abs(nu[-1]):.2f} m" if len(nu) and np.isfinite(nu[-1]) else ""
    a_nu.set_title(f"Barycentre path-following errors in the VT frame (Eq. 8) {final}",
                   fontsize=10)
    return fig

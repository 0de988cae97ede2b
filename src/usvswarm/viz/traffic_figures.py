"""Ship drawing and traffic figures (distance to each ship, encounter timeline).

Reads ``SimResult.extras["traffic"]`` (:class:`usvswarm.traffic.record.TrafficRecord`);
every function is a no-op (or returns nothing) for a run without ships.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SHIP_COLORS = ("darkred", "saddlebrown", "darkolivegreen", "teal", "indigo", "dimgray")
ENCOUNTER_COLORS = {
    "head-on": "tab:red", "crossing-give-way": "tab:orange", "crossing-stand-on": "tab:green",
    "overtaking": "tab:purple", "overtaken": "tab:blue", "static": "0.5", "none": "0.8",
}


def _record(result):
    return getattr(result, "extras", {}).get("traffic") if result is not None else None


def _color(s: int):
    return SHIP_COLORS[s % len(SHIP_COLORS)]


def _ellipses(rec, s: int, k: int):
    """(hull, domain) matplotlib Ellipse patches of ship s at sample k (None if absent)."""
    from matplotlib.patches import Ellipse

    from usvswarm.traffic.domain import axes_for

    x, y, c, v = rec.states[k, s]
    if not np.isfinite(x):
        return None, None
    ang = np.degrees(c)
    a, b = axes_for(rec.domain_ab_m[s:s + 1], np.array([v]))
    hull = Ellipse((x, y), rec.lengths_m[s], rec.beams_m[s], angle=ang, facecolor=_color(s),
                   edgecolor="k", lw=0.6, zorder=8, alpha=0.9)
    dom = Ellipse((x, y), 2 * a[0], 2 * b[0], angle=ang, fill=False, edgecolor=_color(s),
                  lw=0.8, ls=":", zorder=8)
    return hull, dom


def draw_ships(ax, result, idx=(), tracks: bool = True, label: bool = True) -> list:
    """Ship tracks (thin lines) and hull + domain ellipses at sample indices ``idx``."""
    rec = _record(result)
    if rec is None or rec.n_ships == 0:
        return []
    artists = []
    for s in range(rec.n_ships):
        if tracks:
            xy = rec.states[:, s, 0:2]
            (ln,) = ax.plot(xy[:, 0], xy[:, 1], "-.", color=_color(s), lw=0.8, alpha=0.7,
                            label=f"ship {rec.names[s]}" if label else None, zorder=4)
            artists.append(ln)
        for k in idx:
            hull, dom = _ellipses(rec, s, int(k))
            if hull is not None:
                ax.add_patch(dom)
                ax.add_patch(hull)
                artists += [hull, dom]
    return artists


class ShipLayer:
    """Moving ship ellipses for an animation: ``update(k)`` places them at sample k."""

    def __init__(self, ax, result):
        from matplotlib.patches import Ellipse

        self.rec = _record(result)
        self.artists = []
        if self.rec is None:
            return
        draw_ships(ax, result, (), tracks=True, label=False)
        for s in range(self.rec.n_ships):
            hull = Ellipse((np.nan, np.nan), self.rec.lengths_m[s], self.rec.beams_m[s],
                           facecolor=_color(s), edgecolor="k", lw=0.6, zorder=8)
            dom = Ellipse((np.nan, np.nan), 1.0, 1.0, fill=False, edgecolor=_color(s), lw=0.8,
                          ls=":", zorder=8)
            ax.add_patch(hull)
            ax.add_patch(dom)
            self.artists += [hull, dom]

    def update(self, k: int) -> list:
        from usvswarm.traffic.domain import axes_for

        if self.rec is None:
            return []
        for s in range(self.rec.n_ships):
            hull, dom = self.artists[2 * s], self.artists[2 * s + 1]
            x, y, c, v = self.rec.states[k, s]
            a, b = axes_for(self.rec.domain_ab_m[s:s + 1], np.array([v]))
            for p in (hull, dom):
                p.set_center((x, y))
                p.set_angle(np.degrees(c) if np.isfinite(c) else 0.0)
            dom.set_width(2 * a[0])
            dom.set_height(2 * b[0])
        return self.artists


def plot_ship_distance(result, metrics=None, *, figsize=(7.5, 4.0), dpi: float = 100.0):
    """Distance from each ship's hull to the nearest USV over time, with its domain."""
    from usvswarm.traffic.metrics import ship_distance_series
    from usvswarm.viz.canvas import new_figure

    rec = _record(result)
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    t = np.asarray(result.t, float)
    dist, abeam, ahead = ship_distance_series(result)
    for s in range(rec.n_ships):
        name = rec.names[s]
        ax.plot(t, dist[:, s], color=_color(s), lw=1.0, label=f"{name}: hull to nearest USV")
        # the domain's extent abeam and ahead (hull-to-boundary), for scale
        ax.plot(t, abeam[:, s], color=_color(s), lw=0.8, ls=":", label=f"{name}: domain abeam")
        ax.plot(t, ahead[:, s], color=_color(s), lw=0.6, ls="--", label=f"{name}: domain ahead")
    ax.set_yscale("symlog", linthresh=10.0)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance (m)")
    md = (metrics or {}).get("min_ship_distance_m")
    ax.set_title(f"Distance to each ship (min {md:.1f} m)" if md is not None
                 else "Distance to each ship", fontsize=10)
    ax.legend(loc="upper right", fontsize=6)
    return fig


def plot_encounter_timeline(result, metrics=None, *, figsize=(7.5, 3.5), dpi: float = 100.0):
    """Encounters per ship as bars (type colour, first action marked) and the decisions."""
    from usvswarm.viz.canvas import new_figure

    rec = _record(result)
    metrics = metrics or {}
    if "ships" not in metrics:
        from usvswarm.traffic.metrics import traffic_metrics

        metrics = traffic_metrics(result)
    fig = new_figure(figsize, dpi)
    ax, axd = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    seen = set()
    for s, ship in enumerate(metrics["ships"]):
        for e in ship["encounters"]:
            lab = e["type"] if e["type"] not in seen else None
            seen.add(e["type"])
            ax.barh(s, e["end_s"] - e["start_s"] + 1e-3, left=e["start_s"], height=0.6,
                    color=ENCOUNTER_COLORS.get(e["type"], "0.5"), label=lab,
                    edgecolor="k" if e["compliant"] else "red", lw=0.6 if e["compliant"] else 1.6)
            if e["first_action_s"] is not None:
                ax.plot(e["first_action_s"], s, "k|", ms=12)
    ax.set_yticks(range(len(metrics["ships"])), [sh["name"] for sh in metrics["ships"]], fontsize=7)
    ax.set_ylim(-0.8, max(len(metrics["ships"]), 1) - 0.2)
    if seen:
        ax.legend(loc="upper right", fontsize=6, ncol=3)
    ax.set_title("Encounters (bar: type; red edge: not compliant; |: first action)", fontsize=10)
    if len(rec.decision_t):
        axd.step(rec.decision_t, rec.decision_offset_deg, where="post", color="tab:blue",
                 lw=1.0, label="course offset (deg, + starboard)")
        axd.set_ylabel("offset (deg)", fontsize=8)
        ax2 = axd.twinx()
        ax2.step(rec.decision_t, rec.decision_speed_factor, where="post", color="tab:red",
                 lw=1.0, label="speed factor")
        ax2.set_ylim(-0.05, 1.55)
        ax2.set_ylabel("speed factor", fontsize=8)
    else:
        axd.text(0.5, 0.5, "COLREGs off (the paper's law): no decisions", ha="center",
                 va="center", transform=axd.transAxes, fontsize=8)
    axd.set_xlabel("time (s)")
    return fig


def make_traffic_figures(result, metrics, fig_dir, dpi: float = 110.0) -> dict[str, Path]:
    """ship_distance.png and encounters.png of a run with ships ({} without)."""
    from usvswarm.viz.canvas import close_figure, save_figure

    rec = _record(result)
    if rec is None or rec.n_ships == 0:
        return {}
    out = {}
    for name, make in (("ship_distance", plot_ship_distance),
                       ("encounters", plot_encounter_timeline)):
        fig = make(result, metrics, dpi=dpi)
        try:
            out[name] = save_figure(fig, Path(fig_dir) / f"{name}.png")
        finally:
            close_figure(fig)
    return out

"""Figures and the self-contained HTML summary of a Monte-Carlo sweep (``usvswarm sweep``).

Inputs are the sweep's rows as a pandas DataFrame (:func:`usvswarm.sweep.load_runs`). A run
is a *success* when it arrived with no collision and no grounding; a run that raised counts
as a failure. Proportions carry Wilson 95 % score intervals, means Student-t 95 % intervals.
matplotlib is imported lazily and draws on the Agg canvas (no screen needed).
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np

from usvswarm.viz.report import png_data_uri

#: Caption of each summary figure (key = file stem without the axis name).
CAPTIONS = {
    "success": "Success rate (arrived, no collision, no grounding; a failed run counts as a "
    "failure) with Wilson 95 % confidence intervals",
    "distributions": "Distributions over the runs of the minimum pairwise separation and of "
    "the minimum distance to the shore",
    "xte_vs_n": "Barycentre RMS cross-track error against the number of vehicles: mean and "
    "Student-t 95 % confidence interval over the runs",
}


def axis_key_columns(axis: str) -> list[str]:
    """Row columns holding an axis' value (``offset_m`` is two columns)."""
    return ["offset_along_m", "offset_across_m"] if axis == "offset_m" else [axis]


def axis_groups(df, axis: str) -> list[tuple[str, object, object]]:
    """[(label, x value or None, sub-frame)] of the rows grouped by an axis, in value order."""
    cols = axis_key_columns(axis)
    if any(c not in df.columns for c in cols):
        return []
    out = []
    for key, sub in df.groupby(cols if len(cols) > 1 else cols[0], sort=True, dropna=False):
        if len(cols) > 1:
            label = "(" + ", ".join(f"{float(k):g}" for k in key) + ")"
            x = None
        else:
            key = key[0] if isinstance(key, tuple) else key
            try:
                x = float(key)
                label = f"{x:g}"
            except (TypeError, ValueError):
                x, label = None, str(key)
        out.append((label, x, sub))
    return out


def success_table(df, axis: str) -> list[dict]:
    """Per axis value: runs, successes, rate and its Wilson 95 % interval."""
    from usvswarm.sweep import wilson_interval

    rows = []
    for label, x, sub in axis_groups(df, axis):
        n = len(sub)
        k = int(_success(sub).sum())
        lo, hi = wilson_interval(k, n)
        rows.append({"value": label, "x": x, "runs": n, "successes": k,
                     "rate": k / n if n else math.nan, "lo": float(lo), "hi": float(hi)})
    return rows


def _success(df) -> np.ndarray:
    if "success" not in df.columns:
        return np.zeros(len(df), bool)
    return df["success"].fillna(False).astype(bool).to_numpy()


def _new_figure(figsize):
    from usvswarm.viz.figures import new_figure

    return new_figure(figsize=figsize)


def plot_success_vs_axis(df, axis: str):
    """Success rate against one axis with Wilson 95 % intervals (a Figure)."""
    rows = success_table(df, axis)
    fig = _new_figure((6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    numeric = rows and all(r["x"] is not None for r in rows) and len(rows) > 1
    xs = np.array([r["x"] for r in rows], float) if numeric else np.arange(len(rows), dtype=float)
    rate = np.array([r["rate"] for r in rows], float)
    lo = np.array([r["lo"] for r in rows], float)
    hi = np.array([r["hi"] for r in rows], float)
    yerr = np.clip([rate - lo, hi - rate], 0.0, None)  # rounding at k = 0 or k = n
    ax.errorbar(xs, rate, yerr=yerr, fmt="o-", capsize=4, color="tab:blue",
                label="success rate, Wilson 95 % CI")
    for x, r in zip(xs, rows):
        ax.annotate(f"{r['successes']}/{r['runs']}", (x, r["rate"]), textcoords="offset points",
                    xytext=(4, 6), fontsize=8, color="0.3")
    if not numeric:
        ax.set_xticks(xs, [r["value"] for r in rows])
    ax.set_ylim(-0.05, 1.08)
    ax.set_xlabel("" if axis.startswith("_") else axis)
    ax.set_ylabel("success rate")
    ax.set_title("Success rate" if axis.startswith("_") else f"Success rate vs {axis}")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    return fig


def _group_axis(df, axes: list[str]) -> str | None:
    if "n_vehicles" in df.columns and df["n_vehicles"].nunique() > 1:
        return "n_vehicles"
    for a in axes:
        if all(c in df.columns for c in axis_key_columns(a)):
            return a
    return None


def plot_distributions(df, axes: list[str] = ()):
    """Box plots of min separation and min shore distance, grouped by one axis (a Figure)."""
    fig = _new_figure((10.0, 4.0))
    group = _group_axis(df, list(axes))
    groups = axis_groups(df, group) if group else [("all runs", None, df)]
    for j, (col, title, ylabel) in enumerate([
            ("min_separation_m", "Minimum pairwise separation", "min separation (m)"),
            ("min_shore_distance_m", "Minimum distance to the shore", "min shore distance (m)")]):
        ax = fig.add_subplot(1, 2, j + 1)
        data, labels = [], []
        for label, _, sub in groups:
            v = sub[col].to_numpy(float) if col in sub.columns else np.array([])
            v = v[np.isfinite(v)]
            data.append(v if v.size else np.array([np.nan]))
            labels.append(label)
        ax.boxplot(data, showmeans=True, showfliers=False)
        ax.set_xticks(np.arange(1, len(labels) + 1), labels)
        rng = np.random.default_rng(0)  # jitter of the points only
        for i, v in enumerate(data):
            ax.plot(i + 1 + rng.uniform(-0.12, 0.12, v.size), v, ".", color="tab:blue",
                    alpha=0.4, ms=4)
        ax.set_xlabel(group or "")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    return fig


def xte_table(df) -> list[dict]:
    """Per number of vehicles: mean barycentre RMS cross-track error and its t 95 % CI."""
    from usvswarm.sweep import mean_ci

    if "centroid_xte_rms_m" not in df.columns or "n_vehicles" not in df.columns:
        return []
    rows = []
    for n, sub in df.groupby("n_vehicles", sort=True):
        v = sub["centroid_xte_rms_m"].to_numpy(float)
        m, lo, hi = mean_ci(v)
        rows.append({"n_vehicles": float(n), "runs": int(np.isfinite(v).sum()), "mean": m,
                     "lo": lo, "hi": hi})
    return rows


def plot_xte_vs_n(df):
    """Barycentre RMS cross-track error vs number of vehicles, mean +- t 95 % CI (a Figure)."""
    rows = xte_table(df)
    fig = _new_figure((6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    if rows:
        n = np.array([r["n_vehicles"] for r in rows])
        m = np.array([r["mean"] for r in rows])
        lo = np.array([r["lo"] for r in rows])
        hi = np.array([r["hi"] for r in rows])
        has_ci = np.isfinite(lo) & np.isfinite(hi)
        ax.plot(n, m, "o-", color="tab:red", label="mean")
        if has_ci.any():
            yerr = np.clip([(m - lo)[has_ci], (hi - m)[has_ci]], 0.0, None)
            ax.errorbar(n[has_ci], m[has_ci], yerr=yerr,
                        fmt="none", capsize=4, color="tab:red", label="Student-t 95 % CI")
        for g in df.groupby("n_vehicles"):
            v = g[1]["centroid_xte_rms_m"].to_numpy(float)
            ax.plot(np.full(v.size, float(g[0])), v, ".", color="0.5", alpha=0.5, ms=4)
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no finished runs", transform=ax.transAxes, ha="center")
    ax.set_xlabel("number of vehicles")
    ax.set_ylabel("barycentre cross-track error, RMS (m)")
    ax.set_title("Barycentre cross-track error vs swarm size")
    ax.grid(alpha=0.3)
    return fig


def make_sweep_figures(df, axes: list[str], out_dir) -> dict[str, Path]:
    """Write ``out_dir/figures/*.png``; returns {name: path} in display order."""
    from usvswarm.viz.figures import close_figure, save_figure

    figdir = Path(out_dir) / "figures"
    figs: dict[str, Path] = {}
    # an axis with a single value is a constant of the sweep: tabled, not plotted
    axes = [a for a in axes if len(axis_groups(df, a)) > 1]
    for axis in axes:
        fig = plot_success_vs_axis(df, axis)
        figs[f"success_{axis}"] = save_figure(fig, figdir / f"success_{axis}.png")
        close_figure(fig)
    if not axes:
        fig = plot_success_vs_axis(df.assign(_all="all runs"), "_all")
        figs["success"] = save_figure(fig, figdir / "success.png")
        close_figure(fig)
    for name, make in (("distributions", lambda: plot_distributions(df, axes)),
                       ("xte_vs_n", lambda: plot_xte_vs_n(df))):
        fig = make()
        figs[name] = save_figure(fig, figdir / f"{name}.png")
        close_figure(fig)
    return figs


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:2em auto;
max-width:1100px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.5em}h2{font-size:1.15em;border-bottom:1px solid #ccc;margin-top:1.6em}
table{border-collapse:collapse;font-size:.9em;margin:.5em 0}th,td{border:1px solid #ccc;
padding:.25em .6em;text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
th{background:#f0f3f6}pre{background:#f6f8fa;border:1px solid #ddd;padding:.8em;overflow:auto}
figure{margin:1.2em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#444}.meta{color:#666;font-size:.85em}
"""


def _table(header: list[str], rows: list[list]) -> str:
    esc = html.escape
    out = ["<table>", "<tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>"]
    for r in rows:
        cells = []
        for v in r:
            num = isinstance(v, (int, float)) and not isinstance(v, bool)
            text = (f"{v:.4g}" if isinstance(v, float) else str(v))
            cells.append(f'<td class="num">{esc(text)}</td>' if num else f"<td>{esc(text)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _pct(p: float) -> str:
    return "n/a" if not math.isfinite(p) else f"{100 * p:.0f} %"


def render_sweep_summary(df, axes: list[str], figures: dict[str, Path], sweep_toml: str,
                         title: str) -> str:
    """The summary page as a string: overview, success per axis, figures, errors, sweep file."""
    from usvswarm.sweep import wilson_interval

    esc = html.escape
    n = len(df)
    ok = int((df["status"] == "ok").sum()) if "status" in df.columns else 0
    k = int(_success(df).sum())
    lo, hi = wilson_interval(k, n)
    wall = df["wall_time_s"].to_numpy(float) if "wall_time_s" in df.columns else np.array([])
    wall = wall[np.isfinite(wall)]
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{esc(title)}</h1>",
             '<p class="meta">Monte-Carlo sweep of double-layered USV swarm guidance after '
             "Singh et al. (2020), J. Mar. Sci. Eng. 8(9), 624. Success = arrived with no "
             "collision and no grounding (a failed run counts as a failure).</p>",
             "<h2>Overview</h2>",
             _table(["quantity", "value"], [
                 ["runs", n], ["finished ok", ok], ["failed (error)", n - ok],
                 ["successes", k],
                 ["success rate (Wilson 95 % CI)",
                  f"{_pct(k / n if n else math.nan)} [{_pct(float(lo))}, {_pct(float(hi))}]"],
                 ["median wall time per run (s)", float(np.median(wall)) if wall.size else "n/a"],
             ])]
    for axis in axes:
        rows = success_table(df, axis)
        parts.append(f"<h2>Success rate by {esc(axis)}</h2>")
        parts.append(_table([axis, "runs", "successes", "rate", "Wilson 95 % CI"], [
            [r["value"], r["runs"], r["successes"], _pct(r["rate"]),
             f"[{_pct(r['lo'])}, {_pct(r['hi'])}]"] for r in rows]))
    xte = xte_table(df)
    if xte:
        parts.append("<h2>Barycentre RMS cross-track error by number of vehicles</h2>")
        parts.append(_table(["n_vehicles", "runs", "mean (m)", "t 95 % CI (m)"], [
            [f"{r['n_vehicles']:g}", r["runs"], r["mean"], f"[{r['lo']:.4g}, {r['hi']:.4g}]"]
            for r in xte]))
    parts.append("<h2>Figures</h2>")
    for name, path in figures.items():
        uri = png_data_uri(Path(path))
        cap = CAPTIONS.get(name.split("_")[0] if name.startswith("success") else name, name)
        parts.append(f'<figure id="fig-{esc(name)}"><img src="{uri}" alt="{esc(name)}">'
                     f"<figcaption><b>{esc(name)}</b>: {esc(cap)}.</figcaption></figure>")
    if n - ok and "error" in df.columns:
        bad = df[df["status"] != "ok"]
        parts.append("<h2>Failed runs</h2>")
        parts.append(_table(["run_id", "error"],
                            [[r.run_id, r.error] for r in bad.head(50).itertuples()]))
    parts += ["<h2>Sweep file</h2>", f"<pre>{esc(sweep_toml)}</pre>", "</body></html>", ""]
    return "\n".join(parts)


def write_sweep_summary(out_dir, df, axes: list[str], sweep_toml: str,
                        title: str = "usvswarm sweep") -> Path:
    """Write ``out_dir/figures/*.png`` and the self-contained ``out_dir/summary.html``."""
    from usvswarm.fileio import write_text

    figures = make_sweep_figures(df, list(axes), out_dir)
    page = render_sweep_summary(df, list(axes), figures, sweep_toml, title)
    return write_text(Path(out_dir) / "summary.html", page)


__all__ = [
    "make_sweep_figures",
    "plot_distributions",
    "plot_success_vs_axis",
    "plot_xte_vs_n",
    "render_sweep_summary",
    "success_table",
    "write_sweep_summary",
    "xte_table",
]

"""Figures and the self-contained HTML page of a Monte-Carlo sweep (``usvswarm sweep``).

These functions draw and print what they are given: the tables of
:mod:`usvswarm.sweep.stats` (success rates with Wilson 95 % score intervals, means with
Student-t 95 % intervals, the distributions per group), computed and passed in by
:func:`usvswarm.sweep.summary.write_sweep_summary`. Nothing here imports the sweep.
A row of a success table: ``value`` (label), ``x`` (number or None), ``runs``,
``successes``, ``rate``, ``lo``, ``hi``; of the cross-track table: ``n_vehicles``, ``runs``,
``mean``, ``lo``, ``hi``, ``values`` (every run's value).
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
    "the minimum distance to the shore (points coloured per safety law as in the success "
    "figures; dashed: the collision distance, below which a run failed)",
    "xte_vs_n": "Barycentre RMS cross-track error against the number of vehicles: mean and "
    "Student-t 95 % confidence interval over the runs",
}


def _new_figure(figsize):
    from usvswarm.viz.figures import new_figure

    return new_figure(figsize=figsize)


#: Colours of the series of a success figure (one per safety law).
SERIES_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple")


#: Up to this many points, and one series, the counts k/n are written beside the points;
#: else in a row per series under the axis (offsets in points below it), where two
#: series' counts never overlap.
INLINE_COUNTS_MAX = 8
COUNT_ROW_TOP_PT = 34
COUNT_ROW_PT = 10


def plot_success_vs_axis(rows, axis: str):
    """Success rate against one axis with Wilson 95 % intervals (a Figure); ``rows``: the
    axis' success table, or {series label (a safety law): table} drawn side by side."""
    fig = _new_figure((6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    series = rows if isinstance(rows, dict) else {"": rows}
    rows = next(iter(series.values()), [])
    numeric = rows and all(r["x"] is not None for r in rows) and len(rows) > 1
    xs = np.array([r["x"] for r in rows], float) if numeric else np.arange(len(rows), dtype=float)
    span = float(np.ptp(xs)) if xs.size > 1 else 1.0
    for j, (name, table) in enumerate(series.items()):
        shift = (j - 0.5 * (len(series) - 1)) * 0.015 * span  # intervals side by side
        rate = np.array([r["rate"] for r in table], float)
        lo = np.array([r["lo"] for r in table], float)
        hi = np.array([r["hi"] for r in table], float)
        yerr = np.clip([rate - lo, hi - rate], 0.0, None)  # rounding at k = 0 or k = n
        label = f"{name}: success, Wilson 95 % CI" if name else "success rate, Wilson 95 % CI"
        colour = SERIES_COLOURS[j % len(SERIES_COLOURS)]
        ax.errorbar(xs + shift, rate, yerr=yerr, fmt="o-", capsize=4, color=colour, label=label)
        if len(series) == 1 and len(xs) <= INLINE_COUNTS_MAX:  # k/n beside each point
            for x, r in zip(xs + shift, table):
                ax.annotate(f"{r['successes']}/{r['runs']}", (x, r["rate"]),
                            textcoords="offset points", xytext=(4, 6 - 14 * j), fontsize=7,
                            color="0.3")
            continue
        # two series or many points: k/n in a row per series under the axis (as the
        # number-at-risk table under a survival curve)
        upright = len(xs) <= 24
        y_off = -COUNT_ROW_TOP_PT - (COUNT_ROW_PT if upright else 3 * COUNT_ROW_PT) * j
        size = 6 if upright else 5
        for x, r in zip(xs, table):
            ax.annotate(f"{r['successes']}/{r['runs']}", (x, 0.0),
                        xycoords=("data", "axes fraction"), textcoords="offset points",
                        xytext=(0, y_off), ha="center", va="top", fontsize=size, color=colour,
                        rotation=0 if upright else 90, annotation_clip=False)
        ax.annotate(f"{name or 'success'} k/n", (0.0, 0.0), xycoords="axes fraction",
                    textcoords="offset points", xytext=(-6, y_off), ha="right", va="top",
                    fontsize=size, color=colour, annotation_clip=False)
    if not numeric:
        ax.set_xticks(xs, [r["value"] for r in rows])
    ax.set_ylim(-0.05, 1.08)
    ax.set_xlabel("" if axis.startswith("_") else axis)
    ax.set_ylabel("success rate")
    ax.set_title("Success rate" if axis.startswith("_") else f"Success rate vs {axis}")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    return fig


#: (column, title, y label) of the two distribution panels.
DISTRIBUTION_PANELS = (
    ("min_separation_m", "Minimum pairwise separation", "min separation (m)"),
    ("min_shore_distance_m", "Minimum distance to the shore", "min shore distance (m)"),
)


def _series_of(label: str) -> str:
    """The series (safety law) of a distribution group labelled ``"<group>\n<law>"``
    (:func:`usvswarm.sweep.stats.distribution_groups` with ``by_law``), else ``""``."""
    return label.split("\n", 1)[1] if "\n" in label else ""


def plot_distributions(groups: list[tuple[str, dict]], group: str | None = None,
                       collision_m: float | None = None):
    """Box plots of min separation and min shore distance per group (a Figure).

    ``groups``: [(label, {column: finite values})], the points coloured per safety law as in
    the success figures; ``group``: the axis they are grouped by; ``collision_m``: the
    collision distance, drawn on the separation panel (a run below it failed)."""
    fig = _new_figure((10.0, 4.0))
    series = list(dict.fromkeys(_series_of(label) for label, _ in groups))
    for j, (col, title, ylabel) in enumerate(DISTRIBUTION_PANELS):
        ax = fig.add_subplot(1, 2, j + 1)
        data, labels = [], []
        for label, values in groups:
            v = np.asarray(values.get(col, ()), float)
            data.append(v if v.size else np.array([np.nan]))
            labels.append(label)
        ax.boxplot(data, showmeans=True, showfliers=False)
        ax.set_xticks(np.arange(1, len(labels) + 1), labels,
                      fontsize=7 if len(labels) > 6 else None)
        rng = np.random.default_rng(0)  # jitter of the points only
        for i, (label, v) in enumerate(zip(labels, data)):
            colour = SERIES_COLOURS[series.index(_series_of(label)) % len(SERIES_COLOURS)]
            ax.plot(i + 1 + rng.uniform(-0.12, 0.12, v.size), v, ".", color=colour,
                    alpha=0.4, ms=4)
        if col == "min_separation_m" and collision_m is not None and math.isfinite(collision_m):
            ax.axhline(collision_m, color="0.2", ls="--", lw=1.0,
                       label=f"collision distance ({collision_m:g} m)")
            ax.legend(loc="upper right", fontsize=8)
        ax.set_xlabel(group or "")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    return fig


def plot_xte_vs_n(rows):
    """Barycentre RMS cross-track error vs number of vehicles, mean +- t 95 % CI (a Figure);
    ``rows``: the cross-track table, or {series label (a safety law): table} drawn side by
    side in the success figures' colours."""
    fig = _new_figure((6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    series = rows if isinstance(rows, dict) else {"": rows}
    many = len(series) > 1
    allx = np.array([r["n_vehicles"] for t in series.values() for r in t], float)
    span = float(np.ptp(allx)) if allx.size > 1 else 1.0
    for j, (name, table) in enumerate(series.items()):
        if not table:  # a law with no finished run: its colour stays its own
            continue
        colour = SERIES_COLOURS[j % len(SERIES_COLOURS)] if many else "tab:red"
        shift = (j - 0.5 * (len(series) - 1)) * 0.015 * span  # side by side
        n = np.array([r["n_vehicles"] for r in table]) + shift
        m = np.array([r["mean"] for r in table])
        lo = np.array([r["lo"] for r in table])
        hi = np.array([r["hi"] for r in table])
        has_ci = np.isfinite(lo) & np.isfinite(hi)
        ax.plot(n, m, "o-", color=colour, label=f"{name}: mean" if name else "mean", zorder=3)
        if has_ci.any():
            yerr = np.clip([(m - lo)[has_ci], (hi - m)[has_ci]], 0.0, None)
            ax.errorbar(n[has_ci], m[has_ci], yerr=yerr, fmt="none", capsize=4, color=colour,
                        label=f"{name}: Student-t 95 % CI" if name else "Student-t 95 % CI",
                        zorder=3)
        for x, r in zip(n, table):
            v = np.asarray(r["values"], float)
            ax.plot(np.full(v.size, x), v, ".", color=colour if many else "0.5", alpha=0.35,
                    ms=4)
    if allx.size:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no finished runs", transform=ax.transAxes, ha="center")
    ax.set_xlabel("number of vehicles")
    ax.set_ylabel("barycentre cross-track error, RMS (m)")
    ax.set_title("Barycentre cross-track error vs swarm size")
    ax.grid(alpha=0.3)
    return fig


def make_sweep_figures(success: dict[str, list[dict]], distributions: list[tuple[str, dict]],
                       group: str | None, xte, out_dir,
                       collision_m: float | None = None) -> dict[str, Path]:
    """Write ``out_dir/figures/*.png``; returns {name: path} in display order.

    ``success``: {axis: success table} of the axes to plot (``"_all"``: one group of all
    runs, written as ``success.png``); ``distributions``, ``group``, ``collision_m``: the
    groups of :func:`plot_distributions` and the collision distance; ``xte``: the
    cross-track table, or {law: table} (:func:`plot_xte_vs_n`)."""
    from usvswarm.viz.figures import close_figure, save_figure

    figdir = Path(out_dir) / "figures"
    figs: dict[str, Path] = {}
    makers = [(f"success_{axis}" if axis != "_all" else "success",
               lambda rows=rows, axis=axis: plot_success_vs_axis(rows, axis))
              for axis, rows in success.items()]
    makers += [("distributions", lambda: plot_distributions(distributions, group, collision_m)),
               ("xte_vs_n", lambda: plot_xte_vs_n(xte))]
    for name, make in makers:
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


def _num(v: float, fmt: str = ".3g") -> str:
    return "n/a" if v is None or not math.isfinite(v) else format(v, fmt)


def law_table_html(laws: list[dict]) -> str:
    """The outcome table, one row per safety law (rows of ``law_table``)."""
    return _table(
        ["safety law", "runs", "successes", "success (Wilson 95 % CI)",
         "near misses (runs with any)", "collisions (runs with any)", "runs grounded",
         "min true separation (m)", "5th pct of min separation (m)", "arrived",
         "time to arrive, mean (t 95 % CI) (s)"],
        [[r["law"], r["runs"], r["successes"],
          # one decimal, as the CLI prints it: a Wilson bound of 99.6 % is not 100 %
          f"{_pct1(r['rate'])} [{_pct1(r['lo'])}, {_pct1(r['hi'])}]",
          f"{r['near_misses']} ({r['runs_near_miss']})",
          f"{r['collisions']} ({r['runs_collision']})", r["runs_grounding"],
          _num(r["min_sep_m"]), _num(r["min_sep_p05_m"]), r["arrived"],
          f"{_num(r['arrive_s'], '.1f')} [{_num(r['arrive_lo_s'], '.1f')}, "
          f"{_num(r['arrive_hi_s'], '.1f')}]"] for r in laws])


def law_table_text(laws: list[dict]) -> list[str]:
    """The outcome table per safety law as plain-text lines (the CLI's summary)."""
    head = (f"{'law':<9}{'runs':>6}{'success':>9}  {'Wilson 95 % CI':<16}{'near misses':>12}"
            f"{'(runs)':>7}{'collisions':>11}{'(runs)':>7}{'grounded':>9}"
            f"{'min sep m':>10}{'arrive s':>10}")
    lines = [head]
    for r in laws:
        ci = f"[{_pct1(r['lo'])}, {_pct1(r['hi'])}]"
        lines.append(f"{r['law']:<9}{r['runs']:>6}{_pct1(r['rate']):>9}  {ci:<16}"
                     f"{r['near_misses']:>12}{r['runs_near_miss']:>7}{r['collisions']:>11}"
                     f"{r['runs_collision']:>7}{r['runs_grounding']:>9}"
                     f"{_num(r['min_sep_m'], '.2f'):>10}{_num(r['arrive_s'], '.0f'):>10}")
    return lines


def paired_text(paired: list[dict]) -> list[str]:
    """One line per paired comparison (rows of ``paired_outcomes``): how many of the same
    runs each law won that the other lost, and McNemar's exact p."""
    return [f"paired on the same {r['pairs']} points and seeds: {r['law']} succeeded where "
            f"{r['against']} failed in {r['better']} runs, the reverse in {r['worse']} "
            f"(exact McNemar p = {r['p']:.2g})" for r in paired]


def _pct1(p: float) -> str:
    return "n/a" if not math.isfinite(p) else f"{100 * p:.1f}%"


def render_sweep_summary(overview: dict, success: dict[str, list[dict]], xte,
                         failed: list[tuple[str, str]], figures: dict[str, Path],
                         sweep_toml: str, title: str, laws: list[dict] | None = None,
                         by_law: dict[str, dict[str, list[dict]]] | None = None,
                         paired: list[dict] | None = None) -> str:
    """The summary page as a string: overview, success per axis, figures, errors, sweep file.

    ``overview``: runs, ok, successes, rate, lo, hi, median_wall_time_s; ``success``: {axis:
    success table}; ``xte``: the cross-track table, or {law: table} (the laws side by
    side); ``failed``: [(run_id, error)]. ``laws``: the outcome rows per safety law
    (``law_table``), shown first; ``by_law``: {axis: {law: success table}}, shown instead of
    ``success[axis]`` with the laws side by side; ``paired``: the paired comparisons of the
    laws (``paired_outcomes``), under the outcome table."""
    esc = html.escape
    n, ok, k = overview["runs"], overview["ok"], overview["successes"]
    wall = overview["median_wall_time_s"]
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
                  f"{_pct(overview['rate'])} [{_pct(overview['lo'])}, {_pct(overview['hi'])}]"],
                 ["median wall time per run (s)", wall if wall is not None else "n/a"],
             ])]
    if laws:
        parts.append("<h2>Outcome by safety law</h2>")
        parts.append('<p class="meta">Each point of the sweep is run with every law on the '
                     "same seed (common random numbers). Near misses: entries of a pair into "
                     "the 2 eta zone; collisions: entries within the collision distance "
                     "(true positions).</p>")
        parts.append(law_table_html(laws))
        for line in paired_text(paired or []):
            parts.append(f"<p>{esc(line[0].upper() + line[1:])}.</p>")
    by_law = by_law or {}
    for axis, rows in success.items():
        if axis in by_law:
            names = list(by_law[axis])
            parts.append(f"<h2>Success rate by {esc(axis)}, per safety law</h2>")
            header = [axis] + [f"{law}: {h}" for law in names
                               for h in ("runs", "successes", "rate (Wilson 95 % CI)")]
            body = []
            for i, r in enumerate(rows):
                line = [r["value"]]
                for law in names:
                    q = by_law[axis][law][i]
                    line += [q["runs"], q["successes"],
                             f"{_pct(q['rate'])} [{_pct(q['lo'])}, {_pct(q['hi'])}]"]
                body.append(line)
            parts.append(_table(header, body))
            continue
        parts.append(f"<h2>Success rate by {esc(axis)}</h2>")
        parts.append(_table([axis, "runs", "successes", "rate", "Wilson 95 % CI"], [
            [r["value"], r["runs"], r["successes"], _pct(r["rate"]),
             f"[{_pct(r['lo'])}, {_pct(r['hi'])}]"] for r in rows]))
    if isinstance(xte, dict) and any(xte.values()):  # per safety law, side by side
        names = [law for law in xte if xte[law]]
        ns = sorted({r["n_vehicles"] for law in names for r in xte[law]})
        cell = {(law, r["n_vehicles"]): r for law in names for r in xte[law]}
        parts.append("<h2>Barycentre RMS cross-track error by number of vehicles, per safety "
                     "law</h2>")
        body = []
        for n_v in ns:
            line = [f"{n_v:g}"]
            for law in names:
                r = cell.get((law, n_v))
                line += ([r["runs"], _num(r["mean"], ".4g"), f"[{r['lo']:.4g}, {r['hi']:.4g}]"]
                         if r is not None else [0, "n/a", "n/a"])
            body.append(line)
        parts.append(_table(["n_vehicles"] + [f"{law}: {h}" for law in names
                                               for h in ("runs", "mean (m)", "t 95 % CI (m)")],
                            body))
    elif xte and not isinstance(xte, dict):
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
    if failed:
        parts.append("<h2>Failed runs</h2>")
        parts.append(_table(["run_id", "error"], [[rid, err] for rid, err in failed]))
    parts += ["<h2>Sweep file</h2>", f"<pre>{esc(sweep_toml)}</pre>", "</body></html>", ""]
    return "\n".join(parts)


__all__ = [
    "law_table_html",
    "law_table_text",
    "make_sweep_figures",
    "paired_text",
    "plot_distributions",
    "plot_success_vs_axis",
    "plot_xte_vs_n",
    "render_sweep_summary",
]

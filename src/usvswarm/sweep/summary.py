"""The end of a sweep: ``DIR/figures/*.png`` and the self-contained ``DIR/summary.html``.

The numbers come from :mod:`usvswarm.sweep.stats`; :mod:`usvswarm.viz.sweep_figures` draws
and prints them (it never imports the sweep). A sweep with a ``safety`` axis gets the
outcome table per law (success with its Wilson interval, near misses, collisions, minimum
true separation, time to arrive) and every success table and figure per law side by side.
"""

from __future__ import annotations

from pathlib import Path

from usvswarm.sweep import stats


def write_sweep_summary(out_dir, df, axes: list[str], sweep_toml: str,
                        title: str = "usvswarm sweep", laws: list[dict] | None = None,
                        paired: list[dict] | None = None) -> Path:
    """Write ``out_dir/figures/*.png`` and the self-contained ``out_dir/summary.html`` of the
    rows ``df`` (:func:`usvswarm.sweep.load_runs`) swept over ``axes``. ``laws``, ``paired``:
    :func:`~usvswarm.sweep.stats.law_table` and :func:`~usvswarm.sweep.stats.paired_outcomes`
    of ``df`` if the caller has them (else computed here when ``axes`` has the safety law)."""
    from usvswarm.fileio import write_text
    from usvswarm.viz.sweep_figures import make_sweep_figures, render_sweep_summary

    axes = list(axes)
    tables = {a: stats.success_table(df, a) for a in axes}
    # an axis with a single value is a constant of the sweep: tabled, not plotted
    plotted = [a for a in axes if len(tables[a]) > 1]
    law_rows = []
    if stats.LAW_COLUMN in axes:
        law_rows = stats.law_table(df) if laws is None else laws
        if law_rows and paired is None:
            paired = stats.paired_outcomes(df, axes)
    by_law = {}
    if law_rows:  # every axis table and figure side by side for each safety law
        by_law = {a: stats.success_by(df, a) for a in axes if a != stats.LAW_COLUMN}
        success_figs = {a: by_law[a] for a in plotted if a != stats.LAW_COLUMN}
    else:
        success_figs = {a: tables[a] for a in plotted}
    if not success_figs:
        success_figs = {"_all": stats.success_table(df.assign(_all="all runs"), "_all")}
    group, groups = stats.distribution_groups(df, plotted, by_law=bool(law_rows))
    xte = stats.xte_by_law(df) if law_rows else stats.xte_table(df)
    figures = make_sweep_figures(success_figs, groups, group, xte, out_dir,
                                 stats.collision_distance(df))
    page = render_sweep_summary(stats.overview(df), tables, xte, stats.failed_runs(df), figures,
                                sweep_toml, title, laws=law_rows, by_law=by_law,
                                paired=paired if law_rows else [])
    return write_text(Path(out_dir) / "summary.html", page)


__all__ = ["write_sweep_summary"]

"""Statistics of a sweep's runs: success rates with Wilson score intervals, means with
Student-t intervals, grouped by an axis (all that the summary page and figures show).

Inputs are the rows as a pandas DataFrame (:func:`usvswarm.sweep.load_runs`). A run is a
*success* (:func:`usvswarm.sweep.worker.is_success`) when it arrived, no pair of vehicles
came within the collision distance (``outputs.collision_m``, 2 m: ``collisions = 0``) and
no vehicle grounded; a run that raised counts as a failure. scipy.stats does the intervals
(imported lazily).

An axis with more than :data:`MAX_GROUPS` distinct numeric values (a ``[ranges]`` axis of
the random design) is grouped into :data:`N_BINS` equal-width bins over its values.
When the sweep has a ``safety`` axis, :func:`law_table` and :func:`success_by` give every
number for each law side by side (the same runs: common random numbers).
"""

from __future__ import annotations

import math

import numpy as np

from usvswarm.sweep.axes import axis_key_columns
from usvswarm.sweep.journal import RunStatus


def wilson_interval(k, n, level: float = 0.95):
    """Wilson score interval of a binomial proportion k/n (Wilson 1927), by
    ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``; nan where n = 0.

    ``k``, ``n``: integers or arrays of them (broadcast); returns (lo, hi) of that shape."""
    from scipy import stats

    k_arr, n_arr = np.broadcast_arrays(np.asarray(k), np.asarray(n))
    lo = np.full(k_arr.shape, math.nan)
    hi = np.full(k_arr.shape, math.nan)
    for idx in np.ndindex(k_arr.shape):
        if n_arr[idx] > 0:
            ci = stats.binomtest(int(k_arr[idx]), int(n_arr[idx])).proportion_ci(
                confidence_level=level, method="wilson")
            lo[idx], hi[idx] = ci.low, ci.high
    if lo.ndim == 0:
        return float(lo), float(hi)
    return lo, hi


def mean_ci(values, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student-t confidence interval of the finite ``values`` (nan if fewer than 2)."""
    from scipy import stats

    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan
    m = float(v.mean())
    if v.size < 2:
        return m, math.nan, math.nan
    h = float(stats.t.ppf(0.5 + level / 2, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return m, m - h, m + h


def success_flags(df) -> np.ndarray:
    """The ``success`` column as booleans (missing = failure)."""
    if "success" not in df.columns:
        return np.zeros(len(df), bool)
    return df["success"].fillna(False).astype(bool).to_numpy()


def collision_distance(df) -> float | None:
    """The collision distance (m) the runs were judged by (their ``collision_threshold_m``),
    or None when the runs do not say or do not agree."""
    if "collision_threshold_m" not in df.columns:
        return None
    v = np.unique(df["collision_threshold_m"].to_numpy(float))
    v = v[np.isfinite(v)]
    return float(v[0]) if v.size == 1 else None


def ok_flags(df) -> np.ndarray:
    """Rows whose run finished (``status`` ok)."""
    if "status" not in df.columns:
        return np.zeros(len(df), bool)
    return (df["status"] == RunStatus.OK.value).to_numpy()


#: More distinct values than this: the axis is binned (see the module docstring).
MAX_GROUPS = 12
#: Bins of a binned axis.
N_BINS = 5

#: The column of the safety law (the ``safety`` axis).
LAW_COLUMN = "safety"


def _numeric(column) -> bool:
    from pandas.api import types

    return types.is_numeric_dtype(column) and not types.is_bool_dtype(column)


def _bins(values: np.ndarray) -> np.ndarray | None:
    """Bin edges of a numeric axis with many values (None: group by value)."""
    v = values[np.isfinite(values)]
    if np.unique(v).size <= MAX_GROUPS:
        return None
    lo, hi = float(v.min()), float(v.max())
    if np.all(v == np.round(v)):  # integers: integer edges
        edges = np.unique(np.round(np.linspace(lo, hi + 1, N_BINS + 1)))
    else:
        edges = np.linspace(lo, hi, N_BINS + 1)
    return edges


def _binned_groups(df, col: str, edges: np.ndarray) -> list[tuple[str, object, object]]:
    v = df[col].to_numpy(float)
    integer = np.all(edges == np.round(edges)) and np.all(v == np.round(v))
    idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, len(edges) - 2)
    out = []
    for b in range(len(edges) - 1):
        sub = df[idx == b]
        if len(sub) == 0:
            continue
        a, z = edges[b], edges[b + 1]
        if integer:
            label = f"{a:g}-{z - 1:g}" if z - 1 > a else f"{a:g}"
        else:
            label = f"[{a:.3g}, {z:.3g}" + ("]" if b == len(edges) - 2 else ")")
        out.append((label, 0.5 * (a + z - (1 if integer else 0)), sub))
    return out


def axis_groups(df, axis: str) -> list[tuple[str, object, object]]:
    """[(label, x value or None, sub-frame)] of the rows grouped by an axis, in value order
    (a numeric axis with more than :data:`MAX_GROUPS` values in :data:`N_BINS` bins)."""
    cols = axis_key_columns(axis)
    if any(c not in df.columns for c in cols):
        return []
    if len(cols) == 1 and len(df) and _numeric(df[cols[0]]):
        edges = _bins(df[cols[0]].to_numpy(float))
        if edges is not None:
            return _binned_groups(df, cols[0], edges)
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
    rows = []
    for label, x, sub in axis_groups(df, axis):
        n = len(sub)
        k = int(success_flags(sub).sum())
        lo, hi = wilson_interval(k, n)
        rows.append({"value": label, "x": x, "runs": n, "successes": k,
                     "rate": k / n if n else math.nan, "lo": float(lo), "hi": float(hi)})
    return rows


def laws(df) -> list[str]:
    """The safety laws of the rows (``safety`` column) in the order of
    :class:`~usvswarm.params.sensing.SafetyLaw` (paper first); [] without it."""
    from usvswarm.params.sensing import SafetyLaw

    if LAW_COLUMN not in df.columns:
        return []
    order = {m.value: i for i, m in enumerate(SafetyLaw)}
    return sorted((str(v) for v in df[LAW_COLUMN].dropna().unique()),
                  key=lambda v: (order.get(v, len(order)), v))


def by_law(df) -> list[tuple[str, object]]:
    """[(law, sub-frame)] of the rows per safety law; [] without a ``safety`` column."""
    return [(law, df[df[LAW_COLUMN].astype(str) == law]) for law in laws(df)]


def success_by(df, axis: str) -> dict[str, list[dict]]:
    """{law: :func:`success_table` of its rows by ``axis``}, the laws side by side (the same
    axis groups for every law: bins are taken over all rows)."""
    groups = axis_groups(df, axis)
    out: dict[str, list[dict]] = {}
    for law in laws(df):
        rows = []
        for label, x, sub in groups:
            sub = sub[sub[LAW_COLUMN].astype(str) == law]
            n = len(sub)
            k = int(success_flags(sub).sum())
            lo, hi = wilson_interval(k, n)
            rows.append({"value": label, "x": x, "runs": n, "successes": k,
                         "rate": k / n if n else math.nan, "lo": float(lo), "hi": float(hi)})
        out[law] = rows
    return out


def _col(df, name: str) -> np.ndarray:
    return df[name].to_numpy(float) if name in df.columns else np.full(len(df), math.nan)


def outcome_row(df, label: str = "all runs") -> dict:
    """Success (Wilson 95 %), near misses, collisions, groundings, min true separation and
    time to arrive of the rows ``df``.

    near_misses / collisions: total entries and runs with at least one; min_sep_m: the
    smallest minimum pairwise separation of any run, min_sep_p05_m its 5th percentile over
    runs; arrive_s: mean (Student-t 95 % CI) of ``duration_s`` over the runs that arrived."""
    n = len(df)
    k = int(success_flags(df).sum())
    lo, hi = wilson_interval(k, n)
    near, coll, grd = _col(df, "near_misses"), _col(df, "collisions"), _col(df, "groundings")
    sep = _col(df, "min_separation_m")
    sep = sep[np.isfinite(sep)]
    arrived = df["arrived"].fillna(False).astype(bool).to_numpy() if "arrived" in df.columns \
        else np.zeros(n, bool)
    m, mlo, mhi = mean_ci(_col(df, "duration_s")[arrived])
    finite = np.isfinite
    return {"law": label, "runs": n, "successes": k, "rate": k / n if n else math.nan,
            "lo": float(lo), "hi": float(hi),
            "near_misses": int(np.nansum(near)) if finite(near).any() else 0,
            "runs_near_miss": int(np.sum(near > 0)),
            "collisions": int(np.nansum(coll)) if finite(coll).any() else 0,
            "runs_collision": int(np.sum(coll > 0)),
            "runs_grounding": int(np.sum(grd > 0)),
            "arrived": int(arrived.sum()),
            "min_sep_m": float(sep.min()) if sep.size else math.nan,
            "min_sep_p05_m": float(np.percentile(sep, 5)) if sep.size else math.nan,
            "arrive_s": m, "arrive_lo_s": mlo, "arrive_hi_s": mhi}


def law_table(df) -> list[dict]:
    """:func:`outcome_row` per safety law (the ``safety`` column); [] without it."""
    return [outcome_row(sub, law) for law, sub in by_law(df)]


def paired_outcomes(df, axes: list[str]) -> list[dict]:
    """Each law after the first against the first on the same runs (common random numbers:
    the same point of the other axes and the same seed index), as McNemar's test for paired
    proportions has it: ``pairs`` matched, ``better`` (the first law failed, this one
    succeeded), ``worse`` (the reverse), and the exact two-sided p of the discordant pairs
    (binomial, 1/2); [] with fewer than two laws."""
    from scipy.stats import binomtest

    names = laws(df)
    if len(names) < 2 or "seed_index" not in df.columns:
        return []
    key = ["seed_index"] + [c for a in axes if a != LAW_COLUMN for c in axis_key_columns(a)
                            if c in df.columns]
    ok = df.assign(_ok=success_flags(df))
    side = {law: sub[key + ["_ok"]].drop_duplicates(key) for law, sub in by_law(ok)}
    out = []
    for law in names[1:]:
        both = side[names[0]].merge(side[law], on=key, suffixes=("_a", "_b"))
        a = both["_ok_a"].to_numpy(bool)
        b = both["_ok_b"].to_numpy(bool)
        better, worse = int((~a & b).sum()), int((a & ~b).sum())
        n = better + worse
        p = float(binomtest(min(better, worse), n, 0.5).pvalue) if n else 1.0
        out.append({"law": law, "against": names[0], "pairs": len(both), "better": better,
                    "worse": worse, "p": p})
    return out


def xte_table(df) -> list[dict]:
    """Per number of vehicles: mean barycentre RMS cross-track error and its t 95 % CI."""
    if "centroid_xte_rms_m" not in df.columns or "n_vehicles" not in df.columns:
        return []
    rows = []
    for n, sub in df.groupby("n_vehicles", sort=True):
        v = sub["centroid_xte_rms_m"].to_numpy(float)
        m, lo, hi = mean_ci(v)
        rows.append({"n_vehicles": float(n), "runs": int(np.isfinite(v).sum()), "mean": m,
                     "lo": lo, "hi": hi, "values": v})
    return rows


def xte_by_law(df) -> dict[str, list[dict]]:
    """{law: :func:`xte_table` of its rows}, the laws side by side; {} without a ``safety``
    column."""
    return {law: xte_table(sub) for law, sub in by_law(df)}


def group_axis(df, axes: list[str]) -> str | None:
    """The axis the distributions are grouped by: ``n_vehicles`` if it varies, else the first
    axis present."""
    if "n_vehicles" in df.columns and df["n_vehicles"].nunique() > 1:
        return "n_vehicles"
    for a in axes:
        if all(c in df.columns for c in axis_key_columns(a)):
            return a
    return None


#: The columns whose distributions the summary draws.
DISTRIBUTION_COLUMNS = ("min_separation_m", "min_shore_distance_m")


def distribution_groups(df, axes: list[str], by_law: bool = False
                        ) -> tuple[str | None, list[tuple[str, dict]]]:
    """(group axis, [(label, {column: finite values})]) for the distribution figure;
    ``by_law``: each group split per safety law (labels ``"<group>\n<law>"``)."""
    axes = [a for a in axes if not (by_law and a == LAW_COLUMN)]
    group = group_axis(df, list(axes))
    groups = axis_groups(df, group) if group else [("all runs", None, df)]
    names = laws(df) if by_law else []
    out = []
    for label, _, sub in groups:
        parts = [(f"{label}\n{law}", sub[sub[LAW_COLUMN].astype(str) == law]) for law in names] \
            if names else [(label, sub)]
        for name, part in parts:
            data = {}
            for col in DISTRIBUTION_COLUMNS:
                v = part[col].to_numpy(float) if col in part.columns else np.array([])
                data[col] = v[np.isfinite(v)]
            out.append((name, data))
    return group, out


def overview(df) -> dict:
    """Runs, finished, successes, the success rate with its Wilson interval, median wall time."""
    n = len(df)
    ok = int(ok_flags(df).sum())
    k = int(success_flags(df).sum())
    lo, hi = wilson_interval(k, n)
    wall = df["wall_time_s"].to_numpy(float) if "wall_time_s" in df.columns else np.array([])
    wall = wall[np.isfinite(wall)]
    return {"runs": n, "ok": ok, "successes": k, "rate": k / n if n else math.nan,
            "lo": float(lo), "hi": float(hi),
            "median_wall_time_s": float(np.median(wall)) if wall.size else None}


def failed_runs(df, limit: int = 50) -> list[tuple[str, str]]:
    """(run_id, error) of the first ``limit`` runs that raised."""
    if "error" not in df.columns or "status" not in df.columns:
        return []
    bad = df[~ok_flags(df)]
    return [(r.run_id, r.error) for r in bad.head(limit).itertuples()]


__all__ = [
    "LAW_COLUMN",
    "MAX_GROUPS",
    "N_BINS",
    "axis_groups",
    "collision_distance",
    "by_law",
    "law_table",
    "laws",
    "outcome_row",
    "paired_outcomes",
    "success_by",
    "distribution_groups",
    "failed_runs",
    "mean_ci",
    "overview",
    "success_flags",
    "success_table",
    "wilson_interval",
    "xte_by_law",
    "xte_table",
]

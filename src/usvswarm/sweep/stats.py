"""Statistics of a sweep's runs: success rates with Wilson score intervals, means with
Student-t intervals, grouped by an axis (all that the summary page and figures show).

Inputs are the rows as a pandas DataFrame (:func:`usvswarm.sweep.load_runs`). A run is a
*success* when it arrived with no collision and no grounding; a run that raised counts as a
failure. scipy.stats does the intervals (imported lazily).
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


def ok_flags(df) -> np.ndarray:
    """Rows whose run finished (``status`` ok)."""
    if "status" not in df.columns:
        return np.zeros(len(df), bool)
    return (df["status"] == RunStatus.OK.value).to_numpy()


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
    rows = []
    for label, x, sub in axis_groups(df, axis):
        n = len(sub)
        k = int(success_flags(sub).sum())
        lo, hi = wilson_interval(k, n)
        rows.append({"value": label, "x": x, "runs": n, "successes": k,
                     "rate": k / n if n else math.nan, "lo": float(lo), "hi": float(hi)})
    return rows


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


def distribution_groups(df, axes: list[str]) -> tuple[str | None, list[tuple[str, dict]]]:
    """(group axis, [(label, {column: finite values})]) for the distribution figure."""
    group = group_axis(df, list(axes))
    groups = axis_groups(df, group) if group else [("all runs", None, df)]
    out = []
    for label, _, sub in groups:
        data = {}
        for col in DISTRIBUTION_COLUMNS:
            v = sub[col].to_numpy(float) if col in sub.columns else np.array([])
            data[col] = v[np.isfinite(v)]
        out.append((label, data))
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
    "axis_groups",
    "distribution_groups",
    "failed_runs",
    "mean_ci",
    "overview",
    "success_flags",
    "success_table",
    "wilson_interval",
    "xte_table",
]

"""The results folder of a sweep: the run journal (``runs.csv``), ``runs.parquet``, the
fingerprint in ``sweep.json``, the folder lock, the per-run scenarios, and resuming.

Strings live only in the files: a row's ``status`` is a :class:`RunStatus` and ``success`` a
bool until :meth:`Journal.append` writes them as ``ok``/``error`` and ``True``/``False``;
:func:`row_status` and :func:`row_success` read them back.
"""

from __future__ import annotations

import contextlib
import csv
import enum
import hashlib
import io
import json
import math
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from usvswarm.errors import ScenarioError

LOCK_NAME = ".usvswarm-sweep.lock"


class RunStatus(enum.Enum):
    """How a run ended: ``OK`` (metrics recorded) or ``ERROR`` (it raised; type and message)."""

    OK = "ok"
    ERROR = "error"


def row_status(row: dict) -> RunStatus:
    """The :class:`RunStatus` of a row (typed, or as read from ``runs.csv``)."""
    s = row.get("status")
    return s if isinstance(s, RunStatus) else (RunStatus.OK if s == "ok" else RunStatus.ERROR)


def row_success(row: dict) -> bool:
    """The ``success`` of a row (typed, or as read from ``runs.csv``)."""
    s = row.get("success")
    return s is True or s == "True"


def _cell(v) -> str:
    """A row value as its ``runs.csv`` cell."""
    if v is None:
        return ""
    if isinstance(v, enum.Enum):
        return str(v.value)
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    return str(v)


class Journal:
    """``runs.csv``: one row per finished run, appended, flushed and fsynced as it arrives.

    A row with a column the header lacks makes the whole file be rewritten atomically with the
    extended header (rare: only the first ok run after error rows, or a new metric).
    ``rows`` holds the cells as written (strings).
    """

    def __init__(self, path: Path, rows: list[dict] | None = None, columns: Iterable[str] = ()):
        self.path = Path(path)
        self.rows: list[dict] = list(rows or [])
        cols = list(dict.fromkeys(columns))
        for r in self.rows:
            cols += [c for c in r if c not in cols]
        self.columns = cols
        self._rewrite()

    @property
    def run_ids(self) -> set[str]:
        return {r["run_id"] for r in self.rows}

    def counts(self) -> dict[RunStatus, int]:
        """Rows per :class:`RunStatus`."""
        out = dict.fromkeys(RunStatus, 0)
        for r in self.rows:
            out[row_status(r)] += 1
        return out

    def n_success(self) -> int:
        return sum(map(row_success, self.rows))

    def _rewrite(self) -> None:
        from usvswarm.fileio import write_text

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for r in self.rows:
            w.writerow([r.get(c, "") for c in self.columns])
        write_text(self.path, buf.getvalue())

    def append(self, row: dict) -> None:
        row = {k: _cell(v) for k, v in row.items()}
        self.rows.append(row)
        new = [c for c in row if c not in self.columns]
        if new:
            self.columns += new
            self._rewrite()
            return
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow([row.get(c, "") for c in self.columns])
        with open(self.path, "a", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())


def read_journal(path: Path) -> list[dict]:
    """Complete rows of a ``runs.csv`` (a half-written last line of a killed sweep is dropped;
    a run id seen twice keeps its first row)."""
    p = Path(path)
    if not p.exists():
        return []
    text = p.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    rows, seen = [], set()
    for r in csv.DictReader(io.StringIO(text)):
        rid = r.get("run_id")
        if not rid or rid in seen or None in r:
            continue
        seen.add(rid)
        rows.append({k: ("" if v is None else v) for k, v in r.items()})
    return rows


def load_runs(path: str | Path):
    """``runs.csv`` as a pandas DataFrame with numeric and boolean columns typed."""
    import pandas as pd

    p = Path(path)
    df = pd.read_csv(p, keep_default_na=True,
                     dtype={"run_id": str, "status": str, "error": str})
    for c in df.columns:
        if df[c].dtype == object:
            vals = set(df[c].dropna().unique())
            if vals and vals <= {"True", "False", True, False}:
                df[c] = df[c].map({"True": True, "False": False, True: True, False: False}
                                  ).astype("boolean")
    if "error" in df.columns:
        df["error"] = df["error"].fillna("")
    if "run_id" in df.columns:
        df = df.drop_duplicates("run_id", keep="first").reset_index(drop=True)
    return df


def write_parquet(csv_path: Path, parquet_path: Path) -> Path:
    """Rewrite ``runs.parquet`` from the journal atomically (temp file + os.replace)."""
    from usvswarm.fileio import atomic_write

    df = load_runs(csv_path)
    return atomic_write(parquet_path, lambda p: df.to_parquet(p, index=False))


# --------------------------------------------------------------------------------------
# results folder
def _json_safe(v):
    """``v`` with non-finite floats as their TOML spelling (``inf``, ``-inf``, ``nan``): strict
    JSON has no infinity, and ``sensing.radio_range_m`` defaults to it."""
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if v != v else ("inf" if v > 0 else "-inf")
    return v


def sweep_fingerprint(spec, base, runs) -> dict:
    """What makes two sweeps the same: the parsed file, the resolved base scenario, the runs."""
    from usvswarm.config import to_dict
    from usvswarm.scenario import scenario_to_dict
    from usvswarm.sweep.spec import INTERNAL_FIELDS

    sweep = to_dict(spec)
    for k in INTERNAL_FIELDS:
        sweep.pop(k, None)
    content = {
        "sweep": sweep,
        "base_scenario": scenario_to_dict(base),
        "runs": [{"run_id": r.run_id, **r.axis_columns(), "seed_index": r.seed_index,
                  "seed": r.seed} for r in runs],
    }
    content = _json_safe(content)
    digest = hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()
    return {"fingerprint": digest, **content}


def prepare_sweep_dir(out: Path, info: dict, spec, resume: bool) -> list[dict]:
    """Check the results folder (created and locked by :func:`folder_lock`); write
    ``sweep.toml`` and ``sweep.json``; return the journal rows already there (resume)."""
    from usvswarm.fileio import write_json, write_text
    from usvswarm.sweep.spec import dump_spec

    existing: list[dict] = []
    if any(p.name != LOCK_NAME for p in out.iterdir()):
        old = out / "sweep.json"
        try:
            same = json.loads(old.read_text("utf-8")).get("fingerprint") == info["fingerprint"]
        except (OSError, ValueError):
            same = False
        if not same:
            raise ScenarioError(
                f"--out {out}: folder is not empty and holds no results of this sweep "
                "(choose another --out)"
            )
        if not resume:
            raise ScenarioError(
                f"--out {out}: already holds results of this sweep (use --resume to run only "
                "the missing runs, or another --out)"
            )
        existing = read_journal(out / "runs.csv")
    write_json(out / "sweep.json", info)  # first: a failure leaves the folder empty
    write_text(out / "sweep.toml", dump_spec(spec))
    return existing


@contextlib.contextmanager
def folder_lock(out: Path):
    """An exclusive ``flock`` on ``DIR/.usvswarm-sweep.lock``: one sweep per folder at a time.

    Creates the folder; removes it again when the sweep fails before writing anything."""
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out {out}: exists and is not a folder")
    existed = out.exists()
    out.mkdir(parents=True, exist_ok=True)
    lock_path = out / LOCK_NAME
    fh = open(lock_path, "a+")  # noqa: SIM115 - closed below
    try:
        try:
            import fcntl

            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # pragma: no cover - not POSIX: no lock
            pass
        except OSError:
            raise ScenarioError(f"--out {out}: another sweep is writing to this folder") from None
        yield
    except BaseException:
        if not existed and set(p.name for p in out.iterdir()) <= {LOCK_NAME}:
            lock_path.unlink(missing_ok=True)
            out.rmdir()
        raise
    finally:
        fh.close()


def write_run_scenarios(out: Path, runs) -> None:
    """``DIR/scenarios/<run_id>.toml``: each run's resolved scenario (every field written
    out, but an infinite default such as ``sensing.radio_range_m``), so that ``usvswarm run
    DIR/scenarios/<run_id>.toml`` reproduces the run's row exactly."""
    import tomli_w

    from usvswarm.fileio import write_text
    from usvswarm.scenario import Scenario, scenario_to_dict

    defaults = scenario_to_dict(Scenario())
    folder = out / "scenarios"
    for r in runs:
        target = folder / f"{r.run_id}.toml"
        if not target.exists():
            d = _drop_infinite_defaults(scenario_to_dict(r.scenario), defaults)
            write_text(target, tomli_w.dumps(d))


def _drop_infinite_defaults(d: dict, defaults: dict) -> dict:
    """``d`` without the non-finite floats that equal their default (``sensing.radio_range_m
    = inf``): a scenario file cannot give them (numbers must be finite), and the loaded
    scenario gets the same default back."""
    out = {}
    for k, v in d.items():
        dv = defaults.get(k) if isinstance(defaults, dict) else None
        if isinstance(v, dict):
            out[k] = _drop_infinite_defaults(v, dv if isinstance(dv, dict) else {})
        elif isinstance(v, float) and not math.isfinite(v) and v == dv:
            continue
        else:
            out[k] = v
    return out


__all__ = [
    "Journal",
    "RunStatus",
    "folder_lock",
    "load_runs",
    "prepare_sweep_dir",
    "read_journal",
    "row_status",
    "row_success",
    "sweep_fingerprint",
    "write_parquet",
    "write_run_scenarios",
]

"""Sweeps on a real multi-process LocalCluster: a worker killed mid-sweep loses no run."""

from __future__ import annotations

import dataclasses
import os
import signal
import sys
import time
from pathlib import Path

import cloudpickle
from scenario_text import open_water_toml

from usvswarm.sweep import load_runs, parse_sweep, run_sweep, seed_for

# the fakes below travel to the worker processes by value
cloudpickle.register_pickle_by_value(sys.modules[__name__])

TINY = open_water_toml((60, 60), (20.0, 20.0), (100.0, 40.0), """
[vehicle]
model = "kinematic"
""", name="tiny")


def _fake_metrics(n: int) -> dict:
    """The metrics of a fake run of n vehicles that arrived safely."""
    return {"arrived": True, "collisions": 0, "groundings": 0, "n_vehicles": n,
            "min_separation_m": 4.0, "min_shore_distance_m": 50.0, "centroid_xte_rms_m": 0.5}


@dataclasses.dataclass(frozen=True)
class SlowRunKillingOnce:
    """Fake run: sleeps; the run with ``kill_n`` vehicles and ``kill_seed`` SIGKILLs its worker
    the first time it runs."""

    log: str
    marker: str
    kill_seed: int
    kill_n: int = 3
    sleep_s: float = 0.25

    def __call__(self, sc) -> dict:
        n = sc.initial.n_vehicles
        with open(self.log, "a") as fh:
            fh.write(f"{n},{sc.sim.seed},{os.getpid()}\n")
        time.sleep(self.sleep_s)
        if n == self.kill_n and sc.sim.seed == self.kill_seed and not os.path.exists(self.marker):
            Path(self.marker).write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return {**_fake_metrics(n), "pid": os.getpid()}


def test_worker_killed_mid_sweep_is_rescheduled(tmp_path):
    from distributed import Client, LocalCluster

    (tmp_path / "tiny.toml").write_text(TINY)
    spec = parse_sweep('name = "kill"\nbase = "tiny.toml"\nseeds = 2\n'
                       "[axes]\nn_vehicles = [1, 2, 3, 4, 5]\n", "kill.toml", str(tmp_path))
    log, marker = tmp_path / "calls.log", tmp_path / "killed"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids_before = set(client.run(os.getpid).values())
        res = run_sweep(spec, tmp_path / "out", client=client, summary=False,
                        run_fn=SlowRunKillingOnce(str(log), str(marker), seed_for(0, 0)))
    assert marker.exists(), "the fake never killed its worker"
    assert int(marker.read_text()) in pids_before
    assert (res.n_runs, res.n_ok, res.n_error) == (10, 10, 0)
    df = load_runs(tmp_path / "out" / "runs.csv")
    assert sorted(df.run_id) == [f"r{i:04d}" for i in range(10)]  # every run, once
    assert df.run_id.is_unique and (df.status == "ok").all()
    # the killed run was attempted again (on a live worker) and recorded from the retry
    killed_pid = int(marker.read_text())
    assert set(df.pid) - {killed_pid} and killed_pid not in set(df[df.n_vehicles == 3].pid)
    assert len(log.read_text().splitlines()) >= 11


@dataclasses.dataclass(frozen=True)
class FastRun:
    """Fake run: returns at once."""

    def __call__(self, sc) -> dict:
        return _fake_metrics(sc.initial.n_vehicles)


def test_a_sweep_quiets_its_own_cluster_before_closing_it(tmp_path, monkeypatch):
    """The cluster a sweep starts has distributed's loggers turned to CRITICAL on every
    worker just before it closes (the heartbeat that races the shutdown would print a
    traceback after a sweep that went well, dask/distributed#7192)."""
    import logging

    from usvswarm.sweep import runner

    marks = tmp_path / "quieted"
    marks.mkdir()

    runner_quiet = runner._quiet_shutdown

    def quiet_and_mark():
        runner_quiet()
        level = logging.getLogger("distributed").level
        (marks / f"{os.getpid()}").write_text(str(level))

    monkeypatch.setattr(runner, "_quiet_shutdown", quiet_and_mark)
    (tmp_path / "tiny.toml").write_text(TINY)
    spec = parse_sweep('name = "quiet"\nbase = "tiny.toml"\nseeds = 1\n'
                       "[axes]\nn_vehicles = [1, 2]\n", "quiet.toml", str(tmp_path))
    res = run_sweep(spec, tmp_path / "out", workers=2, summary=False, run_fn=FastRun())
    assert (res.n_runs, res.n_ok) == (2, 2)
    levels = [int(p.read_text()) for p in marks.iterdir()]
    assert len(levels) == 2 and all(lv == logging.CRITICAL for lv in levels)

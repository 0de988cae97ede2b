"""The example sweep files parse, and examples/robustness.toml spans what issue 10 asks of
its evidence (at least 1000 runs, both laws, N 2-20, GNSS 0-1 m correlated 0-60 s, loss
0-30 %, latency 0-1 s, currents 0-0.3 m/s in several directions)."""

from __future__ import annotations

from pathlib import Path

import pytest

from usvswarm.sweep.spec import load_sweep, sample_points

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize("name", ["sweep_example.toml", "robustness.toml",
                                  "robustness-wide.toml"])
def test_example_sweeps_parse(name):
    spec = load_sweep(EXAMPLES / name)
    assert spec.n_runs > 0


def test_robustness_sweep_spans_the_issue_space():
    spec = load_sweep(EXAMPLES / "robustness.toml")
    assert spec.n_runs >= 1000
    points = sample_points(spec)
    span = {k: (min(p[k] for p in points), max(p[k] for p in points)) for k in points[0]}
    assert span["n_vehicles"][0] <= 3 and span["n_vehicles"][1] >= 19
    assert span["gnss_noise_m"][0] < 0.05 and span["gnss_noise_m"][1] > 0.95
    assert span["gnss_tau_s"][0] < 3.0 and span["gnss_tau_s"][1] > 57.0
    assert span["packet_loss"][1] > 0.28 and span["latency_s"][1] > 0.95
    assert span["current_speed_mps"] == (0.0, 0.3)
    assert len({p["current_direction_deg"] for p in points}) >= 4
    assert {law.value for law in spec.axes.safety} == {"paper", "barrier"}

"""Issue 10 item 3: with reference shaping (the default) 10 Otters get references they can
follow, with separation and cross-track error no worse than the paper's raw references."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_references import figures  # noqa: E402

from usvswarm.params.vehicles import OtterParams  # noqa: E402


def test_ten_otters_get_references_they_can_follow():
    raw = figures(10, 1000.0, mechanism=False)
    shaped = figures(10, 1000.0, mechanism=True)
    r_max_deg = np.degrees(OtterParams().max_yaw_rate_radps)
    assert raw["heading_ref_rate_p99_deg_s"] > r_max_deg  # the limit cycle the issue saw
    assert shaped["heading_ref_rate_p99_deg_s"] < r_max_deg
    assert shaped["heading_tracking_rms_deg"] < 3.0
    assert shaped["min_separation_m"] >= raw["min_separation_m"]
    assert shaped["steady_xte_rms_m"] <= raw["steady_xte_rms_m"] + 0.01
    assert shaped["arrived"] and raw["arrived"]

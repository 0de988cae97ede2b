"""Regenerate docs/demo.png: the demo run (3 Otters through the Portsmouth entrance).

    python scripts/make_readme_figure.py
"""

from pathlib import Path

import numpy as np

import usvswarm as us


def main():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = us.load_scenario("portsmouth")
    grid = us.portsmouth()
    plan = us.plan_scenario(sc, grid)
    result = us.simulate_scenario(sc, plan)
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2), dpi=100)
    us.SimResult.plot(result, grid=grid, path=plan.path, ax=axes[0])
    us.SimResult.plot(result, grid=grid, path=plan.path, ax=axes[1])
    # zoom: the first minutes, where the line-abreast swarm aggregates onto the path
    k = np.searchsorted(result.t, 240.0)
    pts = result.positions[:k].reshape(-1, 2)
    lo, hi = pts.min(0) - 20, pts.max(0) + 20
    span = max(hi - lo)
    mid = (lo + hi) / 2
    axes[1].set_xlim(mid[0] - span / 2, mid[0] + span / 2)
    axes[1].set_ylim(mid[1] - span / 2, mid[1] + span / 2)
    axes[0].set_title("3 USVs, Portsmouth Harbour entrance (A*, 72 m safety)")
    axes[1].set_title("first 4 minutes: aggregation onto the path")
    out = Path(__file__).resolve().parents[1] / "docs" / "demo.png"
    fig.tight_layout()
    fig.savefig(out)
    print(out)


if __name__ == "__main__":
    main()

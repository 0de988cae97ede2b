"""Physical limits shared by several parameter sections (numba-free, stdlib only)."""

from __future__ import annotations

#: the fastest USV speed through water a run or a plan takes (m/s): faster than any surface
#: craft (1e300 m/s ended in a compile error of the time-cost search); also the largest
#: velocity uncertainty the barrier filter takes (``BarrierParams.velocity_uncertainty_mps``)
#: and the fastest scripted ship (``params.traffic.MAX_SHIP_SPEED_MPS``)
USV_SPEED_MAX_MPS = 100.0

"""Offline-layer defaults (numba-free)."""

from __future__ import annotations

#: Safety distance around the USV for constrained A*, m: the paper's 20 px at 1 px = 3.6 m
#: (Singh et al. 2020, Sect. 2.3.5 "20 pixels" and Fig. 10 "one pixel representing 3.6 m"), 72 m.
SAFETY_M_DEFAULT = 72.0

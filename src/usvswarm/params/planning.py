"""Offline-layer defaults (numba-free)."""

from __future__ import annotations

#: Safety distance around the USV for constrained A*, m: the paper's 20 px at 1 px = 3.6 m
#: (Singh et al. 2020, Sect. 3.1, Portsmouth map), i.e. 72 m.
SAFETY_M_DEFAULT = 72.0

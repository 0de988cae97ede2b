"""Small pure-numpy geometry helpers (angles)."""

from __future__ import annotations

import numpy as np

__all__ = ["wrap_angle"]


def wrap_angle(a):
    """Wrap an angle (rad, scalar or array) to [-pi, pi): ``(a + pi) mod 2 pi - pi``."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi

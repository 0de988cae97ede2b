"""Small pure-numpy geometry helpers (angles, rotations)."""

from __future__ import annotations

import numpy as np


def wrap_angle(a):
    """Wrap an angle (rad, scalar or array) to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def rotation(theta: float) -> np.ndarray:
    """2x2 rotation matrix R(theta) taking body/path axes to the east-north frame."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def unwrap_heading(psi: np.ndarray, axis: int = 0) -> np.ndarray:
    """Unwrap a heading time series (rad) for plotting."""
    return np.unwrap(psi, axis=axis)

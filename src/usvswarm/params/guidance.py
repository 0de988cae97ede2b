"""Guidance parameters (numba-free once the guidance helper's module lands)."""

# TEMPORARY shim: replaced by the guidance helper's module at merge
from usvswarm.guidance.swarm import NeighbourMethod, SwarmParams  # noqa: F401
from usvswarm.guidance.virtual_target import VirtualTargetParams  # noqa: F401

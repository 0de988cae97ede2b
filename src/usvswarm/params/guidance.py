# TEMPORARY shim: replaced by the guidance helper's module at merge
from usvswarm.guidance.swarm import (  # noqa: F401
    SW_ALPHA, SW_BETA, SW_EPS, SW_ETA, SW_KSAT, SW_SPEED_MAX, SW_VISIBILITY, NeighbourMethod,
    SwarmParams,
)
from usvswarm.guidance.virtual_target import VirtualTargetParams  # noqa: F401

"""usvswarm.environment: sea-current fields (uniform, gridded) sampled at map positions."""

from usvswarm.environment.currents import (
    CurrentField,
    GridCurrent,
    UniformCurrent,
    check_current_field,
    direction_to_vector,
    sample_grid_current,
    vector_to_direction,
)

__all__ = [
    "CurrentField",
    "UniformCurrent",
    "GridCurrent",
    "sample_grid_current",
    "check_current_field",
    "direction_to_vector",
    "vector_to_direction",
]

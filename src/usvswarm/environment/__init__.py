"""usvswarm.environment: sea-current fields (uniform, gridded) sampled at map positions."""

# The public names are listed once, in usvswarm.environment.currents.
from usvswarm.environment import currents as _currents
from usvswarm.environment.currents import *  # noqa: F403

__all__ = list(_currents.__all__)

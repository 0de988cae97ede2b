"""Typed errors of usvswarm.

Every error a user can cause derives from :class:`UsvSwarmError`; the CLI turns
these into one line on stderr and exit code 2.
"""

from __future__ import annotations


class UsvSwarmError(Exception):
    """Base class of every error usvswarm raises on purpose."""


class MapError(UsvSwarmError, ValueError):
    """A map could not be read, built or is inconsistent (file, resolution, bbox...)."""


class PlanningError(UsvSwarmError, ValueError):
    """The planner was given an unusable query."""


class BlockedEndpointError(PlanningError):
    """Start or goal is on land, inside the safety zone or off the map."""


class NoPathError(PlanningError):
    """No admissible path connects start and goal."""


class ScenarioError(UsvSwarmError, ValueError):
    """A scenario file or value is invalid; the message names the key path."""


class GuidanceError(UsvSwarmError, ValueError):
    """Invalid guidance parameters or inputs (the message names the value)."""


class SimulationError(UsvSwarmError, RuntimeError):
    """The simulation diverged (non-finite state); the message names time and vehicle."""


class ExportError(UsvSwarmError, ValueError):
    """A run folder cannot be exported in the requested format."""

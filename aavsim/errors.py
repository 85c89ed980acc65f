"""Typed exceptions of aavsim, all under one root class :class:`AavsimError`.

The CLI turns every :class:`AavsimError` into one line on stderr and exit code 2; anything
else is a bug.
"""

from __future__ import annotations


class AavsimError(Exception):
    """Root of every error aavsim raises on purpose."""


class ConfigError(AavsimError):
    """A scenario file, a sweep or an option is invalid.

    The message always names the source (file or option), the field and what is allowed:
    ``"my.toml: river.c1_mps: expected a number >= 0, got 'fast'"``.
    """

    def __init__(self, source: str, field: str, allowed: str) -> None:
        self.source = source
        self.field = field
        self.allowed = allowed
        super().__init__(f"{source}: {field}: {allowed}")


class UnknownNameError(AavsimError):
    """A planner, fidelity, scenario, camera or preset name that does not exist."""

    def __init__(self, kind: str, name: str, allowed: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.allowed = tuple(allowed)
        super().__init__(f"unknown {kind} {name!r}; allowed: {', '.join(self.allowed)}")


class PhysicsError(AavsimError):
    """The physics diverged (NaN, MuJoCo warning); ends the episode with a recorded reason."""


class RenderError(AavsimError):
    """Offscreen rendering is unavailable (no GL library loads) or failed."""


class PlannerError(AavsimError):
    """A planner was given a belief it cannot plan on."""

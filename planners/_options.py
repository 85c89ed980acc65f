"""Turn a planner's keyword options into its frozen config dataclass, with clear errors."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar

from aavsim.config import build_options

C = TypeVar("C")


def build_config(cls: type[C], options: Mapping[str, Any], planner: str) -> C:
    """Validate ``options`` into ``cls`` with :func:`aavsim.config.build_options`.

    Raises:
        ConfigError: ``"planner <name>: <field>: <what is allowed>"``.
    """
    return build_options(cls, options, f"planner {planner}")

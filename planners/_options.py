"""Turn a planner's keyword options into its frozen config dataclass, with clear errors."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, TypeVar

from aavsim.errors import ConfigError

C = TypeVar("C")


def build_config(cls: type[C], options: Mapping[str, Any], planner: str) -> C:
    """``cls(**options)`` after checking names, types and positivity.

    Integer fields must be >= 1 (or the field's ``metadata["min"]``), float fields > 0.

    Raises:
        ConfigError: ``"planner <name>: <field>: <what is allowed>"``.
    """
    source = f"planner {planner}"
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    clean: dict[str, Any] = {}
    for key, value in options.items():
        if key not in fields:
            raise ConfigError(source, key, f"unknown option; allowed: {', '.join(fields)}")
        default = getattr(cls, key, None)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(source, key, f"expected true or false, got {value!r}")
        elif isinstance(default, int):
            lo = int(fields[key].metadata.get("min", 1))
            if isinstance(value, bool) or not isinstance(value, int) or value < lo:
                raise ConfigError(source, key, f"expected an integer >= {lo}, got {value!r}")
        elif isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ConfigError(source, key, f"expected a number > 0, got {value!r}")
            value = float(value)
        clean[key] = value
    return cls(**clean)

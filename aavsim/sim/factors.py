"""The true world's fidelity as three separate factors, and the presets that name combinations.

- ``vehicles``: ``kinematic`` (the paper's eqs 19–21) or ``mujoco`` (the physics vehicle and its
  low-level controller);
- ``victims``: ``paper`` (eq 5's constant-velocity random walk), ``current`` (carried by the true
  river current plus the turbulent perturbation of :mod:`aavsim.drift`, in numpy) or
  ``mujoco`` (floating bodies in the physics scene);
- ``sensing``: ``paper`` (only sinking hides a victim) or ``ray`` (plus the line of sight,
  :meth:`aavsim.sim.truth.Truth.line_of_sight`: the terrain must not block the segment from the
  vehicle's mast to the victim's top and, for ``mujoco`` victims, the victim's top must be at
  the surface). With kinematic vehicles the line is marched through the known terrain grid
  (:func:`aavsim.terrain.line_of_sight`; on the V's two planes nothing above them is hidden);
  in the MuJoCo world it is ``mj_ray`` against the heightfield, which agrees with the march.

``mujoco`` victims live in a MuJoCo scene, so they need ``mujoco`` vehicles (with numpy victims
the ray goes to each victim's point at the surface). Presets:
``kinematic`` = kinematic/paper/paper, ``mujoco`` = mujoco/mujoco/ray; any other combination
is recorded as fidelity ``custom``. The planner's model is not a factor of the true world: it is
the scenario's ``[planner_model]``, and the planner's belief depends on these factors only
through the observations.
"""

from __future__ import annotations

from dataclasses import dataclass

from aavsim.errors import ConfigError, UnknownNameError

VEHICLES = ("kinematic", "mujoco")
VICTIMS = ("paper", "current", "mujoco")
SENSING = ("paper", "ray")
#: The names of the three factors, in the order they are recorded.
FACTOR_NAMES = ("vehicles", "victims", "sensing")
#: The fidelity recorded for a combination that is not a preset.
CUSTOM = "custom"


@dataclass(frozen=True)
class Factors:
    """One combination of the three factors of the true world (see the module docstring)."""

    vehicles: str = "kinematic"
    victims: str = "paper"
    sensing: str = "paper"

    @property
    def fidelity(self) -> str:
        """The preset's name when this combination is one, else ``"custom"``."""
        return next((name for name, f in PRESETS.items() if f == self), CUSTOM)

    @property
    def physics_scene(self) -> bool:
        """Whether the true world has a MuJoCo scene (``mujoco`` vehicles)."""
        return self.vehicles == "mujoco"

    def as_dict(self) -> dict[str, str]:
        """``{"vehicles": ..., "victims": ..., "sensing": ...}``."""
        return {"vehicles": self.vehicles, "victims": self.victims, "sensing": self.sensing}

    def label(self) -> str:
        """``vehicles/victims/sensing``, e.g. ``"mujoco/mujoco/ray"``."""
        return f"{self.vehicles}/{self.victims}/{self.sensing}"


#: ``--fidelity`` presets.
PRESETS: dict[str, Factors] = {
    "kinematic": Factors("kinematic", "paper", "paper"),
    "mujoco": Factors("mujoco", "mujoco", "ray"),
}


def allowed(name: str, vehicles: str) -> tuple[str, ...]:
    """The values factor ``name`` (``victims`` or ``sensing``) may take with ``vehicles``."""
    if name == "victims":
        return VICTIMS if vehicles == "mujoco" else ("paper", "current")
    return SENSING


def check(factors: Factors, source: str = "") -> Factors:
    """Refuse unknown names and combinations that cannot exist; return ``factors``.

    Raises:
        UnknownNameError: a name that is not a value of its factor.
        ConfigError: a combination that cannot exist, naming the values allowed with the rest
            (``"--victims: mujoco: needs a MuJoCo scene; with vehicles kinematic allowed:
            paper, current"``).
    """
    for name, values in zip(FACTOR_NAMES, (VEHICLES, VICTIMS, SENSING), strict=True):
        if getattr(factors, name) not in values:
            raise UnknownNameError(name, getattr(factors, name), values)
    ok_victims = allowed("victims", factors.vehicles)
    if factors.victims not in ok_victims:
        raise ConfigError(f"{source}victims", factors.victims,
                          f"needs a MuJoCo scene; with vehicles {factors.vehicles} allowed: "
                          f"{', '.join(ok_victims)}")
    ok_sensing = allowed("sensing", factors.vehicles)
    if factors.sensing not in ok_sensing:
        raise ConfigError(f"{source}sensing", factors.sensing,
                          f"casts rays in a MuJoCo scene; with vehicles {factors.vehicles} "
                          f"allowed: {', '.join(ok_sensing)}")
    return factors


def resolve(fidelity: str = "kinematic", *, vehicles: str | None = None, victims: str | None = None,
            sensing: str | None = None, source: str = "") -> Factors:
    """The factors of preset ``fidelity`` with any factor given here overriding the preset's.

    Args:
        fidelity: a preset name (``kinematic`` or ``mujoco``).
        vehicles, victims, sensing: overrides (``None``: the preset's).
        source: prefix of the factor names in error messages (``"--"`` for the CLI options).

    Raises:
        UnknownNameError: an unknown preset or factor value.
        ConfigError: a combination that cannot exist (see :func:`check`).
    """
    if fidelity not in PRESETS:
        raise UnknownNameError("fidelity", fidelity, tuple(PRESETS))
    base = PRESETS[fidelity]
    f = Factors(vehicles or base.vehicles, victims or base.victims, sensing or base.sensing)
    return check(f, source)


#: The fidelity ladder: one modelling gap closed per rung, from the paper's world to the full
#: MuJoCo world, as ``(rung name, factors)``.
LADDER: tuple[tuple[str, Factors], ...] = (
    ("paper world", Factors("kinematic", "paper", "paper")),
    ("victims current", Factors("kinematic", "current", "paper")),
    ("vehicles+victims mujoco", Factors("mujoco", "mujoco", "paper")),
    ("sensing ray", Factors("mujoco", "mujoco", "ray")),
)

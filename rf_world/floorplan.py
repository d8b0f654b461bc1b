"""The floor plan of a mission (`floorplan:` in `missions/*.yaml`): walls and openings.

Frozen, strictly validated pydantic models (docs/DESIGN.md section 3), plan frame metres. They are a
module of their own so that the geometry (`rf_world.geometry`) can be built on them while the
mission (`rf_world.mission`) checks its plan with that geometry: neither imports the other
back.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Floorplan", "FrozenModel", "Material", "NonNegative", "Opening", "OuterWalls",
           "Point", "Positive", "Wall"]

Material = Literal["concrete", "brick", "plasterboard", "wood", "glass"]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Point = tuple[float, float]


class FrozenModel(BaseModel):
    """Immutable, no unknown keys, no type coercion."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class OuterWalls(FrozenModel):
    thickness_m: Positive = 0.3
    material: Material = "concrete"


class Wall(FrozenModel):
    """A straight wall segment in the plan frame (metres)."""

    start: Point = Field(alias="from")
    end: Point = Field(alias="to")
    thickness_m: Positive = 0.2
    material: Material = "concrete"

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, populate_by_name=True)


class Opening(FrozenModel):
    """A door (open doorway, passable) or window (glass pane, not passable) cut into a wall."""

    kind: Literal["door", "window"]
    center: Point
    width_m: Positive
    material: Material | None = None
    thickness_m: Positive | None = None

    @property
    def passable(self) -> bool:
        return self.kind == "door"

    @property
    def pane_material(self) -> Material:
        """The material of the pane filling the opening (windows only)."""
        return self.material or "glass"

    @property
    def pane_thickness_m(self) -> float:
        return self.thickness_m if self.thickness_m is not None else 0.006


class Floorplan(FrozenModel):
    size_m: tuple[Positive, Positive]
    wall_height_m: Positive = 3.0
    outer_walls: OuterWalls = OuterWalls()
    walls: tuple[Wall, ...] = ()
    openings: tuple[Opening, ...] = ()

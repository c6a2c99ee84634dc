"""The scene: a validated, typed description of one aspiration run.

A YAML file is parsed into `Scene` before anything is built. Every rule a user can break is
checked here, and every failure is reported as one line naming the key path, the bad value
and what is allowed (`ConfigError`).
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class ConfigError(ValueError):
    """A scene that cannot be run. str() is one line per problem."""


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False, validate_default=True)


class Cell(Strict):
    diameter_um: Positive


class Pipette(Strict):
    inner_diameter_um: Positive
    wall_thickness_um: Positive | None = Field(None, description="default: half the inner radius")
    corner_radius_um: Positive | None = Field(None, description="mouth fillet; default 0.15 Rp (spec §2)")

    @property
    def inner_radius_um(self) -> float:
        return self.inner_diameter_um / 2

    @property
    def wall_um(self) -> float:
        return self.wall_thickness_um if self.wall_thickness_um is not None else 0.5 * self.inner_radius_um

    @property
    def corner_um(self) -> float:
        return self.corner_radius_um if self.corner_radius_um is not None else 0.15 * self.inner_radius_um

    @model_validator(mode="after")
    def _fillet_fits(self) -> Pipette:
        if self.corner_um >= self.wall_um:
            raise ValueError(
                f"corner_radius_um = {self.corner_um:g} must be smaller than wall_thickness_um = "
                f"{self.wall_um:g}: the mouth fillet has to fit inside the wall"
            )
        if self.corner_um > 0.5 * self.inner_radius_um:
            raise ValueError(
                f"corner_radius_um = {self.corner_um:g} must be at most half the inner radius "
                f"({0.5 * self.inner_radius_um:g} um)"
            )
        return self


class NeoHookeanMaterial(Strict):
    """(S3)-(S5): compressible neo-Hookean, incompressible at poissons_ratio = 0.5."""

    model: Literal["neo-hookean"]
    youngs_modulus_Pa: Positive
    poissons_ratio: Annotated[float, Field(ge=0.0, le=0.5, allow_inf_nan=False)]

    @property
    def shear_modulus_Pa(self) -> float:
        return self.youngs_modulus_Pa / (2 * (1 + self.poissons_ratio))


Material = NeoHookeanMaterial


class Loading(Strict):
    tare_pressure_Pa: Positive
    pressures_Pa: Annotated[list[Positive], Field(min_length=1)]

    @model_validator(mode="after")
    def _above_tare(self) -> Loading:
        for i, p in enumerate(self.pressures_Pa):
            if p < self.tare_pressure_Pa:
                raise ValueError(
                    f"pressures_Pa[{i}] = {p:g} is below tare_pressure_Pa = {self.tare_pressure_Pa:g}: "
                    "the tare holds the cell on the lip, so every pressure must be at least the tare"
                )
        return self


class MeshSettings(Strict):
    """Element sizes are in units of the pipette inner radius Rp."""

    element: Literal["quadrilateral", "triangle"] = "quadrilateral"
    mouth_size_over_Rp: Annotated[float, Field(gt=0, le=0.5)] = 0.05
    tongue_size_over_Rp: Annotated[float, Field(gt=0, le=1.0)] | None = None
    bulk_size_over_Rp: Annotated[float, Field(gt=0)] = 0.5
    refinement: Annotated[int, Field(ge=0, le=5)] = 0
    quadrature_degree: Annotated[int, Field(ge=2, le=12)] = 4
    mouth_band_over_Rp: Annotated[float, Field(gt=0)] = 1.0
    contact_margin_over_Rp: Annotated[float, Field(gt=0)] = 2.0

    def scaled(self, size: float) -> float:
        """Every refinement level halves every size."""
        return size / 2**self.refinement


class NewtonSettings(Strict):
    rtol: Positive = 1e-9
    atol: Positive = 1e-10
    max_iterations: Annotated[int, Field(ge=1, le=100)] = 8
    line_search: Literal["basic", "bt", "l2", "cp"] = "basic"


class SteppingSettings(Strict):
    """Load continuation; increments are measured in dp/E."""

    initial_increment: Annotated[float, Field(gt=0, le=1)] = 0.05
    min_increment: Annotated[float, Field(gt=0)] = 1e-5
    max_increment: Annotated[float, Field(gt=0)] = 0.25
    target_iterations: Annotated[int, Field(ge=2, le=20)] = 4
    growth: Annotated[float, Field(gt=1, le=4)] = 1.5
    cutback: Annotated[float, Field(gt=0, lt=1)] = 0.5


class ContactSettings(Strict):
    """Penalty eps in units of E/Rp; the onset band in units of E (contact pressure).
    augmented: update the contact multiplier after every accepted state (augmented Lagrangian
    along the continuation); false gives a plain penalty."""

    augmented: bool = True
    penalty_E_per_Rp: Positive = 1.0e3
    smoothing_band_E: Positive = 0.02
    max_penetration_over_Rp: Positive = 1.0e-3


class SealSettings(Strict):
    half_width_deg: Annotated[float, Field(gt=0, le=45)] = 5.0


class SeatingSettings(Strict):
    """The seating ladder: spring stiffnesses (E/Rp) at the soft penalty, then penalties up to the
    working value. The last spring step is always followed by a solve with no spring at all."""

    spring_E_per_Rp: Annotated[list[Positive], Field(min_length=1)] = [10.0, 1.0, 0.1, 1e-2, 1e-3, 1e-4]
    soft_penalty_E_per_Rp: Positive = 1.0e2


class SolverSettings(Strict):
    linear_solver: Literal["mumps", "superlu_dist"] = "mumps"
    newton: NewtonSettings = NewtonSettings()
    stepping: SteppingSettings = SteppingSettings()
    contact: ContactSettings = ContactSettings()
    seal: SealSettings = SealSettings()
    seating: SeatingSettings = SeatingSettings()


class OutputSettings(Strict):
    directory: str = "results"
    fields: bool = True


class Scene(Strict):
    cell: Cell
    pipette: Pipette
    material: Material
    loading: Loading
    mesh: MeshSettings = MeshSettings()
    solver: SolverSettings = SolverSettings()
    output: OutputSettings = OutputSettings()

    @model_validator(mode="after")
    def _cell_larger_than_pipette(self) -> Scene:
        if self.cell.diameter_um <= self.pipette.inner_diameter_um:
            raise ValueError(
                f"cell.diameter_um = {self.cell.diameter_um:g} must exceed pipette.inner_diameter_um = "
                f"{self.pipette.inner_diameter_um:g}: a smaller cell is sucked straight in"
            )
        return self

    @field_validator("material", mode="before")
    @classmethod
    def _known_model(cls, value: Any) -> Any:
        if isinstance(value, dict) and value.get("model") in ("viscoelastic", "biphasic"):
            raise ValueError(
                f"model '{value['model']}' is not available yet in this version: use 'neo-hookean'"
            )
        return value


def parse_scene(data: Any, source: str = "config") -> Scene:
    """Validate a mapping into a Scene or raise ConfigError with one line per problem."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the top level must be a mapping of sections (cell, pipette, ...)")
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise ConfigError("\n".join(_describe(err, data) for err in exc.errors())) from None


def load_scene(path: str | Path, overrides: dict[str, Any] | None = None) -> Scene:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}:{where}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    for dotted, value in (overrides or {}).items():
        _set_dotted(data, dotted, value)
    return parse_scene(data, str(path))


def _set_dotted(data: dict, dotted: str, value: Any) -> None:
    *parents, leaf = dotted.split(".")
    for key in parents:
        data = data.setdefault(key, {})
    data[leaf] = value


def _describe(err: dict, data: dict) -> str:
    """One line: key path, offending value, and what is allowed."""
    loc = [str(p) for p in err["loc"] if not str(p).startswith("function-")]
    key = _format_loc(loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        return f"{key}: unknown key{_did_you_mean(loc)}"
    if kind == "missing":
        return f"{key}: required key is missing"
    if kind == "value_error":
        message = str(err["msg"]).removeprefix("Value error, ")
        return f"{key}: {message}" if key else message
    value = err.get("input")
    shown = f"{value!r}" if not isinstance(value, dict) else "a mapping"
    return f"{key} = {shown}: {_explain(err)}"


def _format_loc(loc: list[str]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if part.isdigit() else (f".{part}" if out else part)
    return out


def _explain(err: dict) -> str:
    ctx = err.get("ctx") or {}
    kind = err["type"]
    bounds = {"greater_than": "must be > {gt}", "greater_than_equal": "must be >= {ge}",
              "less_than": "must be < {lt}", "less_than_equal": "must be <= {le}"}
    if kind in bounds:
        return bounds[kind].format(**ctx)
    if kind in ("float_parsing", "float_type", "int_parsing", "int_type", "int_from_float"):
        return "must be a number" if kind.startswith("float") else "must be a whole number"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected')}"
    if kind == "finite_number":
        return "must be a finite number"
    if kind == "too_short":
        return "must not be empty"
    return str(err["msg"])


def _did_you_mean(loc: list[str]) -> str:
    """Suggest the closest allowed key at that level of the schema."""
    model: Any = Scene
    for part in loc[:-1]:
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return ""
        model = field.annotation
    allowed = list(getattr(model, "model_fields", {}))
    close = difflib.get_close_matches(loc[-1], allowed, n=1)
    if close:
        return f" (did you mean '{close[0]}'?)"
    return f" (allowed: {', '.join(allowed)})" if allowed else ""

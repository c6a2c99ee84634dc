"""The scene: a validated, typed description of one aspiration run.

A YAML file is parsed into `Scene` before anything is built. Every rule a user can break is
checked here, and every failure is reported as one line naming the key path, the bad value
and what is allowed (`ConfigError`).
"""

from __future__ import annotations

import difflib
import stat
from os import PathLike
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, Field, Tag, ValidationError, model_validator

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
    corner_radius_um: Positive | None = Field(
        None,
        description="mouth edge rounding, as the radius of the circular fillet it stands for; default "
        "0.15 Rp (docs/model.md §2)",
    )
    outer_corner_radius_um: Positive | None = Field(
        None,
        description="rounding of the wall's outer edge (r = Ro, z = 0), as a fillet radius; default: the "
        "mouth's, capped so that both roundings fit on the end face (docs/model.md §2)",
    )
    fillet_exponent: Annotated[float, Field(ge=2.0, le=6.0, allow_inf_nan=False)] = Field(
        3.0,
        description="superellipse exponent n of both roundings: 2 is a circular fillet; n > 2 has no "
        "curvature jump where it meets the faces (docs/design.md), and n = 3 lies within 0.02 rf "
        "of the circle",
    )

    @property
    def inner_radius_um(self) -> float:
        return self.inner_diameter_um / 2

    @property
    def wall_um(self) -> float:
        return self.wall_thickness_um if self.wall_thickness_um is not None else 0.5 * self.inner_radius_um

    @property
    def corner_um(self) -> float:
        return self.corner_radius_um if self.corner_radius_um is not None else 0.15 * self.inner_radius_um

    def _extent(self, fillet_um: float) -> float:
        """How far a rounding reaches along the end face (its superellipse size)."""
        from meshes.pipette import superellipse_size

        return superellipse_size(fillet_um, self.fillet_exponent)

    @property
    def outer_corner_um(self) -> float:
        if self.outer_corner_radius_um is not None:
            return self.outer_corner_radius_um
        room = self.wall_um - self._extent(self.corner_um)  # what the mouth rounding leaves of the end face
        return min(self.corner_um, room * self.corner_um / self._extent(self.corner_um))

    @model_validator(mode="after")
    def _roundings_fit(self) -> Pipette:
        mouth = self._extent(self.corner_um)
        if mouth >= self.wall_um:
            raise ValueError(
                f"pipette.corner_radius_um = {self.corner_um:g} rounds {mouth:.3g} um of the end face, more than "
                f"pipette.wall_thickness_um = {self.wall_um:g}: use a smaller radius or a thicker wall"
            )
        if mouth > 0.5 * self.inner_radius_um:
            raise ValueError(
                f"pipette.corner_radius_um = {self.corner_um:g} rounds {mouth:.3g} um of the bore, more than half "
                f"the inner radius ({0.5 * self.inner_radius_um:g} um): use a smaller radius"
            )
        outer = self.outer_corner_radius_um
        if outer is not None and mouth + self._extent(outer) > self.wall_um:
            raise ValueError(
                f"pipette.outer_corner_radius_um = {outer:g} and the mouth's {self.corner_um:g} round "
                f"{mouth + self._extent(outer):.3g} um of the end face, more than pipette.wall_thickness_um = "
                f"{self.wall_um:g}: both roundings have to fit on it"
            )
        return self


# The solid's isochoric energies (forms.solid) and the keys each one has of its own; a key of
# one energy given with another is refused. aspiration.model.problem.SOLIDS builds each.
Energy = Literal["neo-hookean", "mooney-rivlin"]
ENERGY_KEYS: dict[str, tuple[str, ...]] = {"neo-hookean": (), "mooney-rivlin": ("second_invariant_share",)}
# `model: <energy>` is the elastic model with that energy, read as such (docs/model.md §4)
ELASTIC_ALIASES = ("neo-hookean", "mooney-rivlin")


class SolidMaterial(Strict):
    """The hyperelastic solid every material model has: E and nu (S3), its isochoric energy
    (`energy`) and its volumetric energy (`volumetric`), and the cortical tension on its surface."""

    model: str  # the physics; each material model narrows it to its own name
    youngs_modulus_Pa: Positive
    poissons_ratio: Annotated[float, Field(ge=0.0, le=0.5, allow_inf_nan=False)]
    energy: Energy = Field(
        "neo-hookean",
        description="the solid's isochoric energy W_iso, in every model: neo-hookean, G/2 (I1 - 3 J^(2/3)) as in "
        "(S4); mooney-rivlin, J^(2/3) [C10 (I1bar - 3) + C01 (I2bar - 3)] with second_invariant_share (not in the "
        "study; docs/model.md §4)",
    )
    second_invariant_share: Annotated[float, Field(ge=0.0, lt=1.0, allow_inf_nan=False)] | None = Field(
        None,
        description="energy: mooney-rivlin only, and required there: s = C01 / (C10 + C01), the share of the "
        "shear modulus G = 2 (C10 + C01) on the second invariant, in [0, 1); 0 is the neo-Hookean solid (S4)",
    )
    volumetric: Literal["quadratic", "log"] = Field(
        "quadratic",
        description="volumetric energy U(J): quadratic, kappa/2 (J - 1)^2 as in (S4); log, "
        "kappa/4 (J^2 - 1 - 2 ln J), the same to second order in J - 1 but with a barrier "
        "as J -> 0 (not in the study; docs/robustness.md)",
    )
    cortical_tension_N_per_m: NonNegative = Field(
        0.0,
        description="isotropic tension gamma of the cell's surface (the cortex), energy gamma x current area, "
        "on the whole cell surface; 0 = off, as in the study (cells: about 1e-5 to 1e-3; "
        "docs/robustness.md)",
    )

    @property
    def shear_modulus_Pa(self) -> float:
        return self.youngs_modulus_Pa / (2 * (1 + self.poissons_ratio))

    @property
    def inverse_bulk_over_shear(self) -> float:
        """G / kappa from (S3): 3 (1 - 2 nu) / (2 (1 + nu)), 0 when incompressible."""
        return 3 * (1 - 2 * self.poissons_ratio) / (2 * (1 + self.poissons_ratio))

    @model_validator(mode="after")
    def _energy_keys(self) -> SolidMaterial:
        own = ENERGY_KEYS[self.energy]
        chosen = f"material.energy = '{self.energy}'" + ("" if "energy" in self.model_fields_set else " (the default)")
        for energy, keys in ENERGY_KEYS.items():
            for key in keys:
                value = getattr(self, key)
                if key in own and value is None:
                    raise ValueError(f"{chosen} needs material.{key}: add it")
                if key not in own and value is not None:
                    raise ValueError(
                        f"material.{key} = {value:g} belongs to energy: {energy}, but {chosen}: remove it, "
                        f"or set material.energy: {energy}"
                    )
        return self


class ElasticMaterial(SolidMaterial):
    """The hyperelastic cell, (S3)-(S5) with the default energy: compressible for nu < 0.5,
    incompressible at nu = 0.5. `model: neo-hookean` and `model: mooney-rivlin` are read as this
    model with that energy."""

    model: Literal["elastic"]


class ViscoelasticMaterial(SolidMaterial):
    """(S6)-(S7): the solid in parallel with one upper-convected Maxwell mode, Gv = beta G."""

    model: Literal["viscoelastic"]
    beta: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    relaxation_time_s: Positive


class BiphasicMaterial(SolidMaterial):
    """(S8)-(S10): a solid skeleton, elastic (S4) or with the Maxwell mode (S6)-(S7) (`solid:
    viscoelastic`), saturated by a Darcy fluid of permeability k. The skeleton must be
    compressible (nu < 0.5): the fluid makes the mixture incompressible when it cannot drain.
    `solid: neo-hookean` is read as `solid: elastic` with energy: neo-hookean."""

    model: Literal["biphasic"]
    solid: Literal["elastic", "viscoelastic"] = Field(
        "elastic",
        description="the skeleton: elastic, or viscoelastic with beta and relaxation_time_s (S6)-(S7); its energy "
        "is material.energy",
    )
    permeability_m4_per_Ns: Positive
    poissons_ratio: Annotated[float, Field(ge=0.0, lt=0.5, allow_inf_nan=False)]
    beta: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    relaxation_time_s: Positive | None = None

    @model_validator(mode="after")
    def _solid_keys(self) -> BiphasicMaterial:
        given = [k for k in ("beta", "relaxation_time_s") if getattr(self, k) is not None]
        if self.solid == "viscoelastic" and len(given) < 2:
            missing = " and ".join(k for k in ("beta", "relaxation_time_s") if k not in given)
            raise ValueError(f"material.solid = 'viscoelastic' needs material.{missing}")
        if self.solid == "elastic" and given:
            raise ValueError(f"material.{given[0]} belongs to solid: viscoelastic (the solid here is elastic)")
        return self

    def drainage_time_s(self, pipette_radius_um: float) -> float:
        """The poroelastic time Rp^2 / (H_A k), H_A = kappa + 4 G / 3 (docs/model.md §4)."""
        G = self.shear_modulus_Pa
        aggregate = G / self.inverse_bulk_over_shear + 4 * G / 3
        return (pipette_radius_um * 1e-6) ** 2 / (aggregate * self.permeability_m4_per_Ns)


def _named_energy(material: dict, key: str) -> dict:
    """`key: <energy>` (model: or a biphasic solid:) as `key: elastic` with that energy; an energy
    key that says otherwise is refused rather than one of the two silently winning."""
    named, energy = material[key], material.get("energy", material[key])
    if energy != named:
        raise ValueError(
            f"material.{key} = '{named}' is the elastic {key} with energy: {named}, but material.energy = "
            f"{_clip(repr(energy))}: write material.{key}: elastic with the energy you mean"
        )
    return {**material, key: "elastic", "energy": named}


def canonical_material(data: Any) -> Any:
    """The material as the schema spells it: `model: neo-hookean | mooney-rivlin` is `model:
    elastic` with that energy, and a biphasic `solid: neo-hookean` is `solid: elastic`."""
    if not isinstance(data, dict):
        return data
    model = data.get("model")
    if isinstance(model, str) and model in ELASTIC_ALIASES:
        return _named_energy(data, "model")
    if model == "biphasic" and data.get("solid") == "neo-hookean":
        return _named_energy(data, "solid")
    return data


Material = Annotated[
    ElasticMaterial | ViscoelasticMaterial | BiphasicMaterial,
    Field(discriminator="model"),
    BeforeValidator(canonical_material),
]
TIME_DEPENDENT_MODELS = ("viscoelastic", "biphasic")


class Ramp(Strict):
    """Change the suction linearly to ramp_to_Pa (the total suction, at least the tare; the tare
    itself is a release) over over_s (0: a step)."""

    ramp_to_Pa: NonNegative
    over_s: NonNegative

    @property
    def duration_s(self) -> float:
        return self.over_s


class Hold(Strict):
    hold_s: Positive

    @property
    def duration_s(self) -> float:
        return self.hold_s


def _segment_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        return "ramp" if "ramp_to_Pa" in value else "hold" if "hold_s" in value else None
    return "ramp" if isinstance(value, Ramp) else "hold" if isinstance(value, Hold) else None


Segment = Annotated[
    Annotated[Ramp, Tag("ramp")] | Annotated[Hold, Tag("hold")],
    Discriminator(
        _segment_kind,
        custom_error_type="segment_kind",
        custom_error_message="each protocol entry is {ramp_to_Pa, over_s} or {hold_s}",
    ),
]
# Union tags that pydantic puts into error locations; they are not keys a user wrote.
_UNION_TAGS = {"elastic", "viscoelastic", "biphasic", "ramp", "hold"}


class Loading(Strict):
    """Equilibria (`pressures_Pa`) or a time protocol (`protocol`; time 0 is the end of the tare).
    Every pressure is the total suction below the bath, the tare's included."""

    tare_pressure_Pa: Positive
    pressures_Pa: Annotated[list[Positive], Field(min_length=1)] | None = None
    protocol: Annotated[list[Segment], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Loading:
        if (self.pressures_Pa is None) == (self.protocol is None):
            raise ValueError("give exactly one of loading.pressures_Pa (equilibria) or loading.protocol (in time)")
        targets = [(f"pressures_Pa[{i}]", p) for i, p in enumerate(self.pressures_Pa or [])]
        targets += [
            (f"protocol[{i}].ramp_to_Pa", s.ramp_to_Pa)
            for i, s in enumerate(self.protocol or [])
            if isinstance(s, Ramp)
        ]
        for key, p in targets:
            if p < self.tare_pressure_Pa:
                raise ValueError(
                    f"loading.{key} = {p:g} is below loading.tare_pressure_Pa = {self.tare_pressure_Pa:g}: "
                    "the tare holds the cell on the lip, so every pressure (a total suction) must be at least "
                    "the tare"
                )
        before = [("loading.tare_pressure_Pa", self.tare_pressure_Pa)]
        before += [(f"loading.pressures_Pa[{i}]", p) for i, p in enumerate(self.pressures_Pa or [])]
        for (was, p0), (key, p) in zip(before, before[1:]):
            if p == p0:
                raise ValueError(
                    f"{key} = {p:g} equals {was}: the suction is already there, so it would get no state of its "
                    "own; remove it"
                )
        return self

    @property
    def duration_s(self) -> float:
        return sum(segment.duration_s for segment in self.protocol or [])

    def suction_history(self) -> tuple[list[float], list[float]]:
        """The protocol's corners: times (s) and total suctions (Pa), from the tare at time 0;
        a step (over_s: 0) is two corners at one time."""
        times, suctions = [0.0], [self.tare_pressure_Pa]
        for segment in self.protocol or []:
            times.append(times[-1] + segment.duration_s)
            suctions.append(segment.ramp_to_Pa if isinstance(segment, Ramp) else suctions[-1])
        return times, suctions


def _require_ordered(section: str, settings: BaseModel, names: tuple[str, ...]) -> None:
    """Refuse bounds out of order (min <= initial <= max), naming both keys."""
    for low, high in zip(names, names[1:]):
        if getattr(settings, low) > getattr(settings, high):
            raise ValueError(
                f"{section}.{low} = {getattr(settings, low):g} exceeds {section}.{high} = {getattr(settings, high):g}: "
                f"give {' <= '.join(names)}"
            )


class MeshSettings(Strict):
    """Element sizes are in units of the pipette inner radius Rp; the mouth size is capped at the
    size of the mouth's rounding (a sharp lip refines its own mesh)."""

    element: Literal["quadrilateral", "triangle"] = "triangle"
    mouth_size_over_Rp: Annotated[float, Field(gt=0, le=0.5)] = 0.07
    tongue_size_over_Rp: Annotated[float, Field(gt=0, le=1.0)] | None = None
    bulk_size_over_Rp: Annotated[float, Field(gt=0)] = 0.7
    refinement: Annotated[int, Field(ge=0, le=5)] = 0
    quadrature_degree: Annotated[int, Field(ge=2, le=12)] = 4
    mouth_band_over_Rp: Annotated[float, Field(gt=0)] = 1.0
    contact_margin_over_Rp: Annotated[float, Field(gt=0)] = 2.0
    surface_size_over_Rp: Annotated[float, Field(gt=0, le=0.5)] | None = Field(
        None,
        description="a finer size on the surface of the mouth band (none: the mouth size), graded to the "
        "mouth size over surface_depth_over_Rp: the layer the lip squeezes; solver.accuracy default sets "
        "0.035 for an elastic or viscoelastic cell with nu > 0.45 (null turns it off)",
    )
    surface_depth_over_Rp: Annotated[float, Field(gt=0)] = 0.1
    volume_least_squares_over_G: Annotated[float, Field(ge=0, le=100, allow_inf_nan=False)] = Field(
        0.0,
        description="weight (units of G) of the pointwise volume constraint's residual squared, added to "
        "the u-p solid's energy: consistent (zero where J = Jhat(p)), it holds J element by element "
        "where the P1 pressure does not; 0 = off (docs/robustness.md)",
    )

    @model_validator(mode="after")
    def _band_within_margin(self) -> MeshSettings:
        if self.mouth_band_over_Rp > self.contact_margin_over_Rp:
            raise ValueError(
                f"mesh.mouth_band_over_Rp = {self.mouth_band_over_Rp:g} exceeds mesh.contact_margin_over_Rp = "
                f"{self.contact_margin_over_Rp:g}: the fine band covers surface that can reach the glass only; "
                "raise contact_margin_over_Rp to at least the band"
            )
        return self

    def scaled(self, size: float) -> float:
        """Every refinement level halves every size."""
        return size / 2**self.refinement


class NewtonSettings(Strict):
    """Damped Newton (aspiration.solver.newton): converged when the residual norm falls below
    max(rtol x its first value, atol); max_iterations is a safeguard, not a target (a step
    that carries an element of the surface over the lip takes 20-50; with the sliding correction
    half of the limit goes to the corrected attempt, the whole of it to the plain one)."""

    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-9  # of the first residual: 1 would accept any start
    atol: Annotated[float, Field(gt=0, lt=1e-3)] = 1e-10  # nondimensional residual norm
    max_iterations: Annotated[int, Field(ge=1, le=400)] = 60


class SteppingSettings(Strict):
    """Load continuation; increments are measured in dp/E."""

    initial_increment: Annotated[float, Field(gt=0, le=1)] = 0.2
    min_increment: Annotated[float, Field(gt=0)] = 1e-4
    max_increment: Annotated[float, Field(gt=0)] = 1.0
    target_iterations: Annotated[int, Field(ge=2, le=50)] = 8
    growth: Annotated[float, Field(gt=1, le=4)] = 2.0
    cutback: Annotated[float, Field(gt=0, lt=1)] = 0.5
    max_states: Annotated[int, Field(ge=10)] = 5000  # a run that needs more has stalled

    @model_validator(mode="after")
    def _ordered(self) -> SteppingSettings:
        _require_ordered("solver.stepping", self, ("min_increment", "initial_increment", "max_increment"))
        return self


class TimeSteppingSettings(Strict):
    """Time steps of protocol runs, in units of the scene's time scale: the relaxation time, or
    the poroelastic time Rp^2 / (H_A k) where that is shorter or there is no relaxation; the step
    also follows the Newton effort and the local error estimates of the history."""

    initial_over_time_scale: Annotated[float, Field(gt=0)] = 0.01
    min_over_time_scale: Annotated[float, Field(gt=0)] = 1e-7
    max_over_time_scale: Annotated[float, Field(gt=0)] = 10.0
    ramp_steps: Annotated[int, Field(ge=1)] = 4
    # make bench: 4x tighter changes L(t) by less than the contact noise floor (1e-4 creep, 6e-4 biphasic)
    stress_tolerance_over_G: Positive = 4e-3
    volume_tolerance: Positive = 1.2e-2  # local error of J per step (biphasic)
    fixed_step_s: Positive | None = Field(None, description="constant steps (verification); no adaptivity")

    @model_validator(mode="after")
    def _ordered(self) -> TimeSteppingSettings:
        names = ("min_over_time_scale", "initial_over_time_scale", "max_over_time_scale")
        _require_ordered("solver.time_stepping", self, names)
        return self


class DarcySettings(Strict):
    """Nitsche penalty gamma (times k / h) for the free-surface pressure, and the contact
    pressure (units of E) over which the surface turns from free (p prescribed) to sealed.
    lumen_pressure: 'pipette' (docs/model.md §4: p = -dp on the lumen side, so fluid seeps through the
    cell into the pipette) or 'bath' (p = 0 on the whole free surface: no seepage, and the
    drained limit is the compressible elastic cell; a verification switch)."""

    nitsche_penalty: Positive = 20.0
    contact_onset_E: Positive = 0.01
    lumen_pressure: Literal["pipette", "bath"] = "pipette"


class ContactSettings(Strict):
    """Penalty contact (forms.contact): stiffness penalty_factor G / h, h the cell size, so the
    penetration falls with the mesh; the onset band of the contact pressure is in units of E.
    max_penetration_over_Rp only triggers a warning: the CSV has the penetration of every state."""

    penalty_factor: Positive = 300.0
    smoothing_band_E: Positive = 0.02
    sealed_over_suction: Positive = Field(
        1.0,
        description="contact pressure, in units of the suction, over which the suction fades out as the surface "
        "presses on the glass: it acts on the free lumen-side surface, the glass carries the rest",
    )
    max_penetration_over_Rp: Positive = 5.0e-3
    sliding_correction: bool = Field(
        True,
        description="put the Newton iterate's pressed surface nodes back on the curved lip after each step "
        "(aspiration.solver.sliding): the same equilibria in fewer, larger steps; false: plain damped Newton",
    )


class SealSettings(Strict):
    half_width_deg: Annotated[float, Field(gt=0, le=45)] = 5.0


class SeatingSettings(Strict):
    """The seating ladder: a weak axial spring (units of E/Rp) holds the cell while the tare pulls it
    onto the lip; each solve starts from the last, and the ladder ends with the spring removed (where
    that fails, the spring is relaxed tenfold more first, down to 1e-4 E/Rp)."""

    spring_E_per_Rp: Annotated[list[Positive], Field(min_length=1)] = [10.0, 0.1]
    rtol: Annotated[float, Field(gt=0, lt=1)] = Field(
        1e-3,
        description="the rungs shape the path only, so each is solved to this fraction of its first residual; "
        "the tare state itself, with the spring removed, to solver.newton.rtol",
    )

    @model_validator(mode="after")
    def _decreasing(self) -> SeatingSettings:
        ladder = self.spring_E_per_Rp
        for i, (above, spring) in enumerate(zip(ladder, ladder[1:]), 1):
            if not spring < above:
                raise ValueError(
                    f"solver.seating.spring_E_per_Rp[{i}] = {spring:g} is not below the rung before it "
                    f"({above:g}): the ladder relaxes the spring, so give decreasing values"
                )
        return self


class SolverSettings(Strict):
    """accuracy: a preset of the mesh and time tolerances (aspiration.model.presets: fast 2%, default
    0.5%, reference 0.05% in L, from make bench); keys a scene sets itself win."""

    accuracy: Literal["fast", "default", "reference"] = "default"
    linear_solver: Literal["mumps", "superlu_dist"] = "mumps"
    newton: NewtonSettings = NewtonSettings()
    stepping: SteppingSettings = SteppingSettings()
    time_stepping: TimeSteppingSettings = TimeSteppingSettings()
    contact: ContactSettings = ContactSettings()
    darcy: DarcySettings = DarcySettings()
    seal: SealSettings = SealSettings()
    seating: SeatingSettings = SeatingSettings()
    refine_on_stop: Annotated[int, Field(ge=0, le=4)] = Field(
        2,
        description="how many times `aspirate run` repeats a stopped equilibrium run with every element "
        "size divided by sqrt 2 (aspiration.mesh_check), first widening the mouth band where the contact "
        "outgrew it: a finer mesh that completes is the result, and stops that agree on every level are "
        "reported as the model's. A run that completes with its contact past the band's end is repeated on "
        "a wider band too, which is then the result; 0: off",
    )


class OutputSettings(Strict):
    directory: str = "results"
    fields: bool = True
    times_s: list[Positive] | None = Field(
        None, description="times guaranteed a row (protocol runs; after 0, the tare)"
    )


class FitParameter(Strict):
    """A fitted material parameter: where the search starts and the box it stays in."""

    initial: Annotated[float, Field(allow_inf_nan=False)]
    bounds: list[Annotated[float, Field(allow_inf_nan=False)]] = Field(description="[lower, upper]")

    @model_validator(mode="after")
    def _inside_bounds(self) -> FitParameter:
        if len(self.bounds) != 2 or not self.bounds[0] < self.bounds[1]:
            raise ValueError(f"bounds = {self.bounds}: give [lower, upper] with lower < upper")
        lower, upper = self.bounds
        if not lower <= self.initial <= upper:
            raise ValueError(
                f"initial = {self.initial:g} is outside bounds [{lower:g}, {upper:g}]: start inside the box"
            )
        return self


# the lowest bound each fitted parameter admits: moduli and times are positive, beta may reach 0
FIT_LOWER_LIMITS = {
    "youngs_modulus_Pa": ("> 0", 0.0, False),
    "beta": (">= 0", 0.0, True),
    "relaxation_time_s": ("> 0", 0.0, False),
}
FIT_MODEL_PARAMETERS = {
    "elastic": ("youngs_modulus_Pa",),
    "viscoelastic": ("youngs_modulus_Pa", "beta", "relaxation_time_s"),
}


class FitParameters(Strict):
    """The material parameters to fit (at least one); the others keep their material values."""

    youngs_modulus_Pa: FitParameter | None = None
    beta: FitParameter | None = None
    relaxation_time_s: FitParameter | None = None

    @model_validator(mode="after")
    def _some_and_physical(self) -> FitParameters:
        if not self.fitted:
            raise ValueError(f"name at least one of {', '.join(FIT_LOWER_LIMITS)}")
        for name, p in self.fitted.items():
            text, limit, inclusive = FIT_LOWER_LIMITS[name]
            if p.bounds[0] < limit or (p.bounds[0] == limit and not inclusive):
                raise ValueError(f"{name}.bounds = {p.bounds}: the lower bound must be {text}")
        return self

    @property
    def fitted(self) -> dict[str, FitParameter]:
        return {name: getattr(self, name) for name in FIT_LOWER_LIMITS if getattr(self, name) is not None}


class FitSettings(Strict):
    """`aspirate fit`: least squares of the aspiration length against a measured curve
    (docs/fitting.md). Fitted parameters may be left out of `material`: their initial values
    stand in there."""

    data: str = Field(
        description="CSV with time_s,length_um (creep) or pressure_Pa,length_um (equilibria); "
        "a relative path is relative to the config file's folder"
    )
    parameters: FitParameters
    derivative_step: Annotated[float, Field(gt=0, le=0.1)] = Field(
        0.01, description="relative finite-difference step of the parameters that need extra solves"
    )
    tolerance: Annotated[float, Field(gt=0, lt=1)] = Field(
        1e-3, description="stop when a step changes the parameters or the cost by less than this, relatively"
    )
    max_evaluations: Annotated[int, Field(ge=2)] = Field(
        40, description="residual evaluations per least-squares pass (each new E or beta costs one solve)"
    )


def _fitted_into_material(data: Any) -> Any:
    """Fitted parameters left out of `material` take their initial values there."""
    if (
        not isinstance(data, dict)
        or not isinstance(data.get("fit"), dict)
        or not isinstance(data.get("material"), dict)
    ):
        return data
    parameters = data["fit"].get("parameters")
    if not isinstance(parameters, dict):
        return data
    material = dict(data["material"])
    model = material.get("model")
    model = "elastic" if isinstance(model, str) and model in ELASTIC_ALIASES else model
    own = FIT_MODEL_PARAMETERS.get(model, ()) if isinstance(model, str) else ()
    for name, p in parameters.items():  # only the model's own keys: others get their own error later
        if name in own and isinstance(p, dict) and isinstance(p.get("initial"), int | float):
            material.setdefault(name, p["initial"])
    return {**data, "material": material}


class Scene(Strict):
    cell: Cell
    pipette: Pipette
    material: Material
    loading: Loading
    mesh: MeshSettings = MeshSettings()
    solver: SolverSettings = SolverSettings()
    output: OutputSettings = OutputSettings()
    fit: FitSettings | None = None

    @model_validator(mode="before")
    @classmethod
    def _fit_initials(cls, data: Any) -> Any:
        return _fitted_into_material(data)

    @model_validator(mode="before")
    @classmethod
    def _accuracy_preset(cls, data: Any) -> Any:
        from aspiration.model.presets import apply_preset

        return apply_preset(data)

    @model_validator(mode="after")
    def _cell_larger_than_pipette(self) -> Scene:
        if self.cell.diameter_um <= self.pipette.inner_diameter_um:
            raise ValueError(
                f"cell.diameter_um = {self.cell.diameter_um:g} must exceed pipette.inner_diameter_um = "
                f"{self.pipette.inner_diameter_um:g}: a smaller cell is sucked straight in"
            )
        return self

    @model_validator(mode="after")
    def _tension_leaves_a_cell(self) -> Scene:
        """The tension shrinks the stress-free sphere (docs/robustness.md); it must leave a cell
        that exists and is larger than the pipette, or seating has nothing to start from."""
        gamma = self.material.cortical_tension_N_per_m
        if gamma == 0:
            return self
        from aspiration.model.free_sphere import free_sphere_stretch_of

        key, diameter = f"material.cortical_tension_N_per_m = {gamma:g}", self.cell.diameter_um
        try:
            stretch = free_sphere_stretch_of(self)
        except ValueError:
            raise ValueError(
                f"{key} crushes the {diameter:g} um cell under its own Laplace pressure (no "
                "equilibrium): use a smaller tension"
            ) from None
        if stretch * diameter <= self.pipette.inner_diameter_um:
            raise ValueError(
                f"{key} shrinks the cell to {stretch * diameter:.3g} um, no larger than "
                f"pipette.inner_diameter_um = {self.pipette.inner_diameter_um:g}: use a smaller "
                "tension or a larger cell"
            )
        return self

    @model_validator(mode="after")
    def _least_squares_has_a_constraint(self) -> Scene:
        weight = self.mesh.volume_least_squares_over_G
        if weight > 0 and self.material.model == "biphasic":
            raise ValueError(
                f"mesh.volume_least_squares_over_G = {weight:g} weighs the u-p solid's volume constraint, "
                "and a biphasic cell has none (its p is the fluid's): remove it"
            )
        return self

    @model_validator(mode="after")
    def _loading_fits_model(self) -> Scene:
        timed = self.material.model in TIME_DEPENDENT_MODELS
        if timed and self.loading.protocol is None:
            raise ValueError(
                f"loading.protocol is required for material.model = '{self.material.model}' "
                "(a time-dependent material needs a pressure history, not equilibria)"
            )
        if not timed and self.loading.protocol is not None:
            raise ValueError(
                "loading.protocol needs a time-dependent material (model: viscoelastic or biphasic); "
                "for model: elastic give loading.pressures_Pa"
            )
        if self.output.times_s and self.loading.protocol is None:
            raise ValueError(
                "output.times_s is for protocol runs (times in s); equilibria write every requested "
                "pressure already: remove output.times_s"
            )
        for i, t in enumerate(self.output.times_s or []):
            if t > self.loading.duration_s:
                raise ValueError(
                    f"output.times_s[{i}] = {t:g} is after the end of the protocol ({self.loading.duration_s:g} s)"
                )
        return self

    @model_validator(mode="after")
    def _fit_fits_model(self) -> Scene:
        if self.fit is None:
            return self
        model = self.material.model
        allowed = FIT_MODEL_PARAMETERS.get(model)
        if allowed is None:
            raise ValueError(
                f"fit: material.model = '{model}' cannot be fitted yet; fit supports "
                f"{' and '.join(FIT_MODEL_PARAMETERS)}"
            )
        if model == "elastic" and self.material.cortical_tension_N_per_m > 0:
            raise ValueError(
                f"material.cortical_tension_N_per_m = {self.material.cortical_tension_N_per_m:g}: the "
                "elastic fit reads one continuation as L(dp/E) for every E, which a tension (a scale "
                "gamma / (E Rp) of its own) breaks; set it to 0 to fit"
            )
        for name in self.fit.parameters.fitted:
            if name not in allowed:
                raise ValueError(
                    f"fit.parameters.{name}: material.model = '{model}' has no {name}; fit {', '.join(allowed)}"
                )
        protocol = self.loading.protocol
        if protocol is not None and not (
            len(protocol) == 2 and isinstance(protocol[0], Ramp) and isinstance(protocol[1], Hold)
        ):
            raise ValueError(
                f"loading.protocol: a creep fit needs one ramp then one hold (got {len(protocol)} "
                "segments): the time rescaling of docs/fitting.md holds for a single suction step"
            )
        if protocol is not None and protocol[0].ramp_to_Pa <= self.loading.tare_pressure_Pa:
            raise ValueError(
                f"loading.protocol[0].ramp_to_Pa = {protocol[0].ramp_to_Pa:g}: a creep fit needs a "
                "suction step above the tare"
            )
        return self


def parse_scene(data: Any, source: str = "config") -> Scene:
    """Validate a mapping into a Scene or raise ConfigError with one line per problem."""
    if isinstance(data, dict) and "base" in data and "cell" not in data:
        raise ConfigError(
            f"{source}: this is a sweep file (base, grid or scenes), not a scene: run it with 'aspirate sweep {source}'"
        )
    return validate_mapping(
        Scene, data, f"{source}: the top level must be a mapping of sections (cell, pipette, ...)", describe_error
    )


def validate_mapping(model: type[BaseModel], data: Any, not_a_mapping: str, describe) -> Any:
    """model.model_validate(data), or a ConfigError: `not_a_mapping` if data is not a mapping,
    else one line per distinct problem, each from describe(error)."""
    if not isinstance(data, dict):
        raise ConfigError(not_a_mapping)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError("\n".join(dict.fromkeys(describe(err) for err in exc.errors()))) from None


# Hostile input fails before it costs time or memory: a scene is a few hundred bytes and a few
# levels deep, so these bounds are far above any real one.
MAX_CONFIG_BYTES = 1 << 20
MAX_YAML_DEPTH = 50
MAX_YAML_NODES = 100_000  # counted with every alias expanded: an alias bomb stops here


def read_text(
    path: str | Path, max_bytes: int = MAX_CONFIG_BYTES, error: type[Exception] = None, missing: str = "no such file"
) -> str:
    """The UTF-8 text of a regular file, or one line in `error` (ConfigError by default) saying
    why not: missing, a directory, a device or pipe (reading it could block), a symlink loop,
    unreadable, larger than max_bytes (checked before reading), or not UTF-8 text."""
    path, error = Path(path), error or ConfigError
    try:
        info = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: {missing}") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{path}: is a directory, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{path}: is not a regular file (a device, pipe or socket)")
    too_large = f"{path}: larger than {max_bytes} bytes: not a file this command reads"
    if info.st_size > max_bytes:
        raise error(too_large)
    try:
        with path.open("rb") as f:
            raw = f.read(max_bytes + 1)  # a file that grows while read still stops at the cap
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise error(too_large)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a text file (line {raw[: exc.start].count(b'\n') + 1} is not UTF-8)") from None
    if "\0" in text:
        raise error(f"{path}: not a text file (it holds NUL bytes)")
    return text


class _Refused(yaml.YAMLError):
    """A YAML document refused while it is composed, before anything is built from it."""

    def __init__(self, problem: str, mark):
        super().__init__(problem)
        self.problem, self.problem_mark = problem, mark


class BoundedLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses, while composing the node graph (aliases still shared), a
    document nested deeper than MAX_YAML_DEPTH, one that stands for more than MAX_YAML_NODES
    nodes once its aliases are expanded, and an alias inside its own anchor (a cycle)."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._expanded: dict[int, int] = {}  # id(node) -> the nodes it stands for

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):  # the anchored node, shared: its size is known unless it is open
            event = self.peek_event()
            if event.anchor in self.anchors and id(self.anchors[event.anchor]) not in self._expanded:
                raise _Refused("an alias refers to the node that holds it (a cycle)", event.start_mark)
            return super().compose_node(parent, index)
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise _Refused(f"nested deeper than {MAX_YAML_DEPTH} levels", self.peek_event().start_mark)
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        else:
            children = node.value if isinstance(node, yaml.SequenceNode) else []
        self._expanded[id(node)] = 1 + sum(self._expanded[id(c)] for c in children)
        if self._expanded[id(node)] > MAX_YAML_NODES:
            raise _Refused(
                f"stands for more than {MAX_YAML_NODES} values once its aliases are expanded", node.start_mark
            )
        return node


def read_yaml(path: str | Path) -> Any:
    """A YAML file's content, or a one-line ConfigError (see read_text; bad YAML with its line;
    too deep, too many values or a cyclic alias, refused before they are expanded)."""
    path = Path(path)
    text = read_text(path)
    if not text.strip() or all(line.lstrip().startswith("#") for line in text.splitlines() if line.strip()):
        raise ConfigError(f"{path}: empty file (nothing but blank lines and comments)")
    try:
        return yaml.load(text, Loader=BoundedLoader)
    except _Refused as exc:
        raise ConfigError(f"{path}: line {exc.problem_mark.line + 1}: refused: {exc.problem}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}:{where}: not valid YAML ({getattr(exc, 'problem', None) or exc})") from None
    except (ValueError, OverflowError) as exc:  # a value YAML parses but Python cannot hold (a date, a huge int)
        raise ConfigError(f"{path}: a value cannot be read ({_clip(str(exc))})") from None


def load_scene(path: str | PathLike[str], overrides: dict[str, Any] | None = None) -> Scene:
    path = Path(path)
    data = read_yaml(path)
    for dotted, value in (overrides or {}).items():
        set_dotted(data, dotted, value)
    return parse_scene(data, str(path))


def set_dotted(data: dict, dotted: str, value: Any) -> None:
    """data[a][b][c] = value for dotted = "a.b.c", creating missing sections; ConfigError if a
    section on the way is a value."""
    *parents, leaf = dotted.split(".")
    for depth, key in enumerate(parents):
        data = data.setdefault(key, {})
        if not isinstance(data, dict):
            where = ".".join(parents[: depth + 1])
            raise ConfigError(f"{dotted}: {where} is a value ({data!r}), not a section with keys")
    data[leaf] = value


def describe_error(err: dict, root: type[BaseModel] | None = None) -> str:
    """One line: key path, offending value, and what is allowed. `root` is the model that was
    validated (the Scene unless given), where an unknown key looks for its did-you-mean."""
    loc = [str(p) for p in err["loc"] if not str(p).startswith("function-") and str(p) not in _UNION_TAGS]
    key = format_key(loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        return f"{key}: unknown key{_did_you_mean(loc, root or Scene)}"
    if kind == "missing":
        return f"{key}: required key is missing"
    if kind == "value_error":
        message = str(err["msg"]).removeprefix("Value error, ")
        # a model's own check names its keys in full already ("pipette.corner_radius_um = ...")
        return f"{key}: {message}" if key and not message.startswith(f"{key}.") else message
    value = err.get("input")
    if kind == "union_tag_invalid":  # the tag is the offending key, not the whole mapping
        key, value = f"{key}.{_union_key(err)}", err.get("ctx", {}).get("tag")
    shown = _clip(repr(value)) if not isinstance(value, dict) else "a mapping"
    return f"{key} = {shown}: {explain_error(err)}"


def _union_key(err: dict) -> str:
    return str(err.get("ctx", {}).get("discriminator", "")).strip("'")


def _clip(text: str, width: int = 60) -> str:
    """At most `width` characters: a message quotes a value, not a whole file."""
    return text if len(text) <= width else text[: width - 3] + "..."


def format_key(loc: list[str]) -> str:
    out = ""
    for part in map(_clip, loc):
        out += f"[{part}]" if part.isdigit() else (f".{part}" if out else part)
    return out


def explain_error(err: dict) -> str:
    ctx = err.get("ctx") or {}
    kind = err["type"]
    bounds = {
        "greater_than": "must be > {gt}",
        "greater_than_equal": "must be >= {ge}",
        "less_than": "must be < {lt}",
        "less_than_equal": "must be <= {le}",
    }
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
    if kind == "union_tag_invalid":
        return f"must be one of {ctx.get('expected_tags')}"
    return str(err["msg"])


def _did_you_mean(loc: list[str], root: type[BaseModel]) -> str:
    """Suggest the closest allowed key at that level of the schema."""
    models: list[Any] = [root]
    for part in loc[:-1]:
        fields = [m.model_fields[part] for m in models if part in getattr(m, "model_fields", {})]
        if not fields:
            return ""
        models = _models_in(fields[0].annotation)
    allowed = sorted({name for m in models for name in getattr(m, "model_fields", {})})
    close = difflib.get_close_matches(loc[-1], allowed, n=1)
    if close:
        return f" (did you mean '{close[0]}'?)"
    return f" (allowed: {', '.join(allowed)})" if allowed else ""


def _models_in(annotation: Any) -> list[Any]:
    """The pydantic models an annotation can hold (through Annotated, unions and lists)."""
    import typing

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models_in(arg)]

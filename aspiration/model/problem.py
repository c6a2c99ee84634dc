"""Compose forms/ into the aspiration problem of a scene: fields, residuals, and their knobs.

Only what the scene needs is built. An elastic scene has the mixed u-p solid of its energy,
suction on the lumen side of the seal and penalty contact, and the cortical tension if it is on;
the seating residual adds the axial spring. Every parameter that changes during a run (suction,
spring, seal angle) and every length of the pipette is a Constant, so each residual compiles
once per element family and is reused.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import dolfinx_solver  # noqa: F401

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from aspiration.model.config import TIME_DEPENDENT_MODELS, Scene, SolidMaterial
from aspiration.model.free_sphere import free_sphere_stretch_of
from aspiration.model.geometry import Geometry
from aspiration.model.history import History, MaxwellHistory, RateMonitor
from aspiration.model.scales import Scales
from forms.biphasic import Darcy, total_first_piola
from forms.contact import PenaltyContact, PipetteProfile, RoundedEdgeGap, free_surface_weight
from forms.equilibrium import mixed_solid_work, stress_power
from forms.kinematics import current_position, deformation_gradient, radius
from forms.maxwell import MaxwellMode
from forms.mooney_rivlin import MooneyRivlin
from forms.neo_hookean import NeoHookean
from forms.pressure_load import Seal, angle_of_point, suction_work
from forms.solid import MixedSolid
from forms.spring import axial_spring_energy
from forms.surface_tension import surface_energy
from meshes import PipetteWall, RoundedEdge, Tags, place_cell


@dataclass
class Knobs:
    """The run-time parameters of the residual, all nondimensional Constants."""

    suction: fem.Constant  # dp / G
    spring: fem.Constant  # k Rp / G (seating residual only)
    seal_angle: fem.Constant  # theta_s (rad), see forms.pressure_load
    seal_half_width: fem.Constant


@dataclass
class MixedState:
    """The mixed (u, p) unknown on the cell's mesh, with its kinematics as UFL expressions."""

    geometry: Geometry
    W: fem.FunctionSpace
    w: fem.Function  # the mixed (u, p) unknown

    @property
    def reference_position(self):
        return ufl.SpatialCoordinate(self.geometry.mesh)

    @property
    def displacement(self):
        return ufl.split(self.w)[0]

    @property
    def pressure(self):
        return ufl.split(self.w)[1]

    @property
    def current_position(self):
        return current_position(self.displacement, self.reference_position)

    @property
    def deformation_gradient(self):
        return deformation_gradient(self.displacement, self.reference_position)


@dataclass
class AspirationProblem(MixedState):
    knobs: Knobs
    material: MixedSolid
    contact: PenaltyContact
    seal: Seal
    residual: ufl.Form
    seating_residual: ufl.Form
    bcs: list
    history: History | None = None  # time-dependent scenes only
    darcy: Darcy | None = None  # biphasic scenes only
    fluid_outflow: ufl.core.expr.Expr | None = None  # outward fluid flux density on the surface (x R ds)

    @property
    def maxwell(self) -> MaxwellHistory | None:
        return None if self.history is None else self.history.maxwell

    def elastic_stress(self):
        """The solid's stress: with the u-p pressure, or for the biphasic skeleton with the
        pressure its volumetric energy gives."""
        F = self.deformation_gradient
        if self.darcy is not None:
            return self.material.cauchy_stress(F, self.material.constrained_pressure(F))
        return self.material.cauchy_stress(F, self.pressure)

    def cauchy_stress(self):
        """(S6) and (S8): elastic stress, plus the Maxwell stress, minus the fluid pressure."""
        sigma = self.elastic_stress()
        if self.maxwell is not None:
            sigma = sigma + self.maxwell.stress
        if self.darcy is not None:
            sigma = sigma - self.pressure * ufl.Identity(3)
        return sigma


def taylor_hood_space(mesh) -> fem.FunctionSpace:
    """Q2/Q1 on quadrilaterals, P2/P1 on triangles: inf-sup stable for u-p (docs/model.md §7)."""
    cell = mesh.basix_cell()
    quadratic = basix.ufl.element("Lagrange", cell, 2, shape=(2,))
    linear = basix.ufl.element("Lagrange", cell, 1)
    return fem.functionspace(mesh, basix.ufl.mixed_element([quadratic, linear]))


@dataclass
class Parts(MixedState):
    """What every residual term is built from, built once: the unknown and its kinematics, the
    scene's numbers as Constants on the mesh, the knobs, the contact, the seal and the history.
    Each *_term below adds one physical ingredient to the residual."""

    scene: Scene
    knobs: Knobs
    material: MixedSolid
    contact: PenaltyContact
    seal: Seal
    history: History | None

    def constant(self, value: float) -> fem.Constant:
        return fem.Constant(self.geometry.mesh, PETSc.ScalarType(value))

    @property
    def tests(self):
        return ufl.TestFunctions(self.W)

    @property
    def N(self):
        return ufl.FacetNormal(self.geometry.mesh)

    def variation(self, energy) -> ufl.Form:
        """The residual of an energy (a form) in the mixed unknown."""
        return ufl.derivative(energy, self.w, ufl.TestFunction(self.W))


def build_problem(scene: Scene, geometry: Geometry) -> AspirationProblem:
    parts = _parts(scene, geometry)
    darcy = None
    if scene.material.model == "biphasic":
        darcy = Darcy(parts.constant(permeability(scene)), parts.history.dt)
    residual = solid_term(parts, fluid=darcy is not None) + contact_term(parts) + suction_term(parts)
    outflow = None
    if darcy is not None:
        fluid, outflow = fluid_term(parts, darcy)
        residual += fluid
    anchor = None
    if scene.material.cortical_tension_N_per_m > 0:  # off (the study's model): nothing reaches the forms
        tension, anchor = tension_term(parts, fluid=darcy is not None)
        residual += tension
    seating = residual + spring_term(parts, anchor)
    return AspirationProblem(
        geometry, parts.W, parts.w, parts.knobs, parts.material, parts.contact, parts.seal, residual, seating,
        axis_condition(parts), parts.history, darcy, outflow,
    )  # fmt: skip


def _parts(scene: Scene, geometry: Geometry) -> Parts:
    mesh, scales = geometry.mesh, Scales.of(scene)

    def constant(value: float) -> fem.Constant:
        return fem.Constant(mesh, PETSc.ScalarType(value))

    W = taylor_hood_space(mesh)
    w = fem.Function(W, name="state")
    knobs = Knobs(
        suction=constant(0.0),
        spring=constant(0.0),
        seal_angle=constant(0.0),
        seal_half_width=constant(math.radians(scene.solver.seal.half_width_deg)),
    )
    contact_cfg = scene.solver.contact
    stiffness = constant(contact_cfg.penalty_factor) / geometry.cell_size
    contact = PenaltyContact(
        pipette_profile(geometry.wall, constant), stiffness, constant(scales.from_E(contact_cfg.smoothing_band_E))
    )
    centre = geometry.fillet_centre
    seal = Seal((constant(centre[0]), constant(centre[1])), knobs.seal_angle, knobs.seal_half_width)
    # the seal starts where the undeformed sphere touches the fillet
    knobs.seal_angle.value = angle_of_point(centre, geometry.placement.touch_point)
    history = build_history(scene, geometry, MixedState(geometry, W, w).deformation_gradient, constant)
    return Parts(geometry, W, w, scene, knobs, solid_of(scene.material, constant), contact, seal, history)


def solid_term(parts: Parts, *, fluid: bool) -> ufl.Form:
    """The solid's stress power: the mixed u-p energy's variation ((S4)/(S5) in u, the constraint
    in p), or for the biphasic cell (S8), the skeleton as a displacement-only solid minus the
    fluid pressure p; plus the Maxwell mode's stress (S6) when there is one."""
    F, (v, q), X, dx = parts.deformation_gradient, parts.tests, parts.reference_position, parts.geometry.dx
    maxwell = None
    if parts.history is not None and parts.history.maxwell is not None:
        maxwell = parts.history.maxwell.mode.first_piola(maxwell_pullback(parts.history, F), F)
    if fluid:
        skeleton = parts.material.compressible_first_piola(F)
        if maxwell is not None:
            skeleton = skeleton + maxwell
        return stress_power(total_first_piola(skeleton, F, parts.pressure), v, X) * dx
    least_squares = parts.scene.mesh.volume_least_squares_over_G
    solid = mixed_solid_work(parts.material, F, parts.pressure, v, q, X, least_squares) * dx
    if maxwell is not None:
        solid += stress_power(maxwell, v, X) * dx
    return solid


def contact_term(parts: Parts) -> ufl.Form:
    """The penalty's energy on the candidate surface, varied."""
    R = radius(parts.reference_position)
    return parts.variation(parts.contact.energy(parts.current_position) * R * parts.geometry.ds_contact)


def suction_term(parts: Parts) -> ufl.Form:
    """The suction on the free lumen-side surface: where the cell is pressed on the glass harder
    than the suction pulls, the glass carries the whole normal traction (the ramp's band keeps
    the fade finite at a small tare)."""
    knobs, contact, x = parts.knobs, parts.contact, parts.current_position
    F, X, (v, _) = parts.deformation_gradient, parts.reference_position, parts.tests
    sealed = parts.constant(parts.scene.solver.contact.sealed_over_suction) * knobs.suction + contact.smoothing
    free = free_surface_weight(contact.pressure(x), sealed)
    return suction_work(knobs.suction, parts.seal, x, F, v, X, parts.N, free) * parts.geometry.ds_contact


def fluid_term(parts: Parts, darcy: Darcy) -> tuple[ufl.Form, ufl.core.expr.Expr]:
    """(S9) with the pressure conditions of docs/model.md §4, by Nitsche on the whole outer surface:
    p = -dp on the lumen side of the seal, 0 on the bath side, no flux where the cell touches
    the pipette (the weight falls to 0 with the contact pressure). Returns the residual and the
    outward flux density that makes the discrete mass balance exact (q = 1 in the residual)."""
    scene, geometry, history = parts.scene, parts.geometry, parts.history
    F, p, x = parts.deformation_gradient, parts.pressure, parts.current_position
    X, N, (_, q) = parts.reference_position, parts.N, parts.tests
    F_old = deformation_gradient(history.previous_displacement, X)
    penalty = scene.solver.darcy.nitsche_penalty * darcy.permeability / geometry.cell_size
    onset = parts.constant(Scales.of(scene).from_E(scene.solver.darcy.contact_onset_E))
    weight = free_surface_weight(parts.contact.pressure(x), onset)
    lumen = scene.solver.darcy.lumen_pressure == "pipette"
    target = -parts.knobs.suction * parts.seal.lumen_indicator(x) if lumen else 0.0
    # Row scaling dt / (1 + dt k) keeps the p-equations O(1) from undrained (dt k << 1: they
    # read J - J_n + dt k div grad p) to drained (dt k >> 1: div grad p + ...); it does not
    # change the solution, only the conditioning and what Newton's tolerance measures.
    scale = history.dt / (1 + history.dt * darcy.permeability)
    residual = scale * (
        darcy.mass_balance(F, F_old, p, q, X) * geometry.dx
        + darcy.nitsche_pressure(F, p, q, target, weight, penalty, N, X) * geometry.ds_outer
    )
    return residual, darcy.nitsche_pressure(F, p, 1.0, target, weight, penalty, N, X)


def tension_term(parts: Parts, *, fluid: bool) -> tuple[ufl.Form, ufl.core.expr.Expr]:
    """The cortical tension on the whole cell surface, touching the glass or not (a total
    traction for the biphasic cell). Seating then starts from the free sphere's exact shrink;
    returns the term and the anchor the seating spring holds the cell at."""
    scene, geometry, X = parts.scene, parts.geometry, parts.reference_position
    tension = Scales.of(scene).tension(scene.material.cortical_tension_N_per_m)
    term = parts.variation(surface_energy(parts.constant(tension), parts.displacement, X, parts.N) * geometry.ds_outer)
    start = shrunk_start(parts.w, geometry, free_sphere_stretch_of(scene), tension, fluid=fluid)
    parts.knobs.seal_angle.value = angle_of_point(geometry.fillet_centre, start.touch_point)
    anchor = (parts.constant(start.stretch) - 1) * X[1] + parts.constant(start.shift)
    return term, anchor


def spring_term(parts: Parts, anchor) -> ufl.Form:
    """The seating spring on the whole surface, holding the cell at anchor (its start if None)."""
    energy = (
        axial_spring_energy(parts.knobs.spring, parts.displacement, anchor)
        * radius(parts.reference_position)
        * parts.geometry.ds_outer
    )
    return parts.variation(energy)


def axis_condition(parts: Parts) -> list:
    """u_r = 0 on the axis."""
    mesh = parts.geometry.mesh
    axis = parts.geometry.facet_tags.find(int(Tags.AXIS))
    radial = parts.W.sub(0).sub(0)
    axis_dofs = fem.locate_dofs_topological(radial, mesh.topology.dim - 1, axis)
    return [fem.dirichletbc(PETSc.ScalarType(0.0), axis_dofs, radial)]


# each isochoric energy of the schema (config.ENERGY_KEYS), G = 1 (stresses in units of G),
# built from the material's keys; every material model has one
SOLIDS: dict[str, Callable[[SolidMaterial, Callable[[float], fem.Constant], fem.Constant], MixedSolid]] = {
    "neo-hookean": lambda mat, constant, b: NeoHookean(constant(1.0), b, mat.volumetric),
    "mooney-rivlin": lambda mat, constant, b: MooneyRivlin(
        constant(1.0), constant(mat.second_invariant_share), b, mat.volumetric
    ),
}


def solid_of(material: SolidMaterial, constant: Callable[[float], fem.Constant]) -> MixedSolid:
    """The material's hyperelastic solid with its energy and (S3)'s moduli, whatever the model: the
    elastic cell, the elastic stress sigma_e of (S6), or the skeleton of (S8)."""
    return SOLIDS[material.energy](material, constant, constant(material.inverse_bulk_over_shear))


def pipette_profile(wall: PipetteWall, constant) -> PipetteProfile:
    """forms.contact's gap for the wall, its lengths as Constants."""

    def edge(e: RoundedEdge) -> RoundedEdgeGap:
        return RoundedEdgeGap(
            (constant(e.centre[0]), constant(e.centre[1])), constant(e.size), e.toward_r, constant(e.exponent)
        )

    return PipetteProfile(constant(wall.outer_radius), edge(wall.mouth), edge(wall.outer))


@dataclass(frozen=True)
class ShrunkStart:
    """u = (l - 1) X + (0, shift): the sphere shrunk by l about its centre, touching the fillet."""

    stretch: float
    shift: float
    touch_point: tuple[float, float]


def shrunk_start(w: fem.Function, geometry: Geometry, stretch: float, tension: float, *, fluid: bool) -> ShrunkStart:
    """Start seating from the sphere shrunk homogeneously by the tension (a free sphere's exact
    state) and moved back onto the fillet. From the undeformed sphere the seating spring holds
    the shrunk cell off the lip and lets it fall onto it in one jump when it is relaxed (Newton
    fails there). p is the Laplace pressure; a biphasic cell's fluid is drained at the tare."""
    placement = geometry.placement
    shrunk = place_cell(stretch * placement.cell_radius, geometry.wall)
    shift = shrunk.centre_z - stretch * placement.centre_z  # x = l (X - c) + c'
    w.sub(0).interpolate(lambda x: np.vstack([(stretch - 1) * x[0], (stretch - 1) * x[1] + shift]))
    if not fluid:
        laplace = 2 * tension / shrunk.cell_radius
        w.sub(1).interpolate(lambda x: np.full(x.shape[1], laplace))
    w.x.scatter_forward()
    return ShrunkStart(stretch, shift, shrunk.touch_point)


def maxwell_pullback(history: History, F):
    """S_{n+1} as a function of the current deformation gradient."""
    X = ufl.SpatialCoordinate(history.previous_displacement.function_space.mesh)
    F_old = deformation_gradient(history.previous_displacement, X)
    return history.maxwell.mode.updated_pullback(history.maxwell.pullback, F_old, F, history.dt)


def permeability(scene: Scene) -> float:
    """k G / Rp^2 in 1/s: (S9) with pressures in units of G, lengths of Rp, time in seconds."""
    scales = Scales.of(scene)
    rp_m = scales.length_um * 1e-6
    return scene.material.permeability_m4_per_Ns * scales.stress_Pa / rp_m**2


def time_scale_s(scene: Scene) -> float:
    """The shortest time scale the scene has: lambda, and/or the poroelastic Rp^2 / (H_A k)."""
    mat = scene.material
    scales = []
    if getattr(mat, "relaxation_time_s", None) is not None:
        scales.append(mat.relaxation_time_s)
    if mat.model == "biphasic":
        scales.append(mat.drainage_time_s(scene.pipette.inner_radius_um))
    return min(scales)


def build_history(scene: Scene, geometry: Geometry, F, constant) -> History | None:
    """u_n, dt and the Maxwell stress for the time-dependent models; None for elastic scenes."""
    mat = scene.material
    if mat.model not in TIME_DEPENDENT_MODELS:
        return None
    mesh = geometry.mesh
    X = ufl.SpatialCoordinate(mesh)
    previous = fem.Function(fem.functionspace(mesh, ("Lagrange", 2, (2,))), name="previous_displacement")
    F_old = deformation_gradient(previous, X)
    tolerances = scene.solver.time_stepping
    history = History(previous, constant(1.0), time_scale_s(scene))
    if getattr(mat, "relaxation_time_s", None) is not None:
        tensor = basix.ufl.quadrature_element(mesh.basix_cell(), value_shape=(3, 3), degree=geometry.quadrature_degree)
        pullback = fem.Function(fem.functionspace(mesh, tensor), name="maxwell_pullback")
        points = pullback.function_space.element.interpolation_points
        mode = MaxwellMode(constant(mat.beta), constant(mat.relaxation_time_s))  # Gv = beta G, G = 1
        history.maxwell = MaxwellHistory(mode, pullback, None, None)
        S_new = maxwell_pullback(history, F)
        history.maxwell.updated = fem.Expression(S_new, points)
        history.maxwell.stress = mode.cauchy_stress(S_new, F)
        # exponential midpoint: local error dt^3 |df/dt| / (12 lambda)   (forms.maxwell)
        history.monitors.append(
            RateMonitor(
                fem.Expression(mode.forcing_rate(F_old, F, history.dt), points),
                pullback.function_space,
                order=3,
                coefficient=1 / (12 * mat.relaxation_time_s),
                tolerance=tolerances.stress_tolerance_over_G,
            )
        )
    if mat.model == "biphasic":
        scalar = basix.ufl.quadrature_element(mesh.basix_cell(), value_shape=(), degree=geometry.quadrature_degree)
        space = fem.functionspace(mesh, scalar)
        # backward Euler on J: local error dt^2 |J''| / 2
        history.monitors.append(
            RateMonitor(
                fem.Expression((ufl.det(F) - ufl.det(F_old)) / history.dt, space.element.interpolation_points),
                space,
                order=2,
                coefficient=0.5,
                tolerance=tolerances.volume_tolerance,
            )
        )
    return history

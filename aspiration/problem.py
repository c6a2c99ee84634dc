"""Compose forms/ into the aspiration problem of a scene: fields, residuals, and their knobs.

Only what the scene needs is built. An elastic scene has the mixed u-p neo-Hookean solid,
suction on the lumen side of the seal and penalty contact; the seating residual adds the axial
spring. Every parameter that changes during a run (suction, penalty, spring, seal angle) is a
Constant, so each residual compiles once per element family and is reused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import basix.ufl
import numpy as np
import ufl
from mpi4py import MPI

import dolfinx_solver  # noqa: F401
from dolfinx import fem
from petsc4py import PETSc

from aspiration.config import Scene
from aspiration.geometry import Geometry
from aspiration.scales import Scales
from forms.contact import AugmentedLagrangianContact, PipetteProfile
from forms.equilibrium import mixed_solid_work, stress_power
from forms.kinematics import current_position, deformation_gradient, radius
from forms.maxwell import MaxwellMode, local_error
from forms.neo_hookean import NeoHookean
from forms.pressure_load import Seal, angle_of_point, suction_work
from forms.spring import axial_spring_energy
from meshes import Tags


@dataclass
class Knobs:
    """The run-time parameters of the residual, all nondimensional Constants."""

    suction: fem.Constant  # dp / G
    penalty: fem.Constant  # eps Rp / G
    spring: fem.Constant  # k Rp / G (seating residual only)
    seal_angle: fem.Constant  # theta_s (rad), see forms.pressure_load
    seal_half_width: fem.Constant


@dataclass
class MaxwellState:
    """History of the Maxwell mode (S6)-(S7): S_n at the quadrature points, u_n, and dt.

    `commit` makes the accepted state the start of the next step; before the first step after
    the tare S_n = 0 (the mode is relaxed at the end of the tare) and u_n is the tare state.
    """

    mode: MaxwellMode
    pullback: fem.Function  # S_n, in a quadrature space
    previous_displacement: fem.Function  # u_n
    dt: fem.Constant  # seconds
    updated: fem.Expression  # S_{n+1}(u) at the quadrature points
    stress: ufl.core.expr.Expr  # tau_v(u), Cauchy
    forcing: fem.Expression  # the step's forcing rate, for the error estimate
    rate: fem.Function  # its values, same quadrature space as the pullback
    last_rate: tuple[np.ndarray, float] | None = None  # (rate, dt) of the previous step

    def commit(self, w: fem.Function) -> float | None:
        """Accept the step; returns the local error estimate of the stress update (units of G),
        None when the previous step is unknown (after a reset or a segment boundary)."""
        self.rate.interpolate(self.forcing)
        owned = self.rate.function_space.dofmap.index_map.size_local * self.rate.function_space.dofmap.index_map_bs
        rate, dt = self.rate.x.array[:owned].copy(), float(self.dt.value)
        error = None
        if self.last_rate is not None:
            before, dt_before = self.last_rate
            local = local_error(rate, before, dt, dt_before, float(self.mode.relaxation_time.value))
            error = self.pullback.function_space.mesh.comm.allreduce(float(local.max()) if local.size else 0.0,
                                                                    op=MPI.MAX)
        self.last_rate = (rate, dt)
        self.pullback.interpolate(self.updated)
        self.previous_displacement.interpolate(w.sub(0))
        return error

    def forget_rate(self) -> None:
        """The forcing rate jumps here (a segment boundary): no estimate across it."""
        self.last_rate = None

    def reset(self, w: fem.Function) -> None:
        """Relaxed at the current state: S_n = 0, u_n = u."""
        self.pullback.x.array[:] = 0.0
        self.previous_displacement.interpolate(w.sub(0))
        self.last_rate = None


@dataclass
class AspirationProblem:
    geometry: Geometry
    W: fem.FunctionSpace
    w: fem.Function  # the mixed (u, p) unknown
    knobs: Knobs
    material: NeoHookean
    contact: AugmentedLagrangianContact
    multiplier: fem.Function  # contact pressure of the last accepted state (G)
    seal: Seal
    residual: ufl.Form
    seating_residual: ufl.Form
    bcs: list
    maxwell: MaxwellState | None = None  # only viscoelastic scenes carry it

    @property
    def displacement(self):
        return ufl.split(self.w)[0]

    @property
    def pressure(self):
        return ufl.split(self.w)[1]

    @property
    def current_position(self):
        return current_position(self.displacement, ufl.SpatialCoordinate(self.geometry.mesh))

    @property
    def deformation_gradient(self):
        return deformation_gradient(self.displacement, ufl.SpatialCoordinate(self.geometry.mesh))

    def elastic_stress(self):
        return self.material.cauchy_stress(self.deformation_gradient, self.pressure)

    def cauchy_stress(self):
        """(S6): the elastic stress plus the Maxwell stress when the scene has one."""
        if self.maxwell is None:
            return self.elastic_stress()
        return self.elastic_stress() + self.maxwell.stress


def taylor_hood_space(mesh) -> fem.FunctionSpace:
    """Q2/Q1 on quadrilaterals, P2/P1 on triangles: inf-sup stable for u-p (spec §2)."""
    cell = mesh.basix_cell()
    quadratic = basix.ufl.element("Lagrange", cell, 2, shape=(2,))
    linear = basix.ufl.element("Lagrange", cell, 1)
    return fem.functionspace(mesh, basix.ufl.mixed_element([quadratic, linear]))


def build_problem(scene: Scene, geometry: Geometry) -> AspirationProblem:
    mesh = geometry.mesh
    scales = Scales.of(scene)

    def constant(value: float) -> fem.Constant:
        return fem.Constant(mesh, PETSc.ScalarType(value))

    W = taylor_hood_space(mesh)
    w = fem.Function(W, name="state")
    u, p = ufl.split(w)
    v, q = ufl.TestFunctions(W)
    X = ufl.SpatialCoordinate(mesh)
    R = radius(X)
    F = deformation_gradient(u, X)
    x = current_position(u, X)
    N = ufl.FacetNormal(mesh)

    nu = scene.material.poissons_ratio
    inverse_bulk = 3 * (1 - 2 * nu) / scales.youngs_over_shear  # G / kappa from (S3)
    material = NeoHookean(constant(1.0), constant(inverse_bulk))
    contact_cfg = scene.solver.contact
    knobs = Knobs(
        suction=constant(0.0),
        penalty=constant(scales.from_E(contact_cfg.penalty_E_per_Rp)),
        spring=constant(0.0),
        seal_angle=constant(0.0),
        seal_half_width=constant(math.radians(scene.solver.seal.half_width_deg)),
    )
    profile = PipetteProfile(constant(geometry.corner_radius), constant(geometry.outer_radius))
    multiplier = fem.Function(fem.functionspace(mesh, ("Lagrange", 2)), name="contact_multiplier")
    contact = AugmentedLagrangianContact(
        profile, knobs.penalty, constant(scales.from_E(contact_cfg.smoothing_band_E)), multiplier
    )
    seal = Seal(profile.fillet_centre, knobs.seal_angle, knobs.seal_half_width)
    # the seal starts where the undeformed sphere touches the fillet
    knobs.seal_angle.value = angle_of_point(geometry.fillet_centre, geometry.placement.touch_point)

    dx, ds_contact = geometry.dx, geometry.ds_contact
    # Internal work, as the variation of the mixed energy: (S4)/(S5) in u and the constraint in p.
    solid = mixed_solid_work(material, F, p, v, q, X) * dx
    contact_work = ufl.derivative(contact.energy(x) * R * ds_contact, w, ufl.TestFunction(W))
    suction = suction_work(knobs.suction, seal, x, F, v, X, N) * ds_contact
    residual = solid + contact_work + suction
    maxwell = None
    if scene.material.model == "viscoelastic":
        maxwell = maxwell_state(scene, geometry, u, F, constant)
        residual += stress_power(maxwell.mode.first_piola(maxwell_pullback(maxwell, F), F), v, X) * dx
    spring = ufl.derivative(axial_spring_energy(knobs.spring, u) * R * geometry.ds_outer, w, ufl.TestFunction(W))

    axis = geometry.facet_tags.find(int(Tags.AXIS))
    radial = W.sub(0).sub(0)
    axis_dofs = fem.locate_dofs_topological(radial, mesh.topology.dim - 1, axis)
    bcs = [fem.dirichletbc(PETSc.ScalarType(0.0), axis_dofs, radial)]
    return AspirationProblem(geometry, W, w, knobs, material, contact, multiplier, seal, residual, residual + spring,
                             bcs, maxwell)


def maxwell_pullback(state: MaxwellState, F):
    """S_{n+1} as a function of the current deformation gradient."""
    X = ufl.SpatialCoordinate(state.previous_displacement.function_space.mesh)
    F_old = deformation_gradient(state.previous_displacement, X)
    return state.mode.updated_pullback(state.pullback, F_old, F, state.dt)


def maxwell_state(scene: Scene, geometry: Geometry, u, F, constant) -> MaxwellState:
    mesh = geometry.mesh
    degree = geometry.quadrature_degree
    tensor = basix.ufl.quadrature_element(mesh.basix_cell(), value_shape=(3, 3), degree=degree)
    pullback = fem.Function(fem.functionspace(mesh, tensor), name="maxwell_pullback")
    previous = fem.Function(fem.functionspace(mesh, ("Lagrange", 2, (2,))), name="previous_displacement")
    mat = scene.material
    mode = MaxwellMode(constant(mat.beta), constant(mat.relaxation_time_s))  # Gv = beta G, G = 1
    points = pullback.function_space.element.interpolation_points
    state = MaxwellState(mode, pullback, previous, constant(mat.relaxation_time_s), None, None, None,
                         fem.Function(pullback.function_space, name="maxwell_forcing"))
    S_new = maxwell_pullback(state, F)
    state.updated = fem.Expression(S_new, points)
    state.stress = mode.cauchy_stress(S_new, F)
    F_old = deformation_gradient(previous, ufl.SpatialCoordinate(mesh))
    state.forcing = fem.Expression(mode.forcing_rate(F_old, F, state.dt), points)
    return state

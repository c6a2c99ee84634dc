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
import ufl

import dolfinx_solver  # noqa: F401
from dolfinx import fem
from petsc4py import PETSc

from aspiration.config import Scene
from aspiration.geometry import Geometry
from aspiration.scales import Scales
from forms.contact import AugmentedLagrangianContact, PipetteProfile
from forms.equilibrium import stress_power
from forms.kinematics import current_position, deformation_gradient, radius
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

    def cauchy_stress(self):
        return self.material.cauchy_stress(self.deformation_gradient, self.pressure)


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
    solid = stress_power(material.first_piola(F, p), v, X) * dx + material.pressure_constraint(F, p) * q * R * dx
    contact_work = ufl.derivative(contact.energy(x) * R * ds_contact, w, ufl.TestFunction(W))
    suction = suction_work(knobs.suction, seal, x, F, v, X, N) * ds_contact
    residual = solid + contact_work + suction
    spring = ufl.derivative(axial_spring_energy(knobs.spring, u) * R * geometry.ds_outer, w, ufl.TestFunction(W))

    axis = geometry.facet_tags.find(int(Tags.AXIS))
    radial = W.sub(0).sub(0)
    axis_dofs = fem.locate_dofs_topological(radial, mesh.topology.dim - 1, axis)
    bcs = [fem.dirichletbc(PETSc.ScalarType(0.0), axis_dofs, radial)]
    return AspirationProblem(geometry, W, w, knobs, material, contact, multiplier, seal, residual, residual + spring, bcs)

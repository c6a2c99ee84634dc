"""Cortical tension (forms/surface_tension.py, `material.cortical_tension_N_per_m`).

Closed form: a free sphere of radius Rc under a surface tension gamma alone shrinks
homogeneously, x = l X. (S4) at F = l I is sigma = kappa (l^3 - 1) I (the isochoric part
vanishes), and the surface balance sigma_rr = -2 gamma / (l Rc) gives l; the log volumetric
energy has U'(J) = kappa/2 (J - 1/J) in place of kappa (J - 1). The FE solution of the same forms
on a quarter disc (symmetry on the axis and the equator) is homogeneous up to the discretisation
of the circle, so the error must fall with refinement.
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
import ufl
from conftest import lame_from_young, scene_dict
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc
from scipy.optimize import brentq

from aspiration.model.config import NewtonSettings, parse_scene
from aspiration.model.free_sphere import free_sphere_stretch
from aspiration.model.geometry import build_geometry
from aspiration.model.problem import build_problem, taylor_hood_space
from aspiration.model.scales import Scales
from aspiration.solver.newton import NewtonSolver
from forms.equilibrium import mixed_solid_work
from forms.kinematics import deformation_gradient
from forms.neo_hookean import VOLUMETRIC_ENERGIES, NeoHookean
from forms.surface_tension import surface_energy
from meshes import ShellTags, thick_shell

RC, NU, TENSION = 1.0, 0.4, 0.5  # sphere radius (the length unit), Poisson's ratio, gamma / (G Rc)
SIZES = [0.5, 0.25, 0.125]
SETTINGS = NewtonSettings(rtol=1e-12, atol=1e-12, max_iterations=20)
# U'(J) of forms.neo_hookean's volumetric energies, kappa = 1 / b
DERIVATIVES = {"quadratic": lambda J, b: (J - 1) / b, "log": lambda J, b: (J - 1 / J) / (2 * b)}


def material_of(volumetric: str) -> NeoHookean:
    E = 1.0
    G, b = lame_from_young(E, NU)
    return NeoHookean(G / G, b * G, volumetric)  # stresses in units of G


def closed_form_stretch(volumetric: str) -> float:
    """l with U'(l^3) = -2 gamma / (l Rc)."""
    b = material_of(volumetric).inverse_bulk_modulus
    return brentq(lambda s: DERIVATIVES[volumetric](s**3, b) + 2 * TENSION / (s * RC), 0.3, 1.0, xtol=1e-15)


def stretch_error(volumetric: str, size: float, element: str) -> float:
    """max |u - (l - 1) X| over the displacement dofs, relative to the shrink (1 - l) Rc."""
    sphere = thick_shell(0.0, RC, size=size, element=element, comm=MPI.COMM_SELF)
    mesh, tags = sphere.mesh, sphere.facet_tags
    W = taylor_hood_space(mesh)
    w = fem.Function(W)
    u, p = ufl.split(w)
    v, q = ufl.TestFunctions(W)
    X = ufl.SpatialCoordinate(mesh)
    N = ufl.FacetNormal(mesh)
    dx = ufl.Measure("dx", mesh, metadata={"quadrature_degree": 4})
    ds = ufl.Measure("ds", mesh, subdomain_data=tags, metadata={"quadrature_degree": 6})
    gamma = fem.Constant(mesh, PETSc.ScalarType(TENSION))
    residual = mixed_solid_work(material_of(volumetric), deformation_gradient(u, X), p, v, q, X) * dx + ufl.derivative(
        surface_energy(gamma, u, X, N) * ds(int(ShellTags.OUTER)), w, ufl.TestFunction(W)
    )
    bcs = []
    for tag, component in ((ShellTags.AXIS, 0), (ShellTags.EQUATOR, 1)):
        sub = W.sub(0).sub(component)
        dofs = fem.locate_dofs_topological(sub, 1, tags.find(int(tag)))
        bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, sub))
    report = NewtonSolver(residual, w, bcs, prefix=f"tension_{volumetric}_{element}_{size}_", settings=SETTINGS).solve()
    assert report.converged, report
    l_exact = closed_form_stretch(volumetric)
    V, dofs = W.sub(0).collapse()
    X_nodes = V.tabulate_dof_coordinates()[:, :2]
    u_nodes = w.x.array[dofs].reshape(-1, 2)
    return float(np.max(np.linalg.norm(u_nodes - (l_exact - 1) * X_nodes, axis=1))) / ((1 - l_exact) * RC)


@pytest.mark.parametrize("volumetric", ["quadratic", "log"])
@pytest.mark.parametrize("element", ["triangle", "quadrilateral"])
def test_free_sphere_shrinks_to_the_closed_form(volumetric, element):
    l_exact = closed_form_stretch(volumetric)
    assert 0.8 < l_exact < 0.95  # a large deformation, not the linear regime
    errors = [stretch_error(volumetric, h, element) for h in SIZES]
    print(f"\n{volumetric} {element}: l = {l_exact:.6f}, relative errors {errors}")
    assert errors[-1] < 1e-3
    assert all(fine < coarse / 2 for coarse, fine in zip(errors, errors[1:]))  # converges with refinement


@pytest.mark.parametrize("volumetric", ["quadratic", "log"])
def test_seating_start_is_the_closed_form(volumetric):
    """aspiration.model.problem seats a tense cell from the free sphere's state (forms.surface_tension)."""
    b = material_of(volumetric).inverse_bulk_modulus
    assert free_sphere_stretch(VOLUMETRIC_ENERGIES[volumetric], b, TENSION, RC) == pytest.approx(
        closed_form_stretch(volumetric), abs=1e-12
    )
    assert free_sphere_stretch(VOLUMETRIC_ENERGIES[volumetric], 0.0, TENSION, RC) == 1.0  # incompressible
    if volumetric == "quadratic":  # (S4)'s pressure is bounded by kappa: a strong tension crushes the sphere
        with pytest.raises(ValueError, match="crushes the sphere"):
            free_sphere_stretch(VOLUMETRIC_ENERGIES[volumetric], b, 0.25 / b * RC, RC)


def test_scene_tension_is_gamma_over_G_Rp():
    scene = parse_scene(scene_dict(material__cortical_tension_N_per_m=1e-4))
    G = 480.0 / 2.8
    assert Scales.of(scene).tension(1e-4) == pytest.approx(1e-4 / (G * 2.5e-6), rel=1e-14)  # 0.233


def _surface_integrals(scene_changes: dict) -> tuple[str, str, int]:
    """The signatures of the loading and seating residuals, and how many surface integrals the first has."""
    scene = parse_scene(scene_dict(mesh__mouth_size_over_Rp=0.3, mesh__bulk_size_over_Rp=1.0, **scene_changes))
    problem = build_problem(scene, build_geometry(scene, MPI.COMM_SELF))
    return (
        problem.residual.signature(),
        problem.seating_residual.signature(),
        len(problem.residual.integrals_by_type("exterior_facet")),
    )


def test_off_by_default_adds_nothing_to_the_forms():
    """The default (gamma = 0) builds the study's residual: the same signature as an explicit 0,
    whose surface integrals are suction and contact on the contact surface only; the tension
    adds its own (one per surface tag: contact and free surface) only when it is on."""
    default, explicit_zero, on = (
        _surface_integrals(c)
        for c in ({}, {"material__cortical_tension_N_per_m": 0.0}, {"material__cortical_tension_N_per_m": 1e-4})
    )
    assert default == explicit_zero
    assert default[2] == 2  # the study's model: contact and suction (cf. aspiration.model.problem)
    assert on[0] != default[0] and on[2] == default[2] + 2


@pytest.mark.parametrize(
    "model",
    [
        {"model": "viscoelastic", "beta": 1.0, "relaxation_time_s": 10.0},
        {"model": "biphasic", "permeability_m4_per_Ns": 1e-15},
    ],
)
def test_tension_enters_every_material_model(model):
    protocol = {"loading__pressures_Pa": None, "loading__protocol": [{"ramp_to_Pa": 100.0, "over_s": 1.0}]}
    material = {"youngs_modulus_Pa": 480.0, "poissons_ratio": 0.4, **model}
    off = _surface_integrals({**protocol, "material": material})
    on = _surface_integrals({**protocol, "material": {**material, "cortical_tension_N_per_m": 1e-4}})
    assert on[2] == off[2] + 2


def _aspirate(tmp_path, tension: float):
    from aspiration.run import run_scene

    scene = parse_scene(
        scene_dict(material__cortical_tension_N_per_m=tension, loading__pressures_Pa=[100.0], output__fields=False)
    )
    result = run_scene(scene, tmp_path / f"gamma_{tension:g}")
    assert result.status == "completed", result.message
    return scene, result.states


def test_tense_cell_seats_shrunk_and_is_stiffer(tmp_path):
    """Seating starts from the free sphere's shrink (aspiration.model.problem.shrunk_start): the tare
    state keeps that volume (the tare suction and the contact barely change it), and the tension
    resists the aspiration: L at the same pressure is smaller."""
    scene, tense = _aspirate(tmp_path, 1e-4)
    _, plain = _aspirate(tmp_path, 0.0)
    b = 3 * (1 - 2 * scene.material.poissons_ratio) / 2.8  # G / kappa
    stretch = free_sphere_stretch(VOLUMETRIC_ENERGIES["quadratic"], b, Scales.of(scene).tension(1e-4), 13.7 / 5.0)
    assert 1 + tense[0].volume_change == pytest.approx(stretch**3, rel=2e-3)
    assert tense[-1].length < 0.9 * plain[-1].length

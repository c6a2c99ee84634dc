"""docs/model.md §6: the pressurised thick incompressible neo-Hookean sphere, B/A = 2.

The mixed u-p forms (neo-Hookean stress power, the incompressibility constraint and the
follower pressure) reproduce the closed-form P(lambda_a): under pressure control up to near the
pressure maximum, and under prescribed inner displacement through the maximum, with the
pressure recovered from the residual as a virtual-work reaction.
"""

from __future__ import annotations

from dataclasses import dataclass

import dolfinx_solver  # noqa: F401

import basix
import numpy as np
import pytest
import ufl
from dolfinx import fem, la
from mpi4py import MPI
from petsc4py import PETSc

from aspiration.model.config import NewtonSettings
from aspiration.model.problem import taylor_hood_space
from aspiration.solver.newton import NewtonSolver
from forms.equilibrium import mixed_solid_work
from forms.kinematics import deformation_gradient
from forms.neo_hookean import NeoHookean
from forms.pressure_load import follower_pressure_work
from meshes import ShellTags, thick_shell

pytestmark = pytest.mark.mpi  # the owned-node and reaction reductions are parallel-sensitive

A, B = 1.0, 2.0
SIZE = 0.25
METADATA = {"quadrature_degree": 4}
SETTINGS = NewtonSettings(rtol=1e-10, atol=1e-10, max_iterations=15)


def closed_form_pressure(stretch_a):
    """P / G of the inner stretch lambda_a, with a^3 - A^3 = b^3 - B^3 (incompressible)."""
    stretch_a = np.asarray(stretch_a, dtype=float)
    stretch_b = np.cbrt(1 + (stretch_a**3 - 1) * (A / B) ** 3)

    def f(s):
        return 2 / s + 1 / (2 * s**4)

    return f(stretch_b) - f(stretch_a)


def closed_form_maximum() -> tuple[float, float]:
    """(lambda_a, P / G) at the pressure maximum, by dense sampling and a parabola."""
    s = np.linspace(1.01, 4.0, 300_001)
    k = int(np.argmax(closed_form_pressure(s)))
    return _vertex(s[k - 1 : k + 2], closed_form_pressure(s[k - 1 : k + 2]))


def _vertex(x, y) -> tuple[float, float]:
    """Vertex of the parabola through three points."""
    c2, c1, c0 = np.polyfit(x, y, 2)
    xv = -c1 / (2 * c2)
    return float(xv), float(c0 + c1 * xv + c2 * xv**2)


@dataclass
class Sphere:
    """One mixed (u, p) state with a pressure-controlled and a displacement-controlled solver."""

    w: fem.Function
    pressure: fem.Constant  # P / G on the inner surface
    stretch: fem.Function  # (lambda_a - 1) X, imposed on the inner surface under displacement control
    identity: fem.Function  # X in the displacement space
    radial_dof: int | None  # the W dof of u_r at the equator node (A, 0), if owned here
    lift: np.ndarray  # the radial unit vector at the inner-surface displacement dofs, else 0
    pressure_control: NewtonSolver
    displacement_control: NewtonSolver

    def inner_stretch(self) -> float:
        """lambda_a = 1 + u_r(A, 0) / A, from the one rank that owns the equator node."""
        local = [self.w.x.array[self.radial_dof]] if self.radial_dof is not None else []
        values = [v for part in MPI.COMM_WORLD.allgather(local) for v in part]
        assert len(values) == 1
        return 1.0 + float(values[0]) / A

    def reaction_pressure(self) -> float:
        """The inner pressure that holds the current state, by virtual work on the radial lift v.

        The residual is affine in P: r(P) . v = r(0) . v + P int (J F^-T N . v) R ds over the
        inner surface, where r(0) is the internal work alone. Equilibrium r(P) . v = 0 gives
        P = -r(0) . v / int (J F^-T N . v) R ds = r(0) . v / (r(0) . v - r(1) . v); the area
        integral is negative, N pointing to the centre.
        """
        held = self.pressure.value.copy()
        forms = self.displacement_control.residual_form
        r = []
        for value in (0.0, 1.0):
            self.pressure.value = value
            b = fem.assemble_vector(forms)
            b.scatter_reverse(la.InsertMode.add)
            n = b.index_map.size_local * b.block_size
            r.append(MPI.COMM_WORLD.allreduce(float(np.dot(b.array[:n], self.lift[:n]))))
        self.pressure.value = held
        return r[0] / (r[0] - r[1])


def build_sphere(element: str, least_squares: float = 0.0) -> Sphere:
    shell = thick_shell(A, B, size=SIZE, element=element)
    mesh, tags = shell.mesh, shell.facet_tags
    fdim = mesh.topology.dim - 1
    W = taylor_hood_space(mesh)
    V, _ = W.sub(0).collapse()
    w = fem.Function(W, name="state")
    u, p = ufl.split(w)
    v, q = ufl.TestFunctions(W)
    X = ufl.SpatialCoordinate(mesh)
    F = deformation_gradient(u, X)
    N = ufl.FacetNormal(mesh)
    dx = ufl.Measure("dx", domain=mesh, metadata=METADATA)
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=tags, metadata=METADATA)

    material = NeoHookean(1.0, 0.0)  # G = 1, 1/kappa = 0: incompressible (S5)
    pressure = fem.Constant(mesh, PETSc.ScalarType(0.0))
    residual = mixed_solid_work(material, F, p, v, q, X, least_squares) * dx + follower_pressure_work(
        pressure, F, v, X, N
    ) * ds(int(ShellTags.INNER))

    def facets(tag):
        return tags.find(int(tag))

    symmetry = []
    for tag, component in ((ShellTags.AXIS, 0), (ShellTags.EQUATOR, 1)):
        sub = W.sub(0).sub(component)
        dofs = fem.locate_dofs_topological(sub, fdim, facets(tag))
        symmetry.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, sub))

    identity = fem.Function(V)
    identity.interpolate(lambda x: x[:2])
    stretch = fem.Function(V)
    inner_dofs = fem.locate_dofs_topological((W.sub(0), V), fdim, facets(ShellTags.INNER))
    inner = fem.dirichletbc(stretch, inner_dofs, W.sub(0))

    # the radial unit vector at the inner-surface displacement dofs, zero elsewhere
    unit = fem.Function(V)
    unit.interpolate(lambda x: x[:2] / np.linalg.norm(x[:2], axis=0))
    lift = np.zeros_like(w.x.array)
    fem.dirichletbc(unit, inner_dofs, W.sub(0)).set(lift)

    radial, radial_map = W.sub(0).sub(0).collapse()
    owned = radial.dofmap.index_map.size_local
    coords = radial.tabulate_dof_coordinates()[:owned, :2]
    hits = np.flatnonzero(np.linalg.norm(coords - [A, 0.0], axis=1) < 1e-10)
    radial_dof = int(radial_map[0][hits[0]]) if hits.size else None  # one map per block

    return Sphere(
        w,
        pressure,
        stretch,
        identity,
        radial_dof,
        lift,
        NewtonSolver(residual, w, symmetry, prefix=f"sphere_p_{element}_{least_squares:g}_", settings=SETTINGS),
        NewtonSolver(
            residual, w, [*symmetry, inner], prefix=f"sphere_u_{element}_{least_squares:g}_", settings=SETTINGS
        ),
    )


ELEMENTS = ["quadrilateral", "triangle"]


@pytest.fixture(scope="module", params=ELEMENTS)
def sphere(request) -> Sphere:
    return build_sphere(request.param)


PRESSURES = [0.3, 0.5, 0.62, 0.7, 0.75, 0.78, 0.8]  # P / G; the maximum is 0.8164 at lambda_a = 1.828


def test_pressure_control_follows_the_closed_form(sphere):
    sphere.w.x.array[:] = 0.0
    errors = []
    for P in PRESSURES:
        sphere.pressure.value = P
        report = sphere.pressure_control.solve()
        assert report.converged, (P, report)
        errors.append(closed_form_pressure(sphere.inner_stretch()) / P - 1)
    assert np.max(np.abs(errors)) < 5e-3, errors
    assert sphere.inner_stretch() > 1.6  # far along the softening branch, near the maximum


STRETCHES = np.round(np.arange(1.1, 2.2001, 0.05), 10)


def test_displacement_control_traces_the_pressure_maximum(sphere):
    sphere.w.x.array[:] = 0.0
    sphere.pressure.value = 0.0
    pressures = []
    for s in STRETCHES:
        sphere.stretch.x.array[:] = (s - 1) * sphere.identity.x.array
        report = sphere.displacement_control.solve()
        assert report.converged, (s, report)
        assert sphere.inner_stretch() == pytest.approx(s, rel=1e-12)
        pressures.append(sphere.reaction_pressure())
    pressures = np.array(pressures)
    exact = closed_form_pressure(STRETCHES)

    rising = STRETCHES <= 1.8
    assert np.max(np.abs(pressures[rising] / exact[rising] - 1)) < 5e-3

    k = int(np.argmax(pressures))
    assert 0 < k < len(STRETCHES) - 1  # an interior maximum: the curve turns over
    stretch_max, pressure_max = _vertex(STRETCHES[k - 1 : k + 2], pressures[k - 1 : k + 2])
    exact_stretch, exact_max = closed_form_maximum()
    assert stretch_max == pytest.approx(exact_stretch, abs=0.01)
    assert pressure_max == pytest.approx(exact_max, rel=1e-2)


def largest_volume_error(sphere: Sphere) -> float:
    """max |J - 1| over the cells' quadrature points, on every rank."""
    mesh = sphere.w.function_space.mesh
    u, _ = ufl.split(sphere.w)
    X = ufl.SpatialCoordinate(mesh)
    points = basix.make_quadrature(basix.CellType[mesh.topology.cell_name()], METADATA["quadrature_degree"])[0]
    J = fem.Expression(ufl.det(deformation_gradient(u, X)), points)
    cells = np.arange(mesh.topology.index_map(mesh.topology.dim).size_local, dtype=np.int32)
    local = float(np.max(np.abs(J.eval(mesh, cells) - 1))) if cells.size else 0.0
    return MPI.COMM_WORLD.allreduce(local, op=MPI.MAX)


@pytest.mark.parametrize("element", ELEMENTS)
def test_volume_least_squares_keeps_the_closed_form_and_holds_the_volume(element):
    """mesh.volume_least_squares_over_G is consistent: with it the sphere still follows the closed
    form to the same bound, and J strays less from 1 between the pressure's nodes."""
    P = 0.75
    errors = {}
    for weight in (0.0, 10.0):
        sphere = build_sphere(element, weight)
        sphere.pressure.value = P
        report = sphere.pressure_control.solve()
        assert report.converged, (weight, report)
        assert closed_form_pressure(sphere.inner_stretch()) / P - 1 == pytest.approx(0, abs=5e-3)
        errors[weight] = largest_volume_error(sphere)
    assert errors[10.0] < 0.7 * errors[0.0], errors  # measured: 0.50 on quads, 0.64 on triangles

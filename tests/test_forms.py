"""Pointwise checks of forms/: gap geometry, the C1 ramp, the seal, kinematics and (S4)."""

from __future__ import annotations

import math

import dolfinx_solver  # noqa: F401

import dolfinx
import numpy as np
import pytest
import ufl
from conftest import lame_from_young
from dolfinx import fem
from mpi4py import MPI

from aspiration.model.problem import pipette_profile
from forms.contact import smooth_ramp, smooth_ramp_integral
from forms.kinematics import deformation_gradient
from forms.neo_hookean import VOLUMETRIC_ENERGIES, NeoHookean
from forms.pressure_load import Seal, angle_of_point
from meshes.pipette import PipetteWall

pytestmark = pytest.mark.fast

MESH = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
RF, RO = 0.15, 1.5


def value(expr) -> np.ndarray:
    """Evaluate a UFL expression (of Constants and coordinates) at the first cell's centre."""
    e = fem.Expression(expr, np.array([[1 / 3, 1 / 3]]))
    return e.eval(MESH, np.array([0], dtype=np.int32)).reshape(ufl.shape(expr) or ())


def point(r, z):
    return fem.Constant(MESH, np.array([r, z], dtype=float))


WALL = PipetteWall(RO, RF, RF, 3.0)  # the default roundings: both 0.15 Rp, superellipse n = 3
CIRCLE = PipetteWall(RO, RF, 0.2, 2.0)  # circular fillets


def profile(wall: PipetteWall):
    return pipette_profile(wall, lambda v: v)


def gap(r, z, wall: PipetteWall = WALL) -> float:
    return float(value(profile(wall).gap(point(r, z))))


@pytest.mark.parametrize(
    ("r", "z", "expected"),
    [
        (1.25, -0.1, 0.1),  # below the end face, between the roundings
        (0.4, 0.8, 0.6),  # in the lumen, facing the bore
        (1.02, 0.8, -0.02),  # inside the glass, behind the bore
        (RO + 0.1, 0.8, 0.1),  # beside the outside of the wall
    ],
)
@pytest.mark.parametrize("wall", [WALL, CIRCLE], ids=["n3", "circle"])
def test_gap_is_the_distance_to_the_faces(r, z, expected, wall):
    assert gap(r, z, wall) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("edge", ["mouth", "outer"])
def test_circular_fillet_gap_is_the_distance_to_the_circle(edge):
    rounding = getattr(CIRCLE, edge)
    (cr, cz), s = rounding.centre, rounding.size
    for d, a in ((0.3, 0.25), (0.1, 0.6), (0.05, 0.9)):  # outside, and inside the glass (d < s)
        angle = (math.pi + a * math.pi / 2) if edge == "mouth" else (2 * math.pi - a * math.pi / 2)
        r, z = cr + d * math.cos(angle), cz + d * math.sin(angle)
        assert gap(r, z, CIRCLE) == pytest.approx(d - s, abs=1e-12)


@pytest.mark.parametrize("wall", [WALL, CIRCLE], ids=["n3", "circle"])
def test_gap_vanishes_on_the_outline_with_a_unit_normal(wall):
    """forms.contact's gap and meshes.pipette's outline describe the same wall."""
    where = point(0.0, 0.0)
    x = ufl.variable(where)
    g = profile(wall).gap(x)
    slope = ufl.sqrt(ufl.dot(ufl.diff(g, x), ufl.diff(g, x)))
    for rounding in (wall.mouth, wall.outer):
        for r, z in rounding.points(12)[1:-1]:
            where.value[:] = (r, z)
            assert float(value(g)) == pytest.approx(0.0, abs=1e-12)
            assert float(value(slope)) == pytest.approx(1.0, abs=1e-10)


def _curvature_jump(r, z, direction, wall, h=1e-4) -> float:
    """|second difference of the gap just before minus just after (r, z)| along direction."""
    dr, dz = direction
    g = [gap(r + k * h * dr, z + k * h * dz, wall) for k in (-3, -2, -1, 1, 2, 3)]
    return abs((g[0] - 2 * g[1] + g[2]) - (g[3] - 2 * g[4] + g[5])) / h**2


@pytest.mark.parametrize("junction", ["bore", "end face"])
def test_superellipse_rounding_has_no_curvature_jump(junction):
    """Along the glass, across the rounding's junction with a face: n = 3 is curvature-continuous,
    the circle's curvature jumps by 1/rf (what stalls Newton, docs/robustness.md)."""
    for wall, continuous in ((WALL, True), (CIRCLE, False)):
        (cr, cz), s = wall.mouth.centre, wall.mouth.size
        point_, direction = ((1.0, cz), (0.0, 1.0)) if junction == "bore" else ((cr, 0.0), (1.0, 0.0))
        jump = _curvature_jump(*point_, direction, wall)
        assert jump < 0.1 / s if continuous else jump == pytest.approx(1 / s, rel=0.05)


@pytest.mark.parametrize("exponent", [2.0, 3.0, 4.0])
def test_rounding_matches_the_circular_fillet_at_its_apex(exponent):
    wall = PipetteWall(RO, RF, RF, exponent)
    apex_circle = (1 + RF - RF / math.sqrt(2), RF - RF / math.sqrt(2))
    assert gap(*apex_circle, wall) == pytest.approx(0.0, abs=1e-12)
    deviation = wall.distance(PipetteWall(RO, RF, RF, 2.0).mouth.points(400)).max()
    assert deviation < (0.021 * RF if exponent <= 3 else 0.03 * RF)


@pytest.mark.parametrize("band", [0.1, 1e-3])
def test_ramp_is_c1_exact_beyond_band_and_zero_out_of_contact(band):
    s = fem.Constant(MESH, 0.0)
    ramp, energy = smooth_ramp(s, band), smooth_ramp_integral(s, band)
    s_var = ufl.variable(s)
    derivative = ufl.diff(smooth_ramp_integral(s_var, band), s_var)

    def at(v, expr):
        s.value = v
        return float(value(expr))

    assert at(-1.0, ramp) == 0.0 and at(0.0, ramp) == 0.0 and at(-1.0, energy) == 0.0
    assert at(3 * band, ramp) == pytest.approx(3 * band, rel=1e-14)
    for v in (0.0, band):  # value and slope continuous at both ends of the band
        eps = 1e-6 * band
        assert at(v - eps, ramp) == pytest.approx(at(v + eps, ramp), abs=1e-5 * band)
        slope_lo = (at(v, ramp) - at(v - eps, ramp)) / eps
        slope_hi = (at(v + eps, ramp) - at(v, ramp)) / eps
        assert slope_lo == pytest.approx(slope_hi, abs=1e-4)
    for v in (0.3 * band, 0.8 * band, 2 * band):  # energy' = ramp
        assert at(v, derivative) == pytest.approx(at(v, ramp), rel=1e-12)


def test_seal_indicator_steps_from_lumen_to_bath():
    centre = (1 + RF, RF)
    theta, half = math.radians(10.0), math.radians(5.0)
    seal = Seal(centre, theta, half)

    def chi(angle_deg):
        a = math.radians(225.0 + angle_deg)
        p = (centre[0] + 0.2 * math.cos(a), centre[1] + 0.2 * math.sin(a))
        assert angle_of_point(centre, p) == pytest.approx(math.radians(angle_deg))
        return float(value(seal.lumen_indicator(point(*p))))

    assert chi(-40.0) == 1.0 and chi(4.99) == pytest.approx(1.0, abs=1e-12)
    assert chi(10.0) == pytest.approx(0.5)
    assert chi(15.01) == pytest.approx(0.0, abs=1e-12) and chi(80.0) == 0.0


def test_axisymmetric_gradient_has_the_hoop_stretch():
    a, b = 0.1, -0.2
    V = fem.functionspace(MESH, ("Lagrange", 2, (2,)))
    u = fem.Function(V)
    u.interpolate(lambda x: np.vstack([a * x[0], b * x[1]]))
    F = deformation_gradient(u, ufl.SpatialCoordinate(MESH))
    assert np.allclose(value(F), np.diag([1 + a, 1 + b, 1 + a]), atol=1e-12)


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.45, 0.5])
def test_mixed_neo_hookean_reproduces_S4_and_S5(nu):
    G, inv_kappa = lame_from_young(1.0, nu)
    F_np = np.array([[1.2, 0.3, 0.0], [-0.1, 0.9, 0.0], [0.0, 0.0, 1.1]])
    J = np.linalg.det(F_np)
    p_np = -(J - 1) / inv_kappa if inv_kappa > 0 else 0.37  # on the constraint (S4) or free (S5)
    F, p = fem.Constant(MESH, F_np), fem.Constant(MESH, p_np)
    mat = NeoHookean(G, inv_kappa)
    B = F_np @ F_np.T
    sigma_S4 = G / J * (B - J ** (2 / 3) * np.eye(3)) - p_np * np.eye(3)
    assert np.allclose(value(mat.cauchy_stress(F, p)), sigma_S4, atol=1e-12)
    # the first Piola stress from the energy is the same stress: P F^T / J = sigma
    P = value(mat.first_piola(F, p))
    assert np.allclose(P @ F_np.T / J, sigma_S4, atol=1e-12)
    assert float(value(mat.pressure_constraint(F, p))) == pytest.approx(-(J - 1) - inv_kappa * p_np, abs=1e-14)


def log_energy(J, kappa):
    """material.volumetric: log, kappa/4 (J^2 - 1 - 2 ln J) (forms.neo_hookean)."""
    return kappa / 4 * (J**2 - 1 - 2 * np.log(J))


def test_log_volumetric_energy_is_S4_to_second_order_and_has_a_barrier():
    kappa = 2.5
    J = fem.Constant(MESH, 1.0)
    energy = VOLUMETRIC_ENERGIES["log"].energy(J, 1 / kappa)
    differences = []
    for h in (1e-2, 5e-3):
        J.value = 1 + h
        assert float(value(energy)) == pytest.approx(log_energy(1 + h, kappa), rel=1e-12)
        differences.append(float(value(energy)) - kappa / 2 * h**2)
    assert differences[0] / differences[1] == pytest.approx(8.0, rel=2e-2)  # the difference is O((J - 1)^3)
    J.value = 1e-6
    assert float(value(energy)) > 5 * kappa  # (S4) gives kappa/2 at J = 0


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.45])
def test_log_volumetric_stress_in_a_homogeneous_deformation(nu):
    """On the constraint, the mixed form's stress is the closed form of the log energy:
    sigma = (G/J)(B - J^(2/3) I) + U'(J) I, U' = kappa/2 (J - 1/J); the first Piola stress from
    the energy and the biphasic skeleton's displacement-only stress agree with it."""
    G, inv_kappa = lame_from_young(1.0, nu)
    kappa = 1 / inv_kappa
    F_np = np.array([[0.7, 0.2, 0.0], [-0.1, 0.6, 0.0], [0.0, 0.0, 0.8]])  # J = 0.352: strongly compressed
    J = np.linalg.det(F_np)
    p_np = -kappa / 2 * (J - 1 / J)
    F, p = fem.Constant(MESH, F_np), fem.Constant(MESH, p_np)
    mat = NeoHookean(G, inv_kappa, "log")
    B = F_np @ F_np.T
    expected = G / J * (B - J ** (2 / 3) * np.eye(3)) + kappa / 2 * (J - 1 / J) * np.eye(3)
    assert float(value(mat.pressure_constraint(F, p))) == pytest.approx(0.0, abs=1e-13)
    assert float(value(mat.constrained_pressure(F))) == pytest.approx(p_np, rel=1e-13)
    assert np.allclose(value(mat.cauchy_stress(F, p)), expected, atol=1e-12)
    assert np.allclose(value(mat.first_piola(F, p)) @ F_np.T / J, expected, atol=1e-12)
    assert np.allclose(value(mat.compressible_first_piola(F)) @ F_np.T / J, expected, atol=1e-12)
    # (S4) at the same F is softer in compression: its pressure kappa (1 - J) is smaller
    assert p_np > kappa * (1 - J)


def test_log_volumetric_constraint_is_S5_when_incompressible():
    F = fem.Constant(MESH, np.diag([1.2, 1 / 1.2, 1.0]))  # J = 1
    p = fem.Constant(MESH, 0.37)
    mat = NeoHookean(1 / 3, 0.0, "log")
    assert float(value(mat.pressure_constraint(F, p))) == pytest.approx(0.0, abs=1e-14)
    assert np.allclose(value(mat.cauchy_stress(F, p)), value(NeoHookean(1 / 3, 0.0).cauchy_stress(F, p)))


def test_default_volumetric_energy_is_literally_S4():
    """The default builds the same UFL expressions as the study's (S4) mixed form."""
    F, p, b = fem.Constant(MESH, np.eye(3) * 1.1), fem.Constant(MESH, 0.2), fem.Constant(MESH, 0.5)
    mat = NeoHookean(1.0, b)
    J = ufl.det(F)
    assert mat.pressure_constraint(F, p) == -(J - 1) - b * p
    assert VOLUMETRIC_ENERGIES["quadratic"].energy(J, b) == (J - 1) ** 2 / (2 * b)  # the skeleton's (S4)
    assert mat.constrained_pressure(F) == -(J - 1) / b

"""Pointwise checks of forms/: gap geometry, the C1 ramp, the seal, kinematics and (S4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import ufl
from mpi4py import MPI

import dolfinx_solver  # noqa: F401
import dolfinx
from dolfinx import fem

from forms.contact import PipetteProfile, smooth_ramp, smooth_ramp_integral
from forms.kinematics import deformation_gradient
from forms.neo_hookean import VOLUMETRIC_ENERGIES, NeoHookean, lame_from_young
from forms.pressure_load import Seal, angle_of_point

MESH = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
RF, RO = 0.15, 1.5


def value(expr) -> np.ndarray:
    """Evaluate a UFL expression (of Constants and coordinates) at the first cell's centre."""
    e = fem.Expression(expr, np.array([[1 / 3, 1 / 3]]))
    return e.eval(MESH, np.array([0], dtype=np.int32)).reshape(ufl.shape(expr) or ())


def point(r, z):
    return fem.Constant(MESH, np.array([r, z], dtype=float))


def gap(r, z, outer_fillet=None) -> float:
    return float(value(PipetteProfile(RF, RO, outer_fillet).gap(point(r, z))))


ROF = 0.2  # an outer fillet (pipette.outer_corner_radius_um), centred at (RO - ROF, ROF)


@pytest.mark.parametrize(
    ("r", "z", "expected"),
    [
        (1.3, -0.1, 0.1),  # below the end face
        (0.4, 0.8, 0.6),  # in the lumen, facing the bore
        (1.0 + RF, -0.2, 0.2),  # below the fillet's end
        (1.0 + RF - 0.3 * math.cos(math.pi / 4), RF - 0.3 * math.sin(math.pi / 4), 0.3 - RF),  # facing the fillet
        (1.0 + RF - 0.1 * math.cos(math.pi / 4), RF - 0.1 * math.sin(math.pi / 4), 0.1 - RF),  # inside the glass
        (1.02, 0.5, -0.02),  # inside the glass, behind the bore
    ],
)
def test_gap_is_the_signed_distance(r, z, expected):
    assert gap(r, z) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("r", "z"), [(1.0 + RF, -0.05), (1.0 + RF, 0.05), (0.9, RF), (1.05, RF)])
@pytest.mark.parametrize("direction", [(1, 0), (0, 1)])
def test_gap_and_normal_are_continuous_across_zones(r, z, direction):
    h = 1e-7
    dr, dz = direction
    below, above = gap(r - h * dr, z - h * dz), gap(r + h * dr, z + h * dz)
    assert abs(above - below) < 3 * h
    # the one-sided slopes agree: the normal does not jump
    slope_lo = (below - gap(r - 2 * h * dr, z - 2 * h * dz)) / h
    slope_hi = (gap(r + 2 * h * dr, z + 2 * h * dz) - above) / h
    assert slope_lo == pytest.approx(slope_hi, abs=1e-4)


@pytest.mark.parametrize(
    ("r", "z", "expected"),
    [
        (RO + 0.1, 0.5, 0.1),  # beside the outer wall, above the fillet
        (RO - ROF, -0.1, 0.1),  # below the fillet's end on the end face
        (RO - ROF + 0.3 * math.cos(math.pi / 4), ROF - 0.3 * math.sin(math.pi / 4), 0.3 - ROF),  # facing it
        (RO - ROF + 0.1 * math.cos(math.pi / 4), ROF - 0.1 * math.sin(math.pi / 4), 0.1 - ROF),  # inside the glass
        (RO + 0.05, -0.05, math.hypot(ROF + 0.05, ROF + 0.05) - ROF),  # off the corner the sharp wall had
        (1.0 + RF - 0.3 * math.cos(math.pi / 4), RF - 0.3 * math.sin(math.pi / 4), 0.3 - RF),  # mouth fillet as before
        (1.3, -0.1, 0.1),
    ],
)
def test_gap_with_an_outer_fillet_is_the_signed_distance(r, z, expected):
    assert gap(r, z, ROF) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("r", "z"), [(RO - ROF, -0.05), (RO - ROF, 0.05), (RO + 0.05, ROF), (RO - 0.05, ROF)])
@pytest.mark.parametrize("direction", [(1, 0), (0, 1)])
def test_outer_fillet_gap_and_normal_are_continuous_across_zones(r, z, direction):
    h = 1e-7
    dr, dz = direction
    below, above = gap(r - h * dr, z - h * dz, ROF), gap(r + h * dr, z + h * dz, ROF)
    assert abs(above - below) < 3 * h
    slope_lo = (below - gap(r - 2 * h * dr, z - 2 * h * dz, ROF)) / h
    slope_hi = (gap(r + 2 * h * dr, z + 2 * h * dz, ROF) - above) / h
    assert slope_lo == pytest.approx(slope_hi, abs=1e-4)


def test_sharp_outer_corner_is_the_spec_profile():
    """No outer fillet: the same UFL expression as the spec's wall (nothing added to the default)."""
    x = point(1.7, -0.1)
    r, z = x[0], x[1]
    spec = ufl.conditional(ufl.And(ufl.lt(r, 1 + RF), ufl.lt(z, RF)),
                           ufl.sqrt((r - (1 + RF)) ** 2 + (z - RF) ** 2) - RF,
                           ufl.max_value(ufl.max_value(-z, 1 - r), r - RO))
    assert PipetteProfile(RF, RO).gap(x) == spec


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
    """The default builds the same UFL expressions as the spec's (S4) mixed form."""
    F, p, b = fem.Constant(MESH, np.eye(3) * 1.1), fem.Constant(MESH, 0.2), fem.Constant(MESH, 0.5)
    mat = NeoHookean(1.0, b)
    J = ufl.det(F)
    assert mat.pressure_constraint(F, p) == -(J - 1) - b * p
    assert VOLUMETRIC_ENERGIES["quadratic"].energy(J, b) == (J - 1) ** 2 / (2 * b)  # the skeleton's (S4)
    assert mat.constrained_pressure(F) == -(J - 1) / b

"""The Mooney-Rivlin solid (forms.mooney_rivlin), added through the material protocol of
forms.solid with one module and one schema entry: closed-form stresses, the neo-Hookean limit
s = 0, and a scene that runs with it."""

from __future__ import annotations

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
from conftest import scene_dict
from dolfinx import fem
from test_forms import MESH, value

from aspiration.api import solve
from aspiration.model.config import parse_scene
from forms.mooney_rivlin import MooneyRivlin
from forms.neo_hookean import NeoHookean

G = 1.0


@pytest.mark.fast
@pytest.mark.parametrize("share", [0.0, 0.3, 0.8])
@pytest.mark.parametrize("stretch", [0.7, 1.5, 2.5])
def test_incompressible_uniaxial_stress_is_the_closed_form(share, stretch):
    """sigma_11 - sigma_22 = 2 (l^2 - 1/l)(C10 + C01 / l) at J = 1 (whatever p is)."""
    F_np = np.diag([stretch, stretch**-0.5, stretch**-0.5])
    F, p = fem.Constant(MESH, F_np), fem.Constant(MESH, 0.37)
    sigma = value(MooneyRivlin(G, share, 0.0).cauchy_stress(F, p))
    c10, c01 = (1 - share) * G / 2, share * G / 2
    expected = 2 * (stretch**2 - 1 / stretch) * (c10 + c01 / stretch)
    assert sigma[0, 0] - sigma[1, 1] == pytest.approx(expected, rel=1e-12)
    assert sigma[1, 1] == pytest.approx(sigma[2, 2], abs=1e-12)


@pytest.mark.fast
@pytest.mark.parametrize("share", [0.0, 0.5])
def test_stress_free_at_rest_with_shear_modulus_G(share):
    eye, p0 = fem.Constant(MESH, np.eye(3)), fem.Constant(MESH, 0.0)
    solid = MooneyRivlin(G, share, 0.25)
    assert np.allclose(value(solid.cauchy_stress(eye, p0)), 0.0, atol=1e-14)
    gamma = 1e-6
    shear = fem.Constant(MESH, np.array([[1.0, gamma, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    assert value(solid.cauchy_stress(shear, p0))[0, 1] == pytest.approx(G * gamma, rel=1e-6)


@pytest.mark.fast
def test_share_zero_is_the_neo_hookean_solid_of_S4():
    F_np = np.array([[1.2, 0.3, 0.0], [-0.1, 0.9, 0.0], [0.0, 0.0, 1.1]])  # compressible, J = 1.221
    F, p = fem.Constant(MESH, F_np), fem.Constant(MESH, 0.2)
    for method in ("cauchy_stress", "first_piola"):
        mr, nh = (getattr(s, method)(F, p) for s in (MooneyRivlin(G, 0.0, 0.4), NeoHookean(G, 0.4)))
        assert np.allclose(value(mr), value(nh), atol=1e-13)
    assert np.allclose(
        value(MooneyRivlin(G, 0.0, 0.4).compressible_first_piola(F)),
        value(NeoHookean(G, 0.4).compressible_first_piola(F)),
        atol=1e-13,
    )


def _length(**material) -> float:
    data = scene_dict(
        mesh__mouth_size_over_Rp=0.1, mesh__bulk_size_over_Rp=0.8, output__fields=False, loading__pressures_Pa=[240.0]
    )
    data["material"].update(material)
    solution = solve(parse_scene(data))
    assert solution.completed, solution.message
    return solution.states[-1].length


def test_a_mooney_rivlin_cell_is_aspirated_further_than_the_neo_hookean_one():
    """s = 0 gives the neo-Hookean L; s = 0.5 is softer in stretch (the closed form above, at the
    same G), so the tongue is longer."""
    neo = _length()
    assert _length(model="mooney-rivlin", second_invariant_share=0.0) == pytest.approx(neo, rel=1e-9)
    assert _length(model="mooney-rivlin", second_invariant_share=0.5) > 1.01 * neo

"""The Mooney-Rivlin solid (forms.mooney_rivlin), added through the material protocol of
forms.solid with one module, one schema entry and one registry line: closed-form stresses, the
neo-Hookean limit s = 0, and scenes of every material model that run with it."""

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
    assert _length(energy="mooney-rivlin", second_invariant_share=0.0) == pytest.approx(neo, rel=1e-9)
    assert _length(energy="mooney-rivlin", second_invariant_share=0.5) > 1.01 * neo


# a short creep of each time-dependent model: a 150 Pa step over 0.5 s, held 1.5 s (lambda 2 s,
# drainage ~1 s), on a coarse mesh
TIMED = {
    "viscoelastic": {"model": "viscoelastic", "beta": 1.0, "relaxation_time_s": 2.0},
    "biphasic": {"model": "biphasic", "permeability_m4_per_Ns": 7.7e-15},
    "biphasic, viscoelastic skeleton": {
        "model": "biphasic",
        "solid": "viscoelastic",
        "beta": 1.0,
        "relaxation_time_s": 2.0,
        "permeability_m4_per_Ns": 7.7e-15,
    },
}


def _creep_length(model: str, **energy) -> float:
    data = scene_dict(
        mesh__mouth_size_over_Rp=0.1,
        mesh__bulk_size_over_Rp=0.8,
        output__fields=False,
        loading__pressures_Pa=None,
        loading__protocol=[{"ramp_to_Pa": 160.0, "over_s": 0.5}, {"hold_s": 1.5}],
    )
    data["material"].update(**TIMED[model], **energy)
    scene = parse_scene(data)
    assert scene.material.energy == energy.get("energy", "neo-hookean")
    solution = solve(scene)
    assert solution.completed, solution.message
    return solution.states[-1].length


@pytest.mark.parametrize("model", TIMED)
def test_every_time_dependent_model_takes_the_mooney_rivlin_solid(model):
    """The energy is a part of every material: s = 0 creeps as the neo-Hookean cell (the same
    forms up to a term times 0; measured: the same L to the last digit), s = 0.5 further, softer
    in stretch at the same G (measured: 3.3%, 8.2% and 3.1% further at the end of the hold)."""
    neo = _creep_length(model)
    assert _creep_length(model, energy="mooney-rivlin", second_invariant_share=0.0) == pytest.approx(neo, rel=1e-9)
    assert _creep_length(model, energy="mooney-rivlin", second_invariant_share=0.5) > 1.01 * neo

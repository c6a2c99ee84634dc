"""The Maxwell mode on the aspiration scene (S6)-(S7): its elastic limits and recovery."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import scene_dict

from aspiration.api import Simulation
from aspiration.model.config import parse_scene
from aspiration.run import run_scene

E, NU, TARE = 480.0, 0.4, 10.0
# Below ~100 Pa the jump also reflects the tare seating, which the soft (relaxed) cell and the
# stiff elastic comparison do differently (Hertz-like lip contact): 3% apart at 80 Pa.
JUMP_PA = 150.0
COARSE = {"mesh__mouth_size_over_Rp": 0.07, "mesh__bulk_size_over_Rp": 0.7, "output__fields": False}


def viscoelastic(beta, relaxation_s, protocol, **changes):
    material = {
        "model": "viscoelastic",
        "youngs_modulus_Pa": E,
        "poissons_ratio": NU,
        "beta": beta,
        "relaxation_time_s": relaxation_s,
    }
    return scene_dict(
        material=material, loading__pressures_Pa=None, loading__protocol=protocol, **{**COARSE, **changes}
    )


def run(tmp_path, data):
    result = run_scene(parse_scene(data), tmp_path)
    assert result.status == "completed", result.message
    return result


def elastic_length(tmp_path, pressure_Pa, youngs=E, nu=NU):
    data = scene_dict(
        material={"model": "neo-hookean", "youngs_modulus_Pa": youngs, "poissons_ratio": nu},
        loading__pressures_Pa=[pressure_Pa],
        **COARSE,
    )
    return run(tmp_path, data).states[-1].length


def test_long_time_limit_is_the_elastic_equilibrium(tmp_path):
    """t >> lambda: the Maxwell mode has relaxed and (S4) alone remains, within 0.2%."""
    protocol = [{"ramp_to_Pa": TARE + 150.0, "over_s": 0.5}, {"hold_s": 30.0}]
    creep = run(tmp_path / "ve", viscoelastic(1.0, 1.0, protocol)).states[-1].length
    assert creep == pytest.approx(elastic_length(tmp_path / "el", TARE + 150.0), rel=2e-3)


def test_fast_ramp_jump_is_elastic_with_shear_modulus_one_plus_beta(tmp_path):
    """over_s << lambda at small dp/E: the jump is the elastic response with shear modulus
    (1 + beta) G and the same bulk modulus kappa, within 2%."""
    beta = 1.5
    result = run(tmp_path / "ve", viscoelastic(beta, 1000.0, [{"ramp_to_Pa": TARE + JUMP_PA, "over_s": 0.05}]))
    G, kappa = E / (2 * (1 + NU)), E / (3 * (1 - 2 * NU))
    G_fast = (1 + beta) * G
    E_fast = 9 * kappa * G_fast / (3 * kappa + G_fast)
    nu_fast = (3 * kappa - 2 * G_fast) / (2 * (3 * kappa + G_fast))
    jump = result.states[-1].length
    assert jump == pytest.approx(elastic_length(tmp_path / "el", TARE + JUMP_PA, E_fast, nu_fast), rel=2e-2)


@pytest.mark.mpi  # the trial check is collective
def test_release_recovers_the_tare_shape():
    """After the suction is released, L recovers with the solid's retardation time
    lambda (1 + beta) (a standard linear solid under load control): a hold of 10 of those brings
    it back within 1e-3 Rp. No Newton solve fails on the way: at the tare the few pressed points
    are in the contact law's soft onset, and a full step that lifts them all off the glass is
    damped back (aspiration.solver.equilibrium.ContactKept) instead of converging on the floating
    branch and being rejected as lost contact."""
    lam, beta = 1.0, 1.0
    protocol = [
        {"ramp_to_Pa": TARE + 200.0, "over_s": 0.5},
        {"hold_s": 3.0},
        {"ramp_to_Pa": TARE, "over_s": 0.5},
        {"hold_s": 10 * lam * (1 + beta)},
    ]
    simulation = Simulation(parse_scene(viscoelastic(beta, lam, protocol)))
    solution = simulation.solve()
    assert solution.status == "completed", solution.message
    lengths = np.array([s.length for s in solution.states])
    assert lengths.max() > 0.3
    assert abs(lengths[-1]) < 1e-3
    assert simulation.equilibrium.loading.stats.failures == 0


@pytest.mark.mpi
def test_a_trial_that_lifts_the_cell_off_the_glass_is_not_admitted():
    """The loading solver's ContactKept on the seated tare state: a rigid axial shift out of the
    mouth by 0.05 Rp leaves no point pressed and is refused; the same shift into the mouth is
    admitted."""
    simulation = Simulation(parse_scene(viscoelastic(1.0, 1.0, [{"hold_s": 1.0}])))
    simulation.solve()
    check, w = simulation.equilibrium.loading.check, simulation.problem.w
    _, dofs = simulation.problem.W.sub(0).collapse()
    axial = np.asarray(dofs).reshape(-1, 2)[:, 1]
    seated = w.x.array.copy()
    check.start()
    for shift, admitted in ((-0.05, False), (0.05, True)):
        w.x.array[:] = seated
        w.x.array[axial] += shift
        w.x.scatter_forward()
        assert check.admits() is admitted


def test_time_integration_converges_at_second_order_on_the_scene(tmp_path):
    """Fixed steps dt, dt/2, dt/4 on the aspiration scene (lambda = 2 s, fast creep): L at the
    end of the hold converges at order 2 (within 0.2). The contact is path independent, so the
    only step dependence left is the time integration. Quads at mouth 0.05: on coarser meshes the
    seal's place at the edge of the contact arc moves L by about 1e-5, the size of the dt/4
    difference. (On
    examples/creep.yaml itself the time error at the end of a 20 s hold is below 5e-5 Rp even
    with dt = lambda / 2, under the contact's noise floor, so the order cannot be read there.)"""
    protocol = [{"ramp_to_Pa": TARE + 120.0, "over_s": 1.0}, {"hold_s": 4.0}]
    ends = []
    for dt in (0.5, 0.25, 0.125):
        data = viscoelastic(
            1.0,
            2.0,
            protocol,
            solver__time_stepping={"fixed_step_s": dt},
            mesh__element="quadrilateral",
            mesh__mouth_size_over_Rp=0.05,
        )
        ends.append(run(tmp_path / str(dt), data).states[-1].length)
    coarse, medium, fine = ends
    order = np.log2(abs(coarse - medium) / abs(medium - fine))
    assert abs(order - 2.0) < 0.2, (ends, order)


def test_default_stepping_is_within_half_a_percent_of_refined(tmp_path):
    """examples/creep.yaml shortened to a 60 s hold: the default adaptive steps against steps
    refined by a 400x tighter stress tolerance (1e-5 G), L(t) over the hold within 0.5%."""
    import yaml
    from conftest import EXAMPLES

    base = yaml.safe_load((EXAMPLES / "creep.yaml").read_text())
    base["loading"]["protocol"] = [{"ramp_to_Pa": 372.0, "over_s": 0.5}, {"hold_s": 60.0}]
    base["output"] = {"fields": False}
    curves = []
    for name, tol in (("default", None), ("refined", 1e-5)):
        data = yaml.safe_load(yaml.safe_dump(base))
        if tol is not None:
            data["solver"] = {"time_stepping": {"stress_tolerance_over_G": tol}}
        states = run(tmp_path / name, data).states
        curves.append((np.array([s.time for s in states]), np.array([s.length for s in states])))
    (t_default, L_default), (t_refined, L_refined) = curves
    hold = t_default >= 0.5
    reference = np.interp(t_default[hold], t_refined, L_refined)
    assert np.max(np.abs(L_default[hold] - reference)) < 5e-3 * np.max(L_refined)
    assert len(t_refined) > 2 * len(t_default)  # the refinement really refined

"""The biphasic cell (S8)-(S10) on the aspiration scene: its limits, mass balance, stability."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import scene_dict

from aspiration.model.config import parse_scene
from aspiration.run import run_scene

E, NU, TARE = 480.0, 0.4, 10.0
COARSE = {"mesh__mouth_size_over_Rp": 0.07, "mesh__bulk_size_over_Rp": 0.7, "output__fields": False}
K_CELL = 7.7e-15  # m^4 / (N s), docs/model.md §4; the drainage time Rp^2 / (H_A k) is then ~1.2 s


def biphasic(permeability, protocol, **changes):
    material = {
        "model": "biphasic",
        "youngs_modulus_Pa": E,
        "poissons_ratio": NU,
        "permeability_m4_per_Ns": permeability,
    }
    return scene_dict(
        material=material, loading__pressures_Pa=None, loading__protocol=protocol, **{**COARSE, **changes}
    )


def run(tmp_path, data):
    result = run_scene(parse_scene(data), tmp_path)
    assert result.status == "completed", result.message
    return result


def elastic_length(tmp_path, pressure_Pa, youngs=E, nu=NU, **changes):
    data = scene_dict(
        material={"model": "neo-hookean", "youngs_modulus_Pa": youngs, "poissons_ratio": nu},
        loading__pressures_Pa=[pressure_Pa],
        **{**COARSE, **changes},
    )
    return run(tmp_path, data).states[-1].length


def test_mass_balance_volume_loss_is_the_integrated_outflow(tmp_path):
    """The cell's volume change equals the time integral of the fluid flux through its surface
    (backward Euler, exact for the discrete balance), to 1e-6 relative."""
    result = run(tmp_path, biphasic(K_CELL, [{"ramp_to_Pa": TARE + 200.0, "over_s": 0.5}, {"hold_s": 3.0}]))
    tare, last = result.states[0], result.states[-1]
    from aspiration.model.geometry import build_geometry  # the reference volume of this very mesh

    scene = parse_scene(biphasic(K_CELL, [{"hold_s": 1.0}]))
    from aspiration.model.problem import build_problem
    from aspiration.solver.quantities import VolumeChange

    volume = VolumeChange(build_problem(scene, build_geometry(scene))).reference_volume
    lost = (tare.volume_change - last.volume_change) * volume
    assert lost > 0
    assert last.fluid_expelled == pytest.approx(lost, rel=1e-6)


def test_drained_limit_without_seepage_is_the_compressible_elastic_cell(tmp_path):
    """With the pipette fluid at bath pressure (no pressure difference across the cell), a long
    hold drains the cell to the compressible elastic (S4) solution, within 0.5%."""
    data = biphasic(
        K_CELL,
        [{"ramp_to_Pa": TARE + 150.0, "over_s": 0.5}, {"hold_s": 30.0}],
        solver__darcy={"lumen_pressure": "bath"},
    )
    drained = run(tmp_path / "bi", data).states[-1].length
    assert drained == pytest.approx(elastic_length(tmp_path / "el", TARE + 150.0), rel=5e-3)


def test_drained_limit_with_seepage_lies_between_compressible_and_incompressible(tmp_path):
    """docs/model.md §4 conditions (p = -dp inside the pipette): the long-hold state is the steady
    seepage state, which a quasi-static ramp (each step drained) reaches too, within 0.5%;
    it lies between the compressible and incompressible elastic cells (as the reference
    study found). The slow ramp lags the drained path by about (drainage time) / (ramp time),
    6e-4 here."""
    held = run(tmp_path / "held", biphasic(K_CELL, [{"ramp_to_Pa": TARE + 150.0, "over_s": 0.5}, {"hold_s": 30.0}]))
    slow = run(tmp_path / "slow", biphasic(K_CELL, [{"ramp_to_Pa": TARE + 150.0, "over_s": 2000.0}]))
    L_held, L_slow = held.states[-1].length, slow.states[-1].length
    assert L_held == pytest.approx(L_slow, rel=5e-3)
    compressible = elastic_length(tmp_path / "c", TARE + 150.0)
    incompressible = elastic_length(tmp_path / "i", TARE + 150.0, youngs=3 * E / (2 * (1 + NU)), nu=0.5)
    assert incompressible < L_held < compressible


UNDRAINED_TARE = 1.0  # Pa; why not the usual 10 Pa: see the test below


def test_undrained_limit_is_the_incompressible_elastic_cell(tmp_path):
    """k = 1e-20 (no drainage in the ramp): the response is the incompressible elastic cell
    with the skeleton's shear modulus, within 1%. The tare is drained (held for minutes in the
    experiment), so the biphasic cell sits in the mouth as the compressible one does; at a 10 Pa
    tare that seating differs from the incompressible cell's enough to move L by 1.5% (the
    same tare effect as in the Maxwell jump test), at 1 Pa by 0.3%."""
    result = run(
        tmp_path / "bi",
        biphasic(
            1e-20, [{"ramp_to_Pa": UNDRAINED_TARE + 150.0, "over_s": 0.5}], loading__tare_pressure_Pa=UNDRAINED_TARE
        ),
    )
    G = E / (2 * (1 + NU))
    incompressible = elastic_length(
        tmp_path / "el", UNDRAINED_TARE + 150.0, youngs=3 * G, nu=0.5, loading__tare_pressure_Pa=UNDRAINED_TARE
    )
    assert result.states[-1].length == pytest.approx(incompressible, rel=1e-2)


def significant_extrema(values: np.ndarray, threshold: float) -> int:
    """Local extrema of a sequence, counting only swings larger than threshold (a zigzag
    filter): a smooth bump has 1, a node-to-node oscillation one per node."""
    count, direction, anchor = 0, 0, values[0]
    for v in values[1:]:
        if direction >= 0 and v < anchor - threshold:
            count += direction > 0
            direction, anchor = -1, v
        elif direction <= 0 and v > anchor + threshold:
            count += direction < 0
            direction, anchor = 1, v
        elif (direction > 0 and v > anchor) or (direction < 0 and v < anchor):
            anchor = v
    return count


def test_significant_extrema_tells_a_bump_from_a_checkerboard():
    x = np.linspace(0.0, 1.0, 41)
    bump = np.exp(-(((x - 0.5) / 0.1) ** 2))
    assert significant_extrema(bump, 0.02) == 1
    assert significant_extrema(bump + 0.3 * (-1) ** np.arange(41), 0.02) >= 30


def test_near_undrained_pressure_is_smooth_near_the_seal(tmp_path):
    """k = 1e-20: along the cell surface from the lumen, across the seal and the contact arc to
    the bath, the fluid pressure (its Q1 vertex values) rises to one peak under the lip and
    falls: no more than 3 swings above 2% of its range (the undershoots at the two ends of the
    contact arc are the contact pressure's own), where a spurious checkerboard gives one per
    vertex."""
    from aspiration.io.results import read_fields

    data = biphasic(
        1e-20,
        [{"ramp_to_Pa": UNDRAINED_TARE + 150.0, "over_s": 0.5}],
        loading__tare_pressure_Pa=UNDRAINED_TARE,
        output__fields=True,
    )
    run(tmp_path, data)
    summary = json.loads((tmp_path / "summary.json").read_text())
    fields = read_fields(tmp_path, summary)
    last = fields.times[-1]
    p = fields.values("fluid_pressure_Pa", last)[:, 0]
    X = fields.nodes_um
    centre = 0.5 * (X[:, 1].max() + X[:, 1].min())
    radius = 0.5 * summary["inputs"]["cell"]["diameter_um"]
    on_surface = np.isclose(np.hypot(X[:, 0], X[:, 1] - centre), radius, rtol=1e-6)
    angle = np.degrees(np.arctan2(X[on_surface, 0], X[on_surface, 1] - centre))
    window = (angle > 5.0) & (angle < 50.0)  # the lumen side, the seal (~21 deg), the lip, the bath side
    order = np.argsort(angle[window])
    vertices = p[on_surface][window][order][::2]  # Q1 dofs: the P2 output's midpoints are averages
    swing = vertices.max() - vertices.min()
    assert swing > 100.0, "the contact should press the fluid pressure up under the lip"
    assert significant_extrema(vertices, 0.02 * swing) <= 3, np.round(vertices, 1)


def length_at(result, t):
    return next(s.length for s in result.states if math.isclose(s.time, t, abs_tol=1e-9))


def test_time_step_convergence_is_first_order(tmp_path):
    """Backward Euler in the mass balance (S9) is first order: L at t = 0.25 s after a pressure
    step converges at order 1 +- 0.2 under fixed steps. The scene is chosen so the time error
    stands above the solver's noise floor (the seal settles on the contact centroid to a
    tolerance): a step load and no seepage (lumen_pressure: bath) make the creep large and fast.
    Nearer the step (t = 0.1 s) the order is
    still below 1, as expected for consolidation (dL/dt ~ t^-1/2); at t = 0.5 s the error is
    at the noise floor."""
    protocol = [{"ramp_to_Pa": TARE + 150.0, "over_s": 0.0}, {"hold_s": 0.25}]
    lengths = []
    for dt in (0.025, 0.0125, 0.00625):
        data = biphasic(
            K_CELL, protocol, solver__time_stepping={"fixed_step_s": dt}, solver__darcy={"lumen_pressure": "bath"}
        )
        lengths.append(run(tmp_path / f"dt{dt}", data).states[-1].length)
    order = math.log2(abs(lengths[0] - lengths[1]) / abs(lengths[1] - lengths[2]))
    assert order == pytest.approx(1.0, abs=0.2)


def test_default_stepping_is_within_half_a_percent_of_the_refined_curve(tmp_path):
    """The study scene (ramp 0.5 s, seepage into the pipette): default adaptive steps against
    fixed 0.0125 s steps (whose time error is about 1e-5), at the ramp end and in the hold."""
    protocol = [{"ramp_to_Pa": TARE + 150.0, "over_s": 0.5}, {"hold_s": 2.5}]
    times = [0.5, 1.0, 1.5, 3.0]
    refined = run(
        tmp_path / "refined",
        biphasic(K_CELL, protocol, solver__time_stepping={"fixed_step_s": 0.0125}, output__times_s=times),
    )
    default = run(tmp_path / "default", biphasic(K_CELL, protocol, output__times_s=times))
    for t in times:
        assert length_at(default, t) == pytest.approx(length_at(refined, t), rel=5e-3)

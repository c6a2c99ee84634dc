"""The hard cases. Each either converges and passes physical checks, or stops with one line
naming the state it reached and keeps every finished state on disk. docs/robustness.md records
how far each gets. `make test-hard` runs them all, on P2/P1 triangles (the default) and on Q2/Q1
quads; CI runs the ones marked `ci`, on triangles."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, scene_dict

from aspiration.model.config import parse_scene
from aspiration.model.scales import Scales
from aspiration.run import run_scene

E = 480.0
ELASTIC = {"model": "neo-hookean", "youngs_modulus_Pa": E, "poissons_ratio": 0.4}
MAXWELL = {"model": "viscoelastic", "youngs_modulus_Pa": E, "poissons_ratio": 0.4, "beta": 1.0}
BIPHASIC = {"model": "biphasic", "youngs_modulus_Pa": E, "poissons_ratio": 0.4}


def dp(over_E: float) -> float:
    return over_E * E


# L/Rp >= 3 on the default settings: examples/large-aspiration.yaml, pulled on to dp/E = 2.7
LARGE_ASPIRATION = {
    **{k: v for k, v in yaml.safe_load((EXAMPLES / "large-aspiration.yaml").read_text()).items() if k != "output"},
    "loading__pressures_Pa": [dp(1.0), dp(2.0), dp(2.7)],
}

CASES = {
    # name: (scene changes, what a converged run must also satisfy)
    "large aspiration L/Rp >= 3": LARGE_ASPIRATION,
    "dp/E = 2": dict(material=ELASTIC, loading__pressures_Pa=[dp(1.0), dp(2.0)]),
    "nu = 0.5 exactly": dict(
        material={**ELASTIC, "poissons_ratio": 0.5}, loading__pressures_Pa=[dp(0.5), dp(1.0), dp(2.0)]
    ),
    "nu = 0.499": dict(material={**ELASTIC, "poissons_ratio": 0.499}, loading__pressures_Pa=[dp(0.5), dp(1.0)]),
    "Dc/Dp = 1.3": dict(material=ELASTIC, cell__diameter_um=6.5, loading__pressures_Pa=[dp(0.25), dp(0.5)]),
    "sharp corner rf = 0.02 Rp": dict(
        material=ELASTIC, pipette__corner_radius_um=0.05, loading__pressures_Pa=[dp(0.25), dp(0.5)]
    ),
    "k = 1e-20": dict(
        material={**BIPHASIC, "permeability_m4_per_Ns": 1e-20},
        loading__pressures_Pa=None,
        loading__protocol=[{"ramp_to_Pa": 372.0, "over_s": 0.5}, {"hold_s": 60.0}],
    ),
    "lambda = 0.01 s, 1 s steps": dict(
        material={**MAXWELL, "relaxation_time_s": 0.01},
        loading__pressures_Pa=None,
        loading__protocol=[{"ramp_to_Pa": 210.0, "over_s": 2.0}, {"hold_s": 10.0}],
        solver__time_stepping={"fixed_step_s": 1.0},
    ),
    "pressure step, viscoelastic": dict(
        material={**MAXWELL, "relaxation_time_s": 20.0},
        loading__pressures_Pa=None,
        loading__protocol=[{"ramp_to_Pa": 372.0, "over_s": 0.0}, {"hold_s": 20.0}],
    ),
    "pressure step, biphasic": dict(
        material={**BIPHASIC, "permeability_m4_per_Ns": 7.7e-15},
        loading__pressures_Pa=None,
        loading__protocol=[{"ramp_to_Pa": 372.0, "over_s": 0.0}, {"hold_s": 5.0}],
    ),
    "release after a long hold": dict(
        material={**MAXWELL, "relaxation_time_s": 20.0},
        loading__pressures_Pa=None,
        loading__protocol=[
            {"ramp_to_Pa": 372.0, "over_s": 0.5},
            {"hold_s": 180.0},
            {"ramp_to_Pa": 10.0, "over_s": 0.5},
            {"hold_s": 200.0},
        ],
    ),
}
# Rp: the penalty lets the lip sink in by t h / (penalty_factor G), about 1e-2 Rp (25 nm) at the
# highest contact pressures on the default mesh; the warning threshold is 5e-3
MAX_PENETRATION = 1e-2
MAX_PENETRATION_OF: dict[str, float] = {}
# cases that must get at least this far (L/Rp), converged or not; the states up to there must pass
# the physical checks
MUST_REACH = {"large aspiration L/Rp >= 3": 3.0, "Dc/Dp = 1.3": 0.3}
CI = {
    "dp/E = 2",
    "nu = 0.5 exactly",
    "Dc/Dp = 1.3",
    "k = 1e-20",
    "lambda = 0.01 s, 1 s steps",
    "pressure step, biphasic",
    "release after a long hold",
}


FAMILIES = {"triangle": "", "quadrilateral": "-quads"}


def _param(name, element):
    marks = [pytest.mark.ci] if name in CI and element == "triangle" else []
    return pytest.param(name, element, marks=marks, id=name.replace(" ", "_") + FAMILIES[element])


def rows(directory):
    with (directory / "aspiration.csv").open() as f:
        return list(csv.DictReader(f))


def check_physics(states, protocol, max_penetration=MAX_PENETRATION):
    """Converged: no penetration beyond the accepted tolerance, a bounded volume, L monotone
    in a monotone loading (each segment), and finite everywhere."""
    lengths = np.array([s.length for s in states])
    assert np.all(np.isfinite(lengths))
    assert max(s.penetration for s in states) <= max_penetration
    assert all(0.5 < 1 + s.volume_change < 1.01 for s in states)  # compression at most
    if protocol is None:
        assert np.all(np.diff(lengths) > -1e-4)


def check_clean_stop(result, directory):
    """Stopped: one line naming where, and every finished state on disk."""
    assert result.status == "failed"
    assert "\n" not in result.message
    # where it stopped: the state reached, or the seating stage (before any state exists)
    assert ("L/Rp" in result.message or "stalled" in result.message) if result.states else "seating" in result.message
    summary = json.loads((directory / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["message"] == result.message
    on_disk = rows(directory) if (directory / "aspiration.csv").exists() else []
    assert len(on_disk) == len(result.states)


@pytest.mark.hard
@pytest.mark.parametrize(("name", "element"), [_param(n, e) for e in FAMILIES for n in CASES])
def test_hard_case_converges_or_stops_cleanly(name, element, tmp_path, record_property):
    changes = CASES[name]
    data = scene_dict(**{"output__fields": False, "mesh__element": element, **changes})
    scene = parse_scene(data)
    result = run_scene(scene, tmp_path)
    reached = max((s.length for s in result.states), default=0.0)
    record_property("outcome", f"{result.status}: max L/Rp = {reached:.3f}; {result.message}")
    states = len(result.states)
    print(f"\nHARD {name} {element}: {result.status}, max L/Rp = {reached:.3f}, states = {states}; {result.message}")
    max_penetration = MAX_PENETRATION_OF.get(name, MAX_PENETRATION)
    if result.status == "completed":
        check_physics(result.states, changes.get("loading__protocol"), max_penetration)
    else:
        check_clean_stop(result, tmp_path)
    if name in MUST_REACH:
        assert reached >= MUST_REACH[name]
        first = next(i for i, s in enumerate(result.states) if s.length >= MUST_REACH[name])
        check_physics(result.states[: first + 1], None, max_penetration)
    if name == "Dc/Dp = 1.3":  # drawn in: docs/robustness.md shows the peak converge with the mesh
        assert result.status == "failed" and "a limit point of the model" in result.message
        assert "the stop converges with the mesh" in result.message, result.mesh_check
        peak_Pa = Scales.of(scene).to_Pa(max(s.suction for s in result.states))
        assert 69.0 < peak_Pa < 72.0
    if name == "release after a long hold" and result.status == "completed":
        assert result.states[-1].length < 0.05  # recovers (Rp)


# E 260 Pa, nu 0.3, Dc 10 um: the soft, compressible, small cell of the envelope, pulled to 280 Pa
CRUSHED = dict(
    material={"model": "neo-hookean", "youngs_modulus_Pa": 260.0, "poissons_ratio": 0.3},
    cell__diameter_um=10.0,
    loading__pressures_Pa=[140.0, 280.0],
    output__fields=False,
)


@pytest.mark.hard  # `make test-hard` only: five solves of the mesh check and one more, 5 min
def test_a_stop_where_the_lip_crushes_the_cell_says_it_is_the_models_limit(tmp_path):
    """(S4)'s volumetric pressure is bounded by kappa, so the lip can squeeze material flat: this
    scene stops near 275 Pa on every mesh tried (docs/robustness.md) with J near 0 under the lip.
    Its contact has by then outgrown the 1 Rp mouth band, so the run repeats itself with a wider
    band and then on two finer meshes, finds the stop where it was, and says it is the model's;
    the log volumetric energy, whose pressure grows without bound, completes."""
    quadratic = run_scene(parse_scene(scene_dict(**CRUSHED)), tmp_path / "quadratic")
    check_clean_stop(quadratic, tmp_path / "quadratic")
    assert quadratic.states[-1].min_volume_ratio < 0.05
    assert "material.volumetric: log" in quadratic.message
    assert "the stop converges with the mesh" in quadratic.message and "so it is the model's" in quadratic.message
    first, *compared = quadratic.mesh_check
    assert first.outgrew_band and compared[0].band_over_Rp > first.band_over_Rp, quadratic.mesh_check
    assert [(a.level, a.outgrew_band) for a in compared] == [(0, False), (1, False), (2, False)]
    assert all(265.0 < a.reached_Pa < 280.0 for a in quadratic.mesh_check), quadratic.mesh_check
    crushed = dict(CRUSHED, material={**CRUSHED["material"], "volumetric": "log"})
    log = run_scene(parse_scene(scene_dict(**crushed)), tmp_path / "log")
    assert log.status == "completed", log.message
    assert min(s.min_volume_ratio for s in log.states) > 0.1

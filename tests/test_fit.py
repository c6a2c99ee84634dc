"""aspirate fit: bad data, the two structures it exploits, and recovery of known parameters.

Synthetic data come from the same model and mesh as the fit (full FE solves at the true
parameters, with the real tare and ramp), plus 1% noise with a fixed seed: this tests the
optimizer and the structure exploitation, not the model.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, scene_dict
from mpi4py import MPI

import aspiration
from aspiration.cli import EXIT_BAD_INPUT, EXIT_OK
from aspiration.cli import fit as fit_cli
from aspiration.model.config import ConfigError, parse_scene
from aspiration.model.half_space import AVERAGE_CELL, sato_length_over_Rp
from aspiration.studies import fit

MESH = {"mesh__mouth_size_over_Rp": 0.07, "mesh__bulk_size_over_Rp": 0.7, "output__fields": False}
RP_UM = 2.5
NU = 0.4
# creep: a short hold and a moderate step keep each solve around a second
CREEP_STEP_PA, RAMP_S, HOLD_S = 150.0, 0.5, 30.0
CREEP_TIMES = np.round(np.arange(0.2, HOLD_S + 0.1, 0.2), 10)  # inside the ramp too
CREEP_TRUE = {"youngs_modulus_Pa": 480.0, "beta": 1.0, "relaxation_time_s": 4.0}
CREEP_FIT = {
    "youngs_modulus_Pa": {"initial": 360.0, "bounds": [100.0, 3000.0]},
    "beta": {"initial": 0.6, "bounds": [0.0, 10.0]},
    "relaxation_time_s": {"initial": 8.0, "bounds": [0.5, 100.0]},
}
ELASTIC_PRESSURES = [40.0, 80.0, 120.0, 160.0, 200.0]
ELASTIC_TRUE_E = 480.0


def creep_dict(material: dict, fit_section: dict | None = None) -> dict:
    data = scene_dict(
        material={"model": "viscoelastic", "poissons_ratio": NU, **material},
        loading__pressures_Pa=None,
        loading__protocol=[{"ramp_to_Pa": CREEP_STEP_PA, "over_s": RAMP_S}, {"hold_s": HOLD_S}],
        **MESH,
    )
    if fit_section is not None:
        data["fit"] = fit_section
    return data


def elastic_dict(youngs_Pa: float, fit_section: dict | None = None) -> dict:
    data = scene_dict(
        material={"model": "neo-hookean", "youngs_modulus_Pa": youngs_Pa, "poissons_ratio": NU},
        loading__pressures_Pa=ELASTIC_PRESSURES,
        **MESH,
    )
    if fit_section is not None:
        data["fit"] = fit_section
    return data


def solve(data: dict) -> list:
    """A full solve as `aspirate run` does it (seated at the real tare), without files."""
    solution = aspiration.solve(parse_scene(data), MPI.COMM_SELF)
    assert solution.completed, solution.message
    return solution.states


def noisy(lengths_um: np.ndarray, seed: int) -> np.ndarray:
    """1% of the largest length, Gaussian, reproducible."""
    return lengths_um + 0.01 * lengths_um.max() * np.random.default_rng(seed).standard_normal(lengths_um.size)


def write_case(tmp_path, data: dict, header: str, x: np.ndarray, length_um: np.ndarray) -> argparse.Namespace:
    (tmp_path / "data.csv").write_text(header + "\n" + "".join(f"{a:.10g},{b:.10g}\n" for a, b in zip(x, length_um)))
    data = {**data, "output": {"directory": str(tmp_path / "out")}}
    (tmp_path / "fit.yaml").write_text(yaml.safe_dump(data))
    return argparse.Namespace(config=tmp_path / "fit.yaml", out=None, force=False)


# -- input errors: one line, exit 2, no solve -------------------------------------------------
BAD_DATA = {
    "missing_column": ("time_s,L_um\n1,0.5\n2,0.6\n", "missing columns: need time_s,length_um"),
    "non_monotone_time": ("time_s,length_um\n1,0.5\n3,0.6\n2,0.7\n", "line 4: time_s = 2 does not increase"),
    "negative_length": ("time_s,length_um\n1,0.5\n2,-0.1\n3,0.7\n", "line 3: length_um = -0.1 is negative"),
    "empty": ("", "empty file"),
    "header_only": ("time_s,length_um\n", "no rows below the header"),
    "not_a_number": ("time_s,length_um\n1,0.5\n2,abc\n3,0.7\n", "line 3: length_um = 'abc' is not a number"),
    "after_protocol": ("time_s,length_um\n1,0.5\n2,0.6\n3,0.6\n40,0.7\n", "time_s = 40 in"),
    "equilibria_for_creep_model": (
        "pressure_Pa,length_um\n50,0.5\n60,0.6\n70,0.7\n80,0.8\n",
        "holds equilibria (pressure_Pa) but material.model = 'viscoelastic'",
    ),
}


@pytest.mark.parametrize("case", BAD_DATA)
def test_bad_data_file_is_one_line_and_exit_2(tmp_path, capsys, case):
    text, expected = BAD_DATA[case]
    args = write_case(tmp_path, creep_dict({}, {"data": "data.csv", "parameters": CREEP_FIT}), "", [], [])
    (tmp_path / "data.csv").write_text(text)
    assert fit_cli.main(args) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("aspirate: error: "), err
    assert expected in err[0]
    assert not (tmp_path / "out").exists()


def test_aspirate_fit_reports_bad_data_without_traceback(tmp_path):
    args = write_case(tmp_path, creep_dict({}, {"data": "data.csv", "parameters": CREEP_FIT}), "", [], [])
    (tmp_path / "data.csv").write_text("time_s,length_um\n1,0.5\n0.5,0.6\n")
    done = subprocess.run(
        [sys.executable, "-m", "aspiration", "fit", str(args.config)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"aspirate: error: {tmp_path / 'data.csv'} line 3: time_s = 0.5 does not increase (the row before has 1): "
        "give the rows in time order, each time once"
    ]


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (
            {"beta": {"initial": 20.0, "bounds": [0.0, 10.0]}},
            "fit.parameters.beta: initial = 20 is outside bounds [0, 10]",
        ),
        (
            {"beta": {"initial": 1.0, "bounds": [10.0, 0.0]}},
            "fit.parameters.beta: bounds = [10.0, 0.0]: give [lower, upper]",
        ),
        (
            {"relaxation_time_s": {"initial": 1.0, "bounds": [0.0, 10.0]}},
            "relaxation_time_s.bounds = [0.0, 10.0]: the lower bound must be > 0",
        ),
        ({"poissons_ratio": {"initial": 0.4, "bounds": [0.0, 0.5]}}, "fit.parameters.poissons_ratio: unknown key"),
    ],
)
def test_bad_fit_section_is_one_line(change, expected):
    with pytest.raises(ConfigError) as info:
        parse_scene(creep_dict({}, {"data": "data.csv", "parameters": {**CREEP_FIT, **change}}))
    assert "\n" not in str(info.value) and expected in str(info.value)


def test_fit_rejects_parameters_the_model_lacks_and_long_protocols():
    with pytest.raises(ConfigError, match="material.model = 'elastic' has no beta"):
        parse_scene(elastic_dict(480.0, {"data": "d.csv", "parameters": {"beta": CREEP_FIT["beta"]}}))
    data = creep_dict({}, {"data": "d.csv", "parameters": CREEP_FIT})
    data["loading"]["protocol"] += [{"ramp_to_Pa": 10.0, "over_s": 0.5}, {"hold_s": 10.0}]
    with pytest.raises(ConfigError, match="a creep fit needs one ramp then one hold"):
        parse_scene(data)
    tense = elastic_dict(
        480.0, {"data": "d.csv", "parameters": {"youngs_modulus_Pa": {"initial": 300.0, "bounds": [50.0, 5000.0]}}}
    )
    tense["material"]["cortical_tension_N_per_m"] = 1e-4
    with pytest.raises(ConfigError, match="cortical_tension_N_per_m = 0.0001: the elastic fit reads one continuation"):
        parse_scene(tense)


class RecordingSolves:
    """Stands in for fit.Solves: keeps every scene a model solves and answers with a made-up
    rising curve (3 states), so that no finite-element solve runs."""

    def __init__(self):
        self.scenes, self.count, self.stop_reason = [], 0, None

    def states(self, scene, stop_length=math.inf):
        from types import SimpleNamespace

        self.scenes.append(scene)
        self.count += 1
        return [SimpleNamespace(suction=0.1 * k, length=0.1 * k, time=1.0 * k) for k in (1, 2, 3)], True


MOONEY_RIVLIN = {"energy": "mooney-rivlin", "second_invariant_share": 0.3}


@pytest.mark.parametrize("kind", ["equilibria", "creep"])
def test_both_fits_solve_the_scenes_own_energy(kind):
    """A Mooney-Rivlin cell is fitted as it is (docs/fitting.md: both structures hold for any
    energy with its share fixed): check_data accepts it, and every scene the fit solves keeps
    the energy and its share, whatever E, beta and lambda it tries."""
    if kind == "creep":
        data = creep_dict(MOONEY_RIVLIN, {"data": "d.csv", "parameters": CREEP_FIT})
        measured = fit.Measured("creep", CREEP_TIMES, np.ones_like(CREEP_TIMES), "synthetic")
    else:
        section = {"data": "d.csv", "parameters": {"youngs_modulus_Pa": CREEP_FIT["youngs_modulus_Pa"]}}
        data = elastic_dict(480.0, section)
        data["material"].update(model="elastic", **MOONEY_RIVLIN)
        measured = fit.Measured("equilibria", np.array(ELASTIC_PRESSURES), np.ones(5), "synthetic")
    scene = parse_scene(data)
    fit.check_data(measured, scene)
    solves = RecordingSolves()
    if kind == "creep":
        bounds = {n: p["bounds"] for n, p in CREEP_FIT.items()}
        model = fit.CreepModel(scene, measured, solves, 5.0, 0.5, 0.01, bounds, {})
        model.jacobian({**CREEP_TRUE, "beta": 0.0}, list(CREEP_FIT))  # beta = 0: the elastic limit
    else:
        fit.ElasticModel(scene, measured, solves, [100.0, 3000.0])
    assert solves.scenes
    for solved in solves.scenes:
        assert (solved.material.energy, solved.material.second_invariant_share) == ("mooney-rivlin", 0.3)


def test_example_data_is_the_average_cell_of_S1():
    data = fit.read_data(EXAMPLES / "data" / "average_chondrocyte.csv")
    assert data.kind == "creep" and np.array_equal(data.x, np.arange(1.0, 181.0))
    expected = RP_UM * sato_length_over_Rp(data.x, 362.0, **AVERAGE_CELL)
    assert np.allclose(data.length_um, expected, atol=1e-6)
    config = EXAMPLES / "fit-creep.yaml"
    scene = parse_scene(yaml.safe_load(config.read_text()))
    fit.check_data(fit.read_data(fit.data_path(config, scene)), scene)
    assert scene.material.youngs_modulus_Pa == 300.0  # the initial value stands in


# -- (a) elastic: one continuation over dp/E gives every E ------------------------------------
@pytest.fixture(scope="module")
def elastic_truth() -> np.ndarray:
    """L/Rp at ELASTIC_PRESSURES for E = 480 Pa, solved directly."""
    return np.array([s.length for s in solve(elastic_dict(ELASTIC_TRUE_E)) if s.requested][1:])


def test_elastic_fit_recovers_E_within_1_percent(tmp_path, elastic_truth):
    """Also the structure (a): the continuation, read at the true E, matches the direct solve
    within 1e-3 Rp (the two are seated at different tares, E being scaled out of the one
    continuation)."""
    section = {"data": "data.csv", "parameters": {"youngs_modulus_Pa": {"initial": 300.0, "bounds": [100.0, 3000.0]}}}
    measured = noisy(elastic_truth * RP_UM, seed=1)
    args = write_case(
        tmp_path, elastic_dict(300.0, section), "pressure_Pa,length_um", np.array(ELASTIC_PRESSURES), measured
    )
    scene, data, _ = fit_cli._inputs(args)
    model = fit.ElasticModel(scene, data, fit.Solves(scene, MPI.COMM_SELF), [100.0, 3000.0])
    interpolated = model.lengths({"youngs_modulus_Pa": ELASTIC_TRUE_E})
    assert np.max(np.abs(interpolated - elastic_truth)) < 1e-3
    assert fit_cli.main(args) == EXIT_OK
    result = json.loads((tmp_path / "out" / "fit.json").read_text())
    E = result["parameters"]["youngs_modulus_Pa"]
    assert E["value"] == pytest.approx(ELASTIC_TRUE_E, rel=0.01)
    assert 0 < E["stderr"] < 0.01 * ELASTIC_TRUE_E
    assert result["check"]["max_error_um"] < 1e-3 * RP_UM
    assert (tmp_path / "out" / "fit.png").stat().st_size > 10_000


def test_a_fit_whose_contact_outgrows_its_mouth_band_solves_on_a_wider_one(tmp_path, elastic_truth):
    """By aspirate run's rule (aspiration.mesh_check), judged on the states the data need: on a
    0.5 Rp band the contact at L/Rp 0.34 already comes from 0.26 Rp beyond the touch point,
    within 0.25 Rp of the band's end. Data up to L/Rp 0.2 need none of that; data up to 0.58 move
    every solve of the fit to a 1.5 Rp band, where E is recovered as on the default band."""
    narrow = elastic_dict(480.0)
    narrow["mesh"]["mouth_band_over_Rp"] = 0.5
    scene = parse_scene(narrow)
    short = fit.Solves(scene, MPI.COMM_SELF, needed_length=0.2)
    short.states(scene)
    assert (short.count, short.bands) == (1, [0.5])

    section = {"data": "data.csv", "parameters": {"youngs_modulus_Pa": {"initial": 300.0, "bounds": [100.0, 3000.0]}}}
    data = elastic_dict(300.0, section)
    data["mesh"]["mouth_band_over_Rp"] = 0.5
    measured = noisy(elastic_truth * RP_UM, seed=1)
    args = write_case(tmp_path, data, "pressure_Pa,length_um", np.array(ELASTIC_PRESSURES), measured)
    assert fit_cli.main(args) == EXIT_OK
    result = json.loads((tmp_path / "out" / "fit.json").read_text())
    assert result["mesh"]["mouth_band_over_Rp"] == 1.5
    assert result["cost"]["solves"] == 3  # the continuation twice, then the check on the wider band
    assert result["parameters"]["youngs_modulus_Pa"]["value"] == pytest.approx(ELASTIC_TRUE_E, rel=0.01)
    assert result["check"]["max_error_um"] < 1e-3 * RP_UM


def test_a_fit_whose_band_widened_after_its_first_solve_repeats_itself_on_the_wider_band(monkeypatch):
    """A creep fit's later solve (a softer E) can outgrow the band its first ones held. Those came
    from the narrower mesh, so the fit repeats, every solve on the wider band; a widening in a
    pass's first solve (repeated at once) needs no repeat. Solves and the pass stand in."""
    from types import SimpleNamespace

    from aspiration.studies.fit import fitting

    class WideningSolves:
        def __init__(self, scene, comm, needed_length):
            self.band_over_Rp, self.bands, self.count, self.seconds = 1.0, [], 0, 0.0

        def states(self):  # the second solve of the first pass outgrows the 1 Rp band
            self.count += 1
            if self.count == 2:
                self.band_over_Rp = 2.5
            self.bands.append(self.band_over_Rp)

    passes = []

    def one_pass(scene, data, solves, *args):
        solves.states()
        solves.states()
        passes.append(list(solves.bands))
        return SimpleNamespace(), None, {}, 1

    monkeypatch.setattr(fitting, "Solves", WideningSolves)
    monkeypatch.setattr(fitting, "_fit_creep", one_pass)
    scene = parse_scene(creep_dict(CREEP_TRUE, {"data": "d.csv", "parameters": CREEP_FIT}))
    data = fit.Measured("creep", CREEP_TIMES, np.ones_like(CREEP_TIMES), "synthetic")
    result = fitting._fit(scene, data, MPI.COMM_SELF)
    assert passes == [[1.0, 2.5], [1.0, 2.5, 2.5, 2.5]]
    assert (result.mouth_band_over_Rp, result.solves) == (2.5, 4)


# -- (b) viscoelastic: one solve per (E, beta) gives every lambda -----------------------------
def test_time_rescaling_holds_within_5e_4_Rp_after_the_ramp():
    """f solved with the ramp r/lambda_a = 0.1 (lambda_a = 5 s) gives L for lambda = 2.5 s and
    10 s (ramps r/lambda = 0.2 and 0.05) within 5e-4 Rp of solves with their own ramp, from two
    ramp durations on (measured 2.2e-4 and 1.2e-4 Rp), and within 5e-3 Rp before (2.9e-3 Rp,
    0.6% of L there). Plain t/lambda is over 5 times further off after the ramp (4.2e-3 and
    2.4e-3 Rp), 0.11 Rp within it."""
    scene = parse_scene(creep_dict(CREEP_TRUE, {"data": "d.csv", "parameters": CREEP_FIT}))
    data = fit.Measured("creep", CREEP_TIMES, np.ones_like(CREEP_TIMES), "synthetic")
    solves, cache = fit.Solves(scene, MPI.COMM_SELF), {}
    bounds = {n: p["bounds"] for n, p in CREEP_FIT.items()}

    def model(anchor_s):
        return fit.CreepModel(scene, data, solves, anchor_s, 0.5, 0.01, bounds, cache)

    anchored, late = model(5.0), CREEP_TIMES >= 2 * RAMP_S
    for lam in (2.5, 10.0):
        values = {**CREEP_TRUE, "relaxation_time_s": lam}
        exact = model(lam).lengths(values)  # anchor = lambda: the ramp is the real one
        error = np.abs(anchored.lengths(values) - exact)
        plain = np.abs(anchored.curve(480.0, 1.0)(CREEP_TIMES / lam) - exact)
        assert error[late].max() < 5e-4
        assert error[~late].max() < 5e-3
        assert plain[late].max() > 5 * error[late].max()
    assert solves.count == 3


def test_creep_fit_recovers_E_beta_lambda(tmp_path):
    """E within 2%, beta and lambda within 5%, from a start 25%, 40% and 100% off."""
    states = solve(creep_dict(CREEP_TRUE) | {"output": {"fields": False, "times_s": [float(t) for t in CREEP_TIMES]}})
    lengths = {round(s.time, 9): s.length for s in states if s.requested}
    truth = np.array([lengths[round(t, 9)] for t in CREEP_TIMES]) * RP_UM
    args = write_case(
        tmp_path,
        creep_dict({}, {"data": "data.csv", "parameters": CREEP_FIT}),
        "time_s,length_um",
        CREEP_TIMES,
        noisy(truth, seed=2),
    )
    assert fit_cli.main(args) == EXIT_OK
    result = json.loads((tmp_path / "out" / "fit.json").read_text())
    values = {n: p["value"] for n, p in result["parameters"].items()}
    assert values["youngs_modulus_Pa"] == pytest.approx(CREEP_TRUE["youngs_modulus_Pa"], rel=0.02)
    assert values["beta"] == pytest.approx(CREEP_TRUE["beta"], rel=0.05)
    assert values["relaxation_time_s"] == pytest.approx(CREEP_TRUE["relaxation_time_s"], rel=0.05)
    for name, p in result["parameters"].items():  # the truth is within a few standard errors
        assert abs(p["value"] - CREEP_TRUE[name]) < 4 * p["stderr"], name
    assert result["check"]["accepted"]
    assert result["residual"]["sigma_um"] == pytest.approx(0.01 * truth.max(), rel=0.3)
    assert {"sato", "theret"} <= set(result["classic"])
    header = (tmp_path / "out" / "fit.csv").read_text().splitlines()[0]
    assert header == "time_s,length_um,fit_length_um,residual_um,half_space_length_um"


def test_elastic_fit_on_two_ranks_gives_the_serial_result(tmp_path, elastic_truth):
    """aspirate fit under mpirun -n 2 (every solve distributed) against the serial fit."""
    from conftest import mpirun_or_skip

    mpirun = mpirun_or_skip()
    section = {"data": "data.csv", "parameters": {"youngs_modulus_Pa": {"initial": 300.0, "bounds": [100.0, 3000.0]}}}
    args = write_case(
        tmp_path,
        elastic_dict(300.0, section),
        "pressure_Pa,length_um",
        np.array(ELASTIC_PRESSURES),
        noisy(elastic_truth * RP_UM, seed=2),
    )
    values = []
    for launcher, out in (([mpirun, "-n", "2"], "np2"), ([], "np1")):
        done = subprocess.run(
            [
                *launcher,
                sys.executable,
                "-m",
                "aspiration",
                "-q",
                "fit",
                str(args.config),
                "--out",
                str(tmp_path / out),
            ],
            capture_output=True,
            text=True,
            timeout=600,
            env=dict(os.environ, OMP_NUM_THREADS="1"),
        )
        assert done.returncode == 0, done.stderr
        values.append(json.loads((tmp_path / out / "fit.json").read_text())["parameters"]["youngs_modulus_Pa"])
    assert values[0]["value"] == pytest.approx(values[1]["value"], rel=1e-6)
    assert values[0]["stderr"] == pytest.approx(values[1]["stderr"], rel=1e-3)

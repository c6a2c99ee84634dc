"""End to end on examples/elastic.yaml: outputs, Newton behaviour, no penetration."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from conftest import EXAMPLES

from aspiration.cli import main
from aspiration.model.config import load_scene
from aspiration.run import run_scene


@pytest.fixture(scope="module")
def example_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("elastic")
    result = run_scene(load_scene(EXAMPLES / "elastic.yaml"), out)
    return out, result


def test_cli_writes_the_three_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    scene = EXAMPLES / "elastic.yaml"
    assert main(["-q", "run", str(scene), "--out", str(out)]) == 0
    assert "L/Rp" in capsys.readouterr().out
    rows = list(csv.DictReader((out / "aspiration.csv").open()))
    for column in ("step", "time_s", "pressure_Pa", "length_um", "length_over_Rp", "newton_iterations"):
        assert column in rows[0]
    requested = [float(r["pressure_Pa"]) for r in rows if r["requested"] == "1"]
    assert requested == [10.0, 50.0, 100.0, 200.0, 362.0, 500.0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["inputs"]["material"]["youngs_modulus_Pa"] == 480.0
    assert set(summary["wall_time_s"]) >= {"mesh_s", "jit_s", "solve_s"}
    assert {"dolfinx", "petsc", "gmsh"} <= set(summary["versions"])
    assert (out / "fields.xdmf").stat().st_size > 1000 and (out / "fields.h5").stat().st_size > 10_000


def test_length_grows_with_pressure_and_L_is_zero_at_tare(example_run):
    _, result = example_run
    lengths = [s.length for s in result.requested]
    assert lengths[0] == 0.0
    assert np.all(np.diff(lengths) > 0)
    # the half-space estimate (S2) is the right order of magnitude, not the answer
    scene = result.scene
    theret = 3 * 2.1 * 500 / (2 * np.pi * scene.material.youngs_modulus_Pa)
    assert 0.5 * theret < lengths[-1] < 2.0 * theret


def test_penetration_is_a_few_nanometres_at_every_converged_state(example_run):
    """The penalty's penetration t h / (penalty_factor G): under 2.5e-3 Rp (6 nm) on the default
    mesh up to dp/E ~ 1 (it falls with the mesh: test_verification)."""
    _, result = example_run
    assert max(s.penetration for s in result.states) < 2.5e-3


def test_newton_converges_quadratically_at_the_end(example_run):
    _, result = example_run
    loading = result.states[1:]
    settings = result.scene.solver.newton
    assert max(r.iterations for s in loading for r in s.newton) < settings.max_iterations
    checked = 0
    for state in loading:
        final = state.newton[-1].residual_norms
        # Near the solution r_{k+1} <= C r_k^2. C ~ 1e4 here because the contact penalty is stiff
        # (eps ~ 3e3 G/Rp against a rounding of 0.2 Rp); a linear rate would give C > 1e6 over the
        # pairs checked (r_k < 1e-5, r_{k+1} above round-off).
        for r0, r1 in zip(final[:-1], final[1:]):
            if r0 < 1e-5 and r1 > 1e-11:
                assert r1 <= 1e5 * r0**2, (state.step, final)
                checked += 1
    assert checked >= 3  # of the 7 loading solves, enough reach the asymptotic range to make it meaningful

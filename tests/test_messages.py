"""Messages say what happened, at the right level: a sweep file given to check, a fit that is
not a free minimum, one unit per line, and warnings counted and repeated at the end."""

from __future__ import annotations

import json
import re
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import EXAMPLES, QUICK, scene_dict, write_scene

from aspiration.cli import EXIT_BAD_INPUT, EXIT_OK, main
from aspiration.model.config import load_scene, parse_scene
from aspiration.solver.driver import AspirationRun
from aspiration.studies import fit


def test_check_on_a_sweep_file_says_it_is_one(capsys):
    assert main(["check", str(EXAMPLES / "sweep.yaml")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "this is a sweep file" in err[0] and "aspirate sweep" in err[0], err


def test_sweep_on_a_scene_file_says_it_is_one(capsys):
    assert main(["sweep", "--check", str(EXAMPLES / "elastic.yaml")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "this is a scene file" in err[0] and "aspirate run" in err[0], err


def _fit_result(E: float, converged: bool = True, lowest_E: float | None = None) -> fit.FitResult:
    scene = load_scene(EXAMPLES / "fit-elastic.yaml")
    outcome = fit.Pass(
        {"youngs_modulus_Pa": E},
        {"youngs_modulus_Pa": 3.0},
        np.zeros(3),
        np.ones((3, 1)),
        5,
        converged,
        "`xtol` termination condition is satisfied." if converged else "too many evaluations",
    )
    model = SimpleNamespace(lowest_E=lowest_E, s_range=(2e-3, 1.42)) if lowest_E else SimpleNamespace()
    return fit.FitResult(scene, None, outcome, model, {}, 1, 2, 1.0, 1.0, 1.0)


def test_a_fit_at_the_end_of_the_models_range_is_not_called_converged():
    """The continuation over dp/E reaches E >= 254.9 Pa only: E found there is that limit, not a fit."""
    limited = _fit_result(254.9, lowest_E=254.9)
    assert limited.status == "limited"
    assert "lowest E the continuation over dp/E covers" in limited.limit and "1.42" in limited.limit
    inside = _fit_result(517.9, lowest_E=254.9)  # the range was cut, but the minimum lies inside it
    assert inside.status == "converged" and inside.limit is None
    at_bound = _fit_result(5000.0)
    assert at_bound.status == "limited" and "widen fit.parameters.youngs_modulus_Pa.bounds" in at_bound.limit
    stopped = _fit_result(400.0, converged=False)
    assert stopped.status == "not converged" and "too many evaluations" in stopped.limit


UNITS = {"um": re.compile(r"\d\s*(um|µm)\b"), "Rp": re.compile(r"\d\s*Rp\b")}


def _mixed_units(text: str) -> list[str]:
    return [line for line in text.splitlines() if all(unit.search(line) for unit in UNITS.values())]


def test_mixed_unit_detector_sees_the_old_fit_line():
    assert _mixed_units("  youngs_modulus_Pa = 517.9: rms 0.0086 Rp\nscatter 0.0231 um") == []
    assert _mixed_units("rms 0.0086 Rp, scatter 0.0231 um") != []


def test_elastic_fit_messages_use_one_unit_and_name_the_models_range(tmp_path, capfd):
    assert main(["fit", str(EXAMPLES / "fit-elastic.yaml"), "--out", str(tmp_path / "fit")]) == EXIT_OK
    captured = capfd.readouterr()
    assert not _mixed_units(captured.err + captured.out)
    assert not re.search(r"rms [\d.e+-]+ Rp", captured.err)  # residuals in um, as the summary line
    assert re.search(r"rms [\d.e+-]+ um", captured.err)
    assert "converged" in captured.out.splitlines()[-1]
    assert "solve stopped early" not in captured.err  # the continuation's end is said once, with its range
    result = json.loads((tmp_path / "fit" / "fit.json").read_text())
    assert result["status"] == "converged" and isinstance(result["warnings"], list)
    if result["warnings"]:
        assert "during the fit (counted in its summary)" in captured.err


@pytest.fixture
def tight_penetration(tmp_path):
    """A coarse scene whose penetration tolerance no state meets: the solver warns."""
    return write_scene(tmp_path / "scene.yaml", **QUICK, solver={"contact": {"max_penetration_over_Rp": 1e-5}})


def test_warnings_are_counted_in_the_summary_and_repeated_at_the_end(tmp_path, tight_penetration, capfd):
    assert main(["run", str(tight_penetration), "--out", str(tmp_path / "loud")]) == EXIT_OK
    err = capfd.readouterr().err.splitlines()
    summary = json.loads((tmp_path / "loud" / "summary.json").read_text())
    assert summary["states_over_penetration_tolerance"] >= 1
    [warning] = [w for w in summary["warnings"] if "exceeds solver.contact.max_penetration_over_Rp" in w["message"]]
    last_progress = max(i for i, line in enumerate(err) if "ETA" in line)
    repeat = err.index("1 warning during the run (counted in its summary):")
    assert repeat > last_progress and err[repeat + 1].strip() == warning["message"]
    # -q: nothing on the console, the same count in the summary
    assert main(["-q", "run", str(tight_penetration), "--out", str(tmp_path / "quiet")]) == EXIT_OK
    assert capfd.readouterr().err == ""
    quiet = json.loads((tmp_path / "quiet" / "summary.json").read_text())
    assert quiet["warnings"] == summary["warnings"]


@pytest.mark.parametrize(
    ("nu", "volumetric", "says_crushed"),
    [
        (0.3, "quadratic", True),
        (0.45, "quadratic", True),
        (0.3, "log", False),
        (0.49, "quadratic", False),
        (0.5, "quadratic", False),
    ],
)
def test_a_stop_blames_the_volumetric_energy_only_where_it_is_soft(nu, volumetric, says_crushed):
    """J <= 0 at a node: under (S4) with kappa of a few E the lip can crush the cell; a nearly
    incompressible cell (nu > 0.45) keeps J near 1 at the Gauss points, and there it is the mesh
    (docs/robustness.md)."""
    material = {"model": "elastic", "youngs_modulus_Pa": 260.0, "poissons_ratio": nu, "volumetric": volumetric}
    scene = parse_scene(scene_dict(material=material))
    run = SimpleNamespace(states=[SimpleNamespace(min_volume_ratio=-0.3)], scene=scene)
    assert ("(S4)'s quadratic volumetric energy" in AspirationRun.crush_clause(run)) == says_crushed


def test_contact_from_beyond_the_mouth_band_is_warned_once(tmp_path):
    """A band too narrow for the aspiration: the coarse mesh beyond it reaches the lip. The run
    says so once, and is repeated on a band that holds the contact (tests/test_mesh_check.py),
    which does not warn."""
    scene = write_scene(tmp_path / "scene.yaml", **QUICK, mesh__mouth_band_over_Rp=0.3)
    assert main(["-q", "run", str(scene), "--out", str(tmp_path / "out")]) == EXIT_OK
    first = json.loads((tmp_path / "out" / "attempts" / "mouth-0.1Rp" / "summary.json").read_text())
    [warning] = [w for w in first["warnings"] if "fine mouth band" in w["message"]]
    assert "mesh.mouth_band_over_Rp = 0.3" in warning["message"] and warning["count"] == 1
    assert "aspirate run repeats the run on a wider one" in warning["message"]
    final = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert not [w for w in final["warnings"] if "fine mouth band" in w["message"]]

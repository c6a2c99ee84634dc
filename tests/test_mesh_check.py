"""A stopped run is repeated on finer meshes (aspiration.mesh_check): the stop is the mesh's if a
finer mesh completes or moves it, the model's if it stays put under two refinements."""

from __future__ import annotations

import json

import pytest
from conftest import QUICK, scene_dict

import aspiration.run
from aspiration.api import Simulation, Solution
from aspiration.mesh_check import Attempt, MeshCheck, converges, refined, verdict
from aspiration.model.config import parse_scene
from aspiration.run import run_scene


def test_each_level_divides_every_size_by_sqrt_2_and_two_levels_halve_them():
    scene = parse_scene(scene_dict(mesh={"mouth_size_over_Rp": 0.07, "surface_size_over_Rp": 0.035}))
    assert refined(scene, 0) is scene
    once, twice = refined(scene, 1).mesh, refined(scene, 2).mesh
    assert once.mouth_size_over_Rp == pytest.approx(0.07 / 2**0.5, rel=1e-12)
    assert (twice.mouth_size_over_Rp, twice.surface_size_over_Rp) == (0.035, 0.0175)
    assert twice.bulk_size_over_Rp == scene.mesh.bulk_size_over_Rp / 2
    assert twice.tongue_size_over_Rp is None  # twice the mouth size, as on the coarse mesh
    assert (twice.mouth_band_over_Rp, twice.element) == (scene.mesh.mouth_band_over_Rp, scene.mesh.element)


@pytest.mark.parametrize(
    "reached, model_s",
    [
        ((278.2, 276.7, 274.7), True),  # E 260 Pa, nu 0.3, Dc/Dp 2: the lip crushes the cell, (S4)
        ((70.95, 70.58, 70.32), True),  # Dc/Dp 1.3: the limit point, differences shrinking
        ((642.7, 647.8, 655.8), False),  # E 260 Pa, nu 0.3, Dc/Dp 3: the stop climbs with the mesh
        ((617.6, 601.1, 596.0), True),  # E 260 Pa, nu 0.5, Dc/Dp 2, band 2.5 Rp: 2.7%, then 0.9%
        ((536.2, 506.1, 524.8), False),  # 5.9% and 3.6%: not halving
        ((600.0, 590.0, 584.0), False),  # 1.7% and 1.0%: the last above 1%
        ((600.0, 590.5, 585.0), False),  # 1.6% and 0.94%: the last within 1%, but not halving
        ((481.9, 545.1, 540.8), False),  # 11.7% and then 0.8%: the first not yet in the asymptotic range
        ((513.6, 511.0, 509.5), True),  # E 480 Pa, nu 0.3, Dc/Dp 2: (S4) again
        ((685.6, 685.3, 677.1), False),  # E 480 Pa, nu 0.4, Dc/Dp 2: 0.04% and then 1.2%
        ((300.0, 290.0, 299.0), False),  # 3% apart and not shrinking
        ((626.3, 605.7, 596.4, 595.6), True),  # nu 0.5 with the volume least squares, band 2.5 Rp
        ((610.0, 608.7, 598.0, 596.0), False),  # the same on 3 Rp: 0.2%, 1.8%, 0.34%, not shrinking
        ((498.6, 513.6, 527.8, 527.9), False),  # quads with it: elements inside out; the finest three pass
        ((278.2, 276.7), False),  # one refinement cannot tell
        ((0.0, 0.0, 0.0), False),  # the seating failed on every level: no state to compare
    ],
)
def test_a_stop_is_the_models_only_if_it_stays_put_under_two_refinements(reached, model_s):
    assert converges(list(reached)) is model_s


def _attempts(*reached, last="failed", reach=0.5):
    return [
        Attempt(k, 0.07 * 0.5 ** (k / 2), 1.0, last if k == len(reached) - 1 else "failed", p, 1.0, reach)
        for k, p in enumerate(reached)
    ]


def test_a_widened_band_reaches_past_the_contact_and_the_contact_surface_past_the_band():
    scene = parse_scene(scene_dict())
    wide = refined(scene, 0, 2.5).mesh
    assert (wide.mouth_band_over_Rp, wide.contact_margin_over_Rp) == (2.5, 3.5)
    assert wide.mouth_size_over_Rp == scene.mesh.mouth_size_over_Rp
    assert refined(scene, 0, 0.5) is scene  # never narrower than the scene's own band


def test_a_stop_with_contact_from_beyond_the_band_is_repeated_on_the_same_sizes_with_a_wider_band():
    """E 260 Pa, nu 0.5, Dc/Dp 2 on the default mesh: contact from 1.24 Rp of a 1 Rp band."""
    scene = parse_scene(scene_dict())
    check = MeshCheck(levels=2)
    assert check.record(Attempt(0, 0.07, 1.0, "failed", 481.9, 2.71, 1.24)) == ""
    wider = check.next_scene(scene).mesh
    assert (check.level, wider.mouth_size_over_Rp, wider.mouth_band_over_Rp) == (0, scene.mesh.mouth_size_over_Rp, 2.5)
    assert check.record(Attempt(0, 0.07, 2.5, "failed", 605.0, 4.9, 1.9)) == ""  # inside: now refine
    finer = check.next_scene(scene).mesh
    assert (check.level, finer.mouth_band_over_Rp) == (1, 2.5)
    assert finer.mouth_size_over_Rp == pytest.approx(scene.mesh.mouth_size_over_Rp / 2**0.5)
    assert check.record(Attempt(1, 0.0495, 2.5, "failed", 600.6, 6.1, 2.0)) == ""
    check.next_scene(scene)
    said = check.record(Attempt(2, 0.035, 2.5, "failed", 596.0, 5.7, 1.9))
    assert check.done and "so it is the model's" in said  # 605, 600.6, 596: the 482 is not compared
    assert "481.9 Pa at mouth 0.07 Rp, 605.0 Pa at mouth 0.07 Rp (band 2.5 Rp)" in said


def test_a_completed_run_whose_contact_reached_the_end_of_its_band_is_repeated_on_a_wider_band():
    """E 260 Pa, nu 0.45, Dc/Dp 3 completes on the 1 Rp band with contact from 1.15 Rp: its L
    carries the coarse mesh's error, so the wider band's run is the result."""
    scene = parse_scene(scene_dict())
    check = MeshCheck(levels=2)
    assert check.record(Attempt(0, 0.07, 1.0, "completed", 700.0, 3.318, 1.15)) == "" and not check.done
    wider = check.next_scene(scene).mesh
    assert (check.level, wider.mouth_size_over_Rp, wider.mouth_band_over_Rp) == (0, scene.mesh.mouth_size_over_Rp, 2.5)
    said = check.record(Attempt(0, 0.07, 2.5, "completed", 700.0, 3.302, 1.13))
    assert check.done and said.startswith("repeated on a wider mouth band: on the 1 Rp band")
    assert "from 1.15 Rp beyond the touch point" in said and "700.0 Pa at mouth 0.07 Rp (band 2.5 Rp)" in said
    assert "3.3180 on the first mesh, 3.3020 on the last" in said and "still" not in said


def test_a_completed_run_whose_wider_band_stops_is_refined_on_that_band_and_says_so():
    """Complete on the 1 Rp band past its end, stopped on 2.5 Rp at the same sizes, complete on
    2.5 Rp refined once."""
    scene = parse_scene(scene_dict())
    check = MeshCheck(levels=2)
    check.record(Attempt(0, 0.07, 1.0, "completed", 1296.0, 2.6104, 1.01))
    check.next_scene(scene)
    assert check.record(Attempt(0, 0.07, 2.5, "failed", 1280.4, 2.5415, 0.99)) == ""
    assert check.next_scene(scene).mesh.mouth_band_over_Rp == 2.5 and check.level == 1
    said = check.record(Attempt(1, 0.0495, 2.5, "completed", 1296.0, 2.6274, 1.03))
    assert check.done and "1280.4 Pa at mouth 0.07 Rp (band 2.5 Rp), 1296.0 Pa at mouth 0.0495 Rp" in said
    assert "2.6104 on the first mesh, 2.6274 on the last" in said


def test_a_completed_run_inside_its_band_is_not_repeated():
    check = MeshCheck(levels=2)
    assert check.record(Attempt(0, 0.07, 1.0, "completed", 500.0, 1.46, 0.71)) == ""
    assert check.done and check.attempts == []


def test_a_completed_run_on_the_widest_band_the_cell_allows_is_kept_with_its_warning():
    check = MeshCheck(levels=2, largest_band=1.0)
    assert check.record(Attempt(0, 0.07, 1.0, "completed", 700.0, 3.3, 0.9)) == "" and check.done


def test_contact_that_outgrows_every_widened_band_is_not_shown_to_be_the_models():
    check = MeshCheck(levels=2)
    said = ""
    for band in (1.0, 2.5, 4.0):
        assert not check.done
        said = check.record(Attempt(0, 0.07, band, "failed", 500.0, 3.0, band))
    assert check.done and "not shown to be the model's" in said and "widened to 4 Rp" in said


def test_the_verdict_names_every_level_and_whose_stop_it_is():
    assert "so it is the model's" in verdict(_attempts(278.2, 276.7, 274.7))
    moved = verdict(_attempts(642.7, 647.8, 655.8))
    assert (
        "moves with the mesh" in moved
        and "642.7 Pa at mouth 0.07 Rp" in moved
        and "655.8 Pa at mouth 0.035 Rp" in moved
    )
    assert "the mesh's stop" in verdict(_attempts(642.7, 700.0, last="completed"))
    assert "two refinements are needed" in verdict(_attempts(278.2, 276.7))
    assert "the same on every mesh tried (no state at mouth 0.07 Rp" in verdict(_attempts(0.0, 0.0, 0.0))


def test_a_stop_on_the_coarse_mesh_that_a_finer_one_completes_gives_the_finer_run(tmp_path, monkeypatch):
    """The coarse run is made to stop after its first state; the refined one is a real run."""
    solve = Simulation.solve

    def coarse_stops(self, observer=None):
        if self.scene.mesh.mouth_size_over_Rp < 0.09:
            return solve(self, observer)
        return Solution(self.scene, self.problem, [], status="failed", message="continuation stopped at dp = 40 Pa")

    monkeypatch.setattr(aspiration.run.Simulation, "solve", coarse_stops)
    scene = parse_scene(scene_dict(**QUICK, solver__refine_on_stop=2))
    result = run_scene(scene, tmp_path)
    assert result.status == "completed", result.message
    assert result.scene.mesh.mouth_size_over_Rp == pytest.approx(0.1 / 2**0.5)
    assert "the mesh's stop" in result.message
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [a["status"] for a in summary["mesh_check"]] == ["failed", "completed"]
    assert summary["status"] == "completed" and summary["inputs"]["mesh"]["mouth_size_over_Rp"] < 0.09
    kept = tmp_path / "attempts" / "mouth-0.1Rp"
    assert json.loads((kept / "summary.json").read_text())["status"] == "failed"
    assert (tmp_path / "pipette.csv").exists()


def test_a_run_that_stops_on_every_level_keeps_each_attempt_and_says_what_refining_showed(tmp_path):
    scene = parse_scene(scene_dict(**QUICK, solver={"refine_on_stop": 1, "newton": {"max_iterations": 1}}))
    result = run_scene(scene, tmp_path)
    assert result.status == "failed" and "seating" in result.message
    assert "the same on every mesh tried" in result.message and "\n" not in result.message
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [a["mouth_size_over_Rp"] for a in summary["mesh_check"]] == pytest.approx([0.1, 0.1 / 2**0.5])
    assert (tmp_path / "attempts" / "mouth-0.1Rp" / "summary.json").exists()


def test_a_run_whose_contact_reaches_the_end_of_a_narrow_band_is_repeated_and_keeps_the_first(tmp_path):
    """At 60 Pa the material on the glass comes from 0.13 Rp beyond the touch point: past a
    0.3 Rp band's last 0.25 Rp. The repeat's band reaches 1 Rp past it (1.5 Rp)."""
    scene = parse_scene(scene_dict(**QUICK, mesh__mouth_band_over_Rp=0.3))
    result = run_scene(scene, tmp_path)
    assert result.status == "completed" and result.scene.mesh.mouth_band_over_Rp == 1.5
    assert result.message.startswith("repeated on a wider mouth band: on the 0.3 Rp band")
    assert "(band 1.5 Rp), completed;" in result.message
    first, last = result.mesh_check
    assert first.outgrew_band and not last.outgrew_band
    assert last.length_over_Rp == pytest.approx(first.length_over_Rp, rel=2e-3)  # the same sizes
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["inputs"]["mesh"]["mouth_band_over_Rp"] == 1.5
    kept = json.loads((tmp_path / "attempts" / "mouth-0.1Rp" / "summary.json").read_text())
    assert kept["status"] == "completed" and kept["inputs"]["mesh"]["mouth_band_over_Rp"] == 0.3


def test_a_run_capped_by_max_states_is_not_repeated(tmp_path):
    scene = parse_scene(
        scene_dict(**{**QUICK, "loading__pressures_Pa": [60.0, 1440.0]}, solver__stepping__max_states=10)
    )
    result = run_scene(scene, tmp_path)
    assert result.status == "failed" and "max_states" in result.message
    assert not result.mesh_check and not (tmp_path / "attempts").exists()


def test_a_band_is_never_widened_past_the_cells_surface_and_a_seating_failure_is_not_a_moved_stop():
    check = MeshCheck(levels=2, largest_band=3.0)
    check.record(Attempt(0, 0.07, 1.0, "failed", 500.0, 3.0, 2.9))
    assert check.next_scene(parse_scene(scene_dict())).mesh.mouth_band_over_Rp == 3.0  # not 4
    said = check.record(Attempt(0, 0.07, 3.0, "failed", 520.0, 4.0, 2.9))
    assert check.done and "widened to 3 Rp" in said and "not shown to be the model's" in said
    assert not Attempt(0, 0.07, 0.2, "failed", 0.0, 0.0, 0.0).outgrew_band  # no state: nothing on the glass
    seating = verdict([*_attempts(500.0, 498.0), Attempt(2, 0.035, 1.0, "failed", 0.0, 0.0, 0.0)])
    assert "the seating failed on a finer mesh" in seating


@pytest.mark.parametrize(
    ("nu", "least_squares", "remedied"), [(0.5, 0.0, True), (0.499, 0.0, True), (0.49, 0.0, False), (0.5, 10.0, False)]
)
def test_a_stop_that_moves_with_the_mesh_names_the_volume_least_squares_for_an_incompressible_cell(
    nu, least_squares, remedied
):
    """Only where the P2/P1 pair gives way (nu >= 0.499) and the term is off; only on that verdict."""
    material = {"model": "elastic", "youngs_modulus_Pa": 260.0, "poissons_ratio": nu}
    scene = parse_scene(scene_dict(material=material, mesh__volume_least_squares_over_G=least_squares))
    check = MeshCheck.of(scene)
    moved = verdict(_attempts(642.7, 647.8, 655.8), check.remedy)
    assert moved.startswith("the stop moves with the mesh") and ("volume_least_squares_over_G: 10" in moved) == remedied
    assert "volume_least_squares" not in verdict(_attempts(278.2, 276.7, 274.7), check.remedy)  # converged

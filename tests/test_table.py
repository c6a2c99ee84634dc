"""`aspirate table`: the fit, bad flags, and the table itself on a small coarse grid:
at nu = 0.5 the slope approaches the half-space slope (S2) as Dc/Dp grows, and it falls
monotonically with nu and with Dc/Dp."""

from __future__ import annotations

import argparse
import copy
import csv

import numpy as np
import pytest

from aspiration.cli import EXIT_BAD_INPUT, EXIT_OK
from aspiration.cli.table import add_arguments, main
from aspiration.model.config import parse_scene
from aspiration.run import run_scene
from aspiration.studies.table import (
    DEFAULT_BASE,
    TABLE_CSV,
    TABLE_PNG,
    THERET_SLOPE,
    corrected_modulus,
    fit_slope,
    table_rows,
)

COARSE = ["--set", "mesh.mouth_size_over_Rp=0.1", "--set", "mesh.bulk_size_over_Rp=0.8"]


def parse_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(list(argv))


def test_theret_slope_is_that_of_s2():
    assert THERET_SLOPE == pytest.approx(3 * 2.1 / (2 * np.pi))
    assert THERET_SLOPE == pytest.approx(1.0027, abs=1e-4)


def test_fit_gives_the_line_and_the_curvature_of_a_parabola():
    loads = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    fit = fit_slope(loads, 0.02 + 1.2 * loads - 0.3 * loads**2)
    assert fit["curvature"] == pytest.approx(-0.3, rel=1e-10)
    # for loads symmetric about 0.3 the line's slope is the parabola's tangent there
    assert fit["slope"] == pytest.approx(1.2 - 2 * 0.3 * 0.3, rel=1e-10)
    assert fit["fit_centre_over_E"] == pytest.approx(0.3)
    assert fit["points"] == 5 and fit["max_load_over_E"] == 0.5


def test_a_scene_that_stopped_early_gets_no_fit():
    """Its loads would span a narrower window, whose slope is not comparable."""

    def row(status, lengths):
        values = {f"length_over_Rp_at_{p}Pa": v for p, v in zip((48, 96, 144, 192), lengths)}
        return {
            "scene_id": status,
            "material.poissons_ratio": "0.5",
            "cell.diameter_um": "10.0",
            "status": status,
            **values,
        }

    rows = [row("completed", ["0.1", "0.2", "0.3", "0.4"]), row("failed", ["0.1", "0.2", "0.3", ""])]
    done, stopped = table_rows(rows, DEFAULT_BASE)
    assert done["slope"] == pytest.approx(1.0) and done["dc_over_dp"] == 2.0 and done["points"] == 4
    assert "slope" not in stopped and stopped["points"] == 3 and stopped["max_load_over_E"] == pytest.approx(0.3)


@pytest.mark.parametrize(
    "flags, expected",
    [
        (["--loads", "0.1", "0.2"], "give at least 3 loads"),
        (["--loads", "0.3", "0.2", "0.1"], "must be positive and increasing"),
        (["--set", "mesh.refinement"], "write KEY=VALUE"),
        # 0.01 E = 4.8 Pa is below the 10 Pa tare in every scene: one line for all of them
        (
            ["--loads", "0.01", "0.2", "0.3"],
            "(4 scenes): loading.pressures_Pa[0] = 4.8 is below loading.tare_pressure_Pa = 10",
        ),
    ],
)
def test_bad_table_flags_give_one_line(flags, expected, tmp_path, capsys):
    args = parse_args("--nu", "0.4", "0.5", "--dc-over-dp", "2", "4", *flags, "--out", str(tmp_path / "t"))
    assert main(args) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and expected in lines[0], lines
    assert not (tmp_path / "t").exists()


def test_table_tends_to_theret_and_falls_with_nu_and_cell_size(tmp_path):
    """Loads 0.1-0.3 E, the window of the core verification: there the slope is close to the
    small-strain (S2) at large cells (docs/sweeps.md explains why 0.1-0.5 lands lower)."""
    out = tmp_path / "table"
    args = parse_args(
        "--nu", "0.4", "0.5", "--dc-over-dp", "2", "4", "8", "--loads", "0.1", "0.2", "0.3", *COARSE, "--out", str(out)
    )
    assert main(args) == EXIT_OK
    rows = list(csv.DictReader((out / TABLE_CSV).open()))
    assert len(rows) == 6 and all(r["status"] == "completed" and r["points"] == "3" for r in rows)
    slope = {(float(r["poissons_ratio"]), float(r["dc_over_dp"])): float(r["slope"]) for r in rows}
    for ratio in (2.0, 4.0, 8.0):
        assert slope[0.4, ratio] > slope[0.5, ratio]  # compressibility makes the cell softer to aspirate
    for nu in (0.4, 0.5):
        assert slope[nu, 2.0] > slope[nu, 4.0] > slope[nu, 8.0]  # a small cell gives way more
    gaps = [abs(slope[0.5, ratio] / THERET_SLOPE - 1) for ratio in (2.0, 4.0, 8.0)]
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 0.03
    assert (out / TABLE_PNG).read_bytes().startswith(b"\x89PNG")
    # the table's numbers are the fit of the lengths in sweep.csv
    sweep = {r["scene_id"]: r for r in csv.DictReader((out / "sweep.csv").open())}
    row = next(r for r in rows if float(r["poissons_ratio"]) == 0.5 and float(r["dc_over_dp"]) == 8.0)
    lengths = [float(sweep[row["scene_id"]][f"length_over_Rp_at_{p}Pa"]) for p in ("48", "96", "144")]
    assert float(row["slope"]) == pytest.approx(np.polyfit([0.1, 0.2, 0.3], lengths, 1)[0], rel=1e-12)


def test_a_lab_slope_corrected_with_the_table_gives_back_E(tmp_path):
    """The recipe of docs/sweeps.md on a 'measurement' made by the model itself: the reference
    cell (Dc/Dp = 2.74, nu = 0.4, E = 480 Pa) at 100-300 Pa, a window other than the table's.
    (S2) is 28% low; the table's slope, alone and with its curvature, gives E within 1.5% (on
    these coarse meshes the curvature's correction, about 1%, is the size of the mesh error)."""
    out = tmp_path / "table"
    assert main(parse_args("--nu", "0.4", "--dc-over-dp", "2.74", *COARSE, "--out", str(out))) == EXIT_OK
    row = next(csv.DictReader((out / TABLE_CSV).open()))
    c, b, centre = float(row["slope"]), float(row["curvature"]), float(row["fit_centre_over_E"])

    lab = copy.deepcopy(DEFAULT_BASE)
    pressures = [100.0, 150.0, 200.0, 250.0, 300.0]
    lab["loading"]["pressures_Pa"] = pressures
    lab["mesh"] = {"mouth_size_over_Rp": 0.1, "bulk_size_over_Rp": 0.8}
    lab["output"] = {"fields": False}
    result = run_scene(parse_scene(lab), tmp_path / "lab")
    rp_um, E = 2.5, 480.0
    slope_um_per_Pa = np.polyfit(pressures, [s.length * rp_um for s in result.requested[1:]], 1)[0]

    half_space = THERET_SLOPE * rp_um / slope_um_per_Pa
    slope_only = c * rp_um / slope_um_per_Pa
    corrected = corrected_modulus(slope_um_per_Pa, np.mean(pressures), rp_um, c, b, centre)
    assert half_space < 0.8 * E
    assert abs(corrected / E - 1) < 0.015 and abs(slope_only / E - 1) < 0.015

"""Safe outputs: no silent overwrite, and an interrupted run keeps what it finished."""

from __future__ import annotations

import csv
import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, scene_dict

from aspiration.cli import EXIT_BAD_INPUT, EXIT_INTERRUPTED, main
from aspiration.io.outline import pipette_outline
from aspiration.model.config import parse_scene
from aspiration.model.wall import pipette_wall
from aspiration.post.plots import _pipette_wall_um

COARSE = {
    "mesh__mouth_size_over_Rp": 0.1,
    "mesh__bulk_size_over_Rp": 0.8,
    "output__fields": False,
    "loading__pressures_Pa": [60.0],
}


def test_existing_results_are_not_overwritten_without_force(tmp_path, capsys):
    config = tmp_path / "scene.yaml"
    config.write_text(yaml.safe_dump(scene_dict(**COARSE)))
    out = tmp_path / "out"
    assert main(["-q", "run", str(config), "--out", str(out)]) == 0
    first = (out / "summary.json").read_text()
    assert main(["-q", "run", str(config), "--out", str(out)]) == EXIT_BAD_INPUT
    assert "already holds results" in capsys.readouterr().err
    assert (out / "summary.json").read_text() == first
    assert main(["-q", "run", str(config), "--out", str(out), "--force"]) == 0


def test_sigterm_stops_the_run_and_keeps_the_finished_states(tmp_path):
    out = tmp_path / "creep"
    proc = subprocess.Popen(
        [sys.executable, "-m", "aspiration", "-q", "run", str(EXAMPLES / "creep.yaml"), "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
    )
    csv_path = out / "aspiration.csv"
    deadline = time.time() + 120
    while time.time() < deadline and (not csv_path.exists() or len(csv_path.read_text().splitlines()) < 6):
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == EXIT_INTERRUPTED
    assert "interrupted" in err
    rows = list(csv.DictReader(csv_path.open()))
    assert len(rows) >= 5 and float(rows[-1]["time_s"]) < 301.0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["converged_states"] == len(rows)
    assert summary["field_times"][-1] == pytest.approx(float(rows[-1]["time_s"]))  # the last state, for ParaView


def test_a_killed_run_still_opens_in_paraview_with_every_state_it_wrote(tmp_path):
    import pyvista

    out = tmp_path / "creep"
    proc = subprocess.Popen(
        [sys.executable, "-m", "aspiration", "-q", "run", str(EXAMPLES / "creep.yaml"), "--out", str(out)],
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 120
    while time.time() < deadline and len(list(out.glob("fields*.pvtu"))) < 3:
        time.sleep(0.2)
    proc.kill()  # SIGKILL: nothing is closed
    proc.wait(timeout=60)
    assert not (out / "summary.json").exists()
    reader = pyvista.PVDReader(str(out / "fields.pvd"))
    written = sorted(out.glob("fields*.pvtu"))
    assert len(reader.time_values) >= max(2, len(written) - 1)  # the kill may land between a state's files
    for t in reader.time_values:
        reader.set_active_time_value(t)
        assert "displacement_um" in reader.read()[0].point_data


def test_progress_line_per_state_and_quiet_under_q(tmp_path, capfd):
    """The progress line names the pressure reached, L, Newton iterations, steps and an ETA;
    -q silences it (errors only)."""
    config = tmp_path / "scene.yaml"
    config.write_text(yaml.safe_dump(scene_dict(**{**COARSE, "loading__pressures_Pa": [30.0, 60.0]})))
    assert main(["run", str(config), "--out", str(tmp_path / "loud")]) == 0
    lines = [line for line in capfd.readouterr().err.splitlines() if "ETA" in line]
    assert len(lines) >= 3  # the tare and at least the two requested pressures
    assert all("dp =" in line and "L/Rp =" in line and "Newton" in line and "step" in line for line in lines)
    assert main(["-q", "run", str(config), "--out", str(tmp_path / "quiet")]) == 0
    captured = capfd.readouterr()
    assert captured.err.strip() == "" and "ETA" not in captured.out


def test_outline_draws_the_roundings_as_the_contact_sees_them():
    """pipette.csv/vtk and the plots' wall follow the wall's roundings (meshes.pipette, the
    profile forms.contact's gap describes): every point on a rounding is on its superellipse,
    and the roundings meet the bore, the end face and the outside exactly."""
    scene = parse_scene(scene_dict(pipette__outer_corner_radius_um=0.4))
    rp, ro = 2.5, 3.75
    points = np.array(pipette_outline(scene.pipette))
    wall = pipette_wall(scene.pipette)
    for edge in (wall.mouth, wall.outer):
        (cr, cz), s, n = edge.centre, edge.size, edge.exponent
        beside = edge.toward_r * (points[:, 0] / rp - cr) >= -1e-12  # between its two faces
        near = points[beside & (np.abs(points[:, 0] / rp - cr) <= s) & (points[:, 1] / rp <= cz + 1e-12)]
        assert len(near) > 8
        p, q = np.abs(near[:, 0] / rp - cr), np.abs(near[:, 1] / rp - cz)
        assert (p**n + q**n) ** (1 / n) == pytest.approx(s, rel=1e-9)
    assert points[:, 0].min() == rp and points[:, 0].max() == ro and points[:, 1].min() == 0.0
    summary = {"inputs": scene.model_dump(mode="json"), "scales": {"Rp_um": rp}}
    drawn = _pipette_wall_um(summary)
    assert np.allclose(drawn[1:-1], points[1:-1]) and math.isclose(drawn[-1, 0], ro)

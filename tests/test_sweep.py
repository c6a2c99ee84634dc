"""`aspirate sweep`: validation of every scene first, serial = 2 ranks, resume after a kill.

The solving tests shell out to `python -m aspiration sweep` (the aspirate CLI) (serially and under `mpirun -n 2`)
on a coarse mesh, about 1 s a scene."""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import EXAMPLES, ROOT, mpirun_or_skip

from aspiration.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK
from aspiration.cli.sweep import add_arguments, main
from aspiration.model.config import ConfigError, load_scene
from aspiration.studies.sweep import (
    SWEEP_CSV,
    prepare_output,
    requested_labels,
    scene_id,
)

COARSE = {"mesh.mouth_size_over_Rp": 0.1, "mesh.bulk_size_over_Rp": 0.8, "loading.pressures_Pa": [60.0, 120.0]}
GRID = {"material.poissons_ratio": [0.3, 0.5], "cell.diameter_um": [12.0, 16.0]}
RESULTS = (
    "length_over_Rp_at_60Pa",
    "length_um_at_60Pa",
    "length_over_Rp_at_120Pa",
    "length_um_at_120Pa",
    "final_pressure_Pa",
    "final_length_over_Rp",
    "final_length_um",
    "converged_states",
)


def write_sweep(folder: Path, **changes) -> Path:
    """A sweep of the elastic example (copied beside it: base paths are relative to the file)."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(EXAMPLES / "elastic.yaml", folder / "scene.yaml")
    data = {"base": "scene.yaml", "common": dict(COARSE), "grid": GRID, "output": {"directory": "unused"}}
    data.update(changes)
    path = folder / "sweep.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def parse_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(list(argv))


def rows_of(out: Path) -> list[dict]:
    with open(out / SWEEP_CSV, newline="") as f:
        return list(csv.DictReader(f))


# -- validation ---------------------------------------------------------------------------------

BAD_SWEEPS = {
    "typo": ({"gird": GRID, "grid": None}, "gird: unknown key (did you mean 'grid'?)"),
    "grid_and_scenes": ({"scenes": [{}]}, "give exactly one of grid"),
    "grid_not_a_list": (
        {"grid": {"material.poissons_ratio": 0.3}},
        "grid.material.poissons_ratio = 0.3: must be a list of values",
    ),
    "bad_scene": (
        {"grid": {"material.poissons_ratio": [0.4, 0.7]}},
        "scene 2 (material.poissons_ratio=0.7): material.poissons_ratio = 0.7: must be <= 0.5",
    ),
    "scene_key_typo": (
        {"grid": None, "scenes": [{"mesh.elemnt": "triangle"}]},
        "mesh.elemnt: unknown key (did you mean 'element'?)",
    ),
    "value_as_section": (
        {"grid": None, "scenes": [{"cell.diameter_um.x": 3}]},
        "cell.diameter_um.x: cell.diameter_um is a value (13.7), not a section",
    ),
    "repeated_scene": (
        {"grid": None, "scenes": [{"cell.diameter_um": 12.0}, {"cell.diameter_um": 12.0}]},
        "scene 2 (cell.diameter_um=12): repeats scene 1",
    ),
    "bad_common": (
        {"common": {**COARSE, "material.youngs_modulus_Pa": -1}},
        "scenes 1, 2, 3, 4 (4 scenes): material.youngs_modulus_Pa = -1: must be > 0",
    ),
    "missing_base": ({"base": "nothing.yaml"}, "nothing.yaml: no such file"),
    "ranks": ({"ranks_per_scene": 0}, "ranks_per_scene = 0: must be >= 1"),
    "quantity": ({"quantities": ["length"]}, "quantities[0] = 'length': must be one of"),
}


@pytest.mark.parametrize("case", sorted(BAD_SWEEPS))
def test_bad_sweep_gives_one_line_and_solves_nothing(case, tmp_path, capsys):
    changes, expected = BAD_SWEEPS[case]
    path = write_sweep(tmp_path, **{k: v for k, v in changes.items() if v is not None})
    if changes.get("grid", "keep") is None:
        data = yaml.safe_load(path.read_text())
        del data["grid"]
        path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert main(parse_args(str(path), "--out", str(out))) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("aspirate: error:") and expected in lines[0], lines[0]
    assert not out.exists()


def test_check_validates_every_scene(tmp_path, capsys):
    assert main(parse_args(str(write_sweep(tmp_path)), "--check")) == EXIT_OK
    assert "ok, 4 scenes" in capsys.readouterr().out


def test_scene_id_is_stable_and_ignores_key_order():
    # a resumed sweep finds its scenes by this id: changing the scheme orphans every sweep.csv
    assert scene_id({"material.poissons_ratio": 0.3, "cell.diameter_um": 12.0}) == "ee7ba7208a"
    assert scene_id({"cell.diameter_um": 12.0, "material.poissons_ratio": 0.3}) == "ee7ba7208a"
    assert scene_id({}) != scene_id({"material.poissons_ratio": 0.3})


def test_protocol_scenes_report_at_segment_ends_and_output_times():
    scene = load_scene(EXAMPLES / "creep.yaml", {"output.times_s": [30, 60]})
    assert requested_labels(scene) == ["0.5s", "30s", "60s", "180.5s", "181s", "301s"]


def test_a_foreign_sweep_csv_is_refused_and_stale_rows_dropped(tmp_path):
    names = ["scene_id", "status", "message"]
    prepare_output(tmp_path, names, "stamp", force=False, retry_failed=False)
    with open(tmp_path / SWEEP_CSV, "a") as f:
        f.write("a,completed,\nb,failed,stopped\nc,error,TimeoutError\nd,compl")  # d: cut short by a kill
    assert prepare_output(tmp_path, names, "stamp", force=False, retry_failed=False) == {"a", "b"}
    assert prepare_output(tmp_path, names, "stamp", force=False, retry_failed=True) == {"a"}
    with pytest.raises(ConfigError, match="another base scene"):
        prepare_output(tmp_path, names, "other stamp", force=False, retry_failed=False)
    with pytest.raises(ConfigError, match="other columns"):
        prepare_output(tmp_path, [*names, "length_um_at_60Pa"], "stamp", force=False, retry_failed=False)
    assert prepare_output(tmp_path, names, "other stamp", force=True, retry_failed=False) == set()


# -- solving ------------------------------------------------------------------------------------


def sweep_command(path: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "aspiration", "sweep", str(path), "--out", str(out)]  # the aspirate CLI


def environment(**extra) -> dict:
    return dict(os.environ, OMP_NUM_THREADS="1", **extra)


def test_two_ranks_give_exactly_the_serial_results(tmp_path):
    mpirun = mpirun_or_skip()
    path = write_sweep(tmp_path)
    # a cold JIT cache: the warm-up on rank 0 must compile for both groups, or they wait on
    # each other's compile locks (or time out)
    env = environment(XDG_CACHE_HOME=str(tmp_path / "cache"))
    parallel = subprocess.run(
        [str(mpirun), "-n", "2", *sweep_command(path, tmp_path / "np2")],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert parallel.returncode == EXIT_OK, parallel.stderr
    compiled = sorted((tmp_path / "cache").rglob("*.so"))
    serial = subprocess.run(
        sweep_command(path, tmp_path / "np1"), env=env, cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert serial.returncode == EXIT_OK, serial.stderr

    assert "warmed the JIT cache for 1 form signature" in parallel.stderr
    one = {r["scene_id"]: r for r in rows_of(tmp_path / "np1")}
    two = {r["scene_id"]: r for r in rows_of(tmp_path / "np2")}
    assert len(one) == len(two) == 4 and one.keys() == two.keys()
    for sid, row in one.items():
        assert row["status"] == two[sid]["status"] == "completed"
        for name in RESULTS:
            assert float(two[sid][name]) == pytest.approx(float(row[name]), rel=1e-10), (sid, name)
    # static assignment: scene i of the sweep on group i % 2; forms loaded from the warm cache
    order = [r["scene_id"] for r in rows_of(tmp_path / "np1")]
    assert [int(two[sid]["group"]) for sid in order] == [0, 1, 0, 1]
    # the serial sweep (a warm-up and four scenes in one process) compiled nothing new
    assert sorted((tmp_path / "cache").rglob("*.so")) == compiled


def test_a_scene_shared_by_two_ranks_gives_the_serial_results(tmp_path):
    """ranks_per_scene: 2 under mpirun -n 2: each scene distributed over both ranks."""
    mpirun = mpirun_or_skip()
    path = write_sweep(tmp_path, ranks_per_scene=2, grid={"material.poissons_ratio": [0.3, 0.5]})
    shared = subprocess.run(
        [mpirun, "-n", "2", *sweep_command(path, tmp_path / "np2")],
        env=environment(),
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert shared.returncode == EXIT_OK, shared.stderr
    alone = write_sweep(tmp_path / "serial", grid={"material.poissons_ratio": [0.3, 0.5]})  # the same scenes
    serial = subprocess.run(
        sweep_command(alone, tmp_path / "np1"), env=environment(), cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert serial.returncode == EXIT_OK, serial.stderr
    one = {r["scene_id"]: r for r in rows_of(tmp_path / "np1")}
    two = {r["scene_id"]: r for r in rows_of(tmp_path / "np2")}
    assert one.keys() == two.keys() and len(one) == 2
    for sid, row in one.items():
        for name in RESULTS:
            assert float(two[sid][name]) == pytest.approx(float(row[name]), rel=1e-8), (sid, name)


def test_killed_sweep_reruns_only_the_missing_scenes(tmp_path):
    path = write_sweep(tmp_path)
    out = tmp_path / "out"
    first = subprocess.Popen(sweep_command(path, out), env=environment(), cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        second_scene = wait_for_second_scene(out)
        first.send_signal(signal.SIGTERM)
        _, log = first.communicate(timeout=120)
    finally:
        first.kill()
    assert first.returncode == EXIT_INTERRUPTED, log
    done = [r["scene_id"] for r in rows_of(out)]
    assert 1 <= len(done) < 4, log
    interrupted = json.loads((second_scene / "summary.json").read_text())["status"]
    assert interrupted == "interrupted" or second_scene.name.endswith(tuple(done))

    again = subprocess.run(
        sweep_command(path, out), env=environment(), cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert again.returncode == EXIT_OK, again.stderr
    assert f"{len(done)} already in" in again.stderr
    rows = rows_of(out)
    ids = [r["scene_id"] for r in rows]
    assert sorted(ids) == sorted(set(ids)) and len(ids) == 4  # each scene once
    assert ids[: len(done)] == done  # the first run's rows are kept as they were
    ran_again = {
        line.split("]")[-1].split(":")[0].strip().rsplit("-", 1)[-1]
        for line in again.stderr.splitlines()
        if line.startswith("[group")
    }
    assert ran_again == set(ids) - set(done)
    assert all(r["status"] == "completed" for r in rows)


def wait_for_second_scene(out: Path, timeout_s: float = 120.0) -> Path:
    """Once the first row is in sweep.csv and the second scene has written a state: the kill
    then lands inside a scene, whose partial results the rerun must overwrite."""
    start = time.monotonic()
    while time.monotonic() - start < timeout_s:
        if (out / SWEEP_CSV).exists() and len(rows_of(out)) >= 1:
            done = {r["directory"] for r in rows_of(out)}
            for scene_csv in out.glob("*/aspiration.csv"):
                if scene_csv.parent.name not in done and len(scene_csv.read_text().splitlines()) >= 2:
                    return scene_csv.parent
        time.sleep(0.02)
    raise AssertionError(f"no second scene started in {out} within {timeout_s} s")


def test_viscoelastic_sweep_reports_the_jump_creep_and_lengths_in_time(tmp_path):
    """Protocol scenes: lengths at the segment ends and output.times_s, the jump and the creep
    time. A larger beta stiffens the instantaneous response (1 + beta) G, not the relaxed one."""
    protocol = [{"ramp_to_Pa": 100.0, "over_s": 0.5}, {"hold_s": 4.0}]
    common = {
        **COARSE,
        "loading.pressures_Pa": None,
        "loading.protocol": protocol,
        "material.relaxation_time_s": 2.0,
        "output.times_s": [2.0],
    }
    shutil.copy(EXAMPLES / "creep.yaml", tmp_path / "creep.yaml")
    path = tmp_path / "sweep.yaml"
    path.write_text(
        yaml.safe_dump(
            {"base": "creep.yaml", "common": common, "scenes": [{"material.beta": 1.0}, {"material.beta": 2.0}]}
        )
    )
    assert main(parse_args(str(path), "--out", str(tmp_path / "out"))) == EXIT_OK
    soft, stiff = rows_of(tmp_path / "out")
    for row in (soft, stiff):
        lengths = [float(row[f"length_over_Rp_at_{t}s"]) for t in ("0.5", "2", "4.5")]
        assert lengths == sorted(lengths) and float(row["final_length_over_Rp"]) == lengths[-1]  # creep
        assert float(row["jump_over_Rp"]) == lengths[0] and 0 < float(row["creep_time_63_s"]) < 4.0
    assert float(stiff["jump_over_Rp"]) < 0.85 * float(soft["jump_over_Rp"])


def test_a_sweep_with_failed_rows_exits_non_zero_on_every_run(tmp_path):
    """Issue 14: a rerun with nothing left to do still says that sweep.csv holds a failed scene
    (and --retry-failed is what reruns it)."""
    path = write_sweep(tmp_path, grid=None, scenes=[{}, {"solver.newton.max_iterations": 1}])  # cannot seat
    out = tmp_path / "out"
    first = subprocess.run(
        sweep_command(path, out), env=environment(), cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert first.returncode == EXIT_FAILED, first.stderr
    assert sorted(r["status"] for r in rows_of(out)) == ["completed", "failed"]
    assert (out / "sweep.png").stat().st_size > 10_000  # every scene's L/Rp against dp/E, the failed one too
    again = subprocess.run(
        sweep_command(path, out), env=environment(), cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert "2 already in" in again.stderr and "0 to run" in again.stderr
    assert again.returncode == EXIT_FAILED, again.stderr
    assert "did not complete" in again.stderr.splitlines()[-1] and "--retry-failed" in again.stderr

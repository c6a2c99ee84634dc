"""aspirate plot: shapes.png shows the deformed cell at the tare, the middle and the last
pressure, read from fields.xdmf without dolfinx; bad --field and missing fields are one line."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import scene_dict
from PIL import Image

import aspiration.post.plots as plots
from aspiration.cli import EXIT_BAD_INPUT, main
from aspiration.io.results import read_fields, read_results
from aspiration.model.config import parse_scene
from aspiration.post.plots import default_times
from aspiration.run import run_scene

COARSE = {"mesh__mouth_size_over_Rp": 0.1, "mesh__bulk_size_over_Rp": 0.8}


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The same cell up to 200 Pa and up to 120 Pa (each: tare, 60 Pa, last)."""
    dirs = []
    for pressures in ([60.0, 200.0], [60.0, 120.0]):
        out = tmp_path_factory.mktemp("shapes")
        run_scene(parse_scene(scene_dict(**COARSE, loading__pressures_Pa=pressures)), out)
        dirs.append(out)
    return dirs


def _gray(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("L"), dtype=float)


def _thirds(image: np.ndarray) -> list[np.ndarray]:
    """The three panels, roughly: the colour bar takes the right tenth of the figure."""
    width = int(0.88 * image.shape[1]) // 3
    return [image[:, k * width : (k + 1) * width] for k in range(3)]


def test_shapes_png_is_drawn_and_follows_the_states(two_runs, capsys):
    images = []
    for directory in two_runs:
        assert main(["plot", str(directory)]) == 0
        out = capsys.readouterr().out
        assert "length.png" in out and "shapes.png" in out
        png = directory / "shapes.png"
        assert png.stat().st_size > 20_000
        rgb = np.asarray(Image.open(png).convert("RGB"), dtype=float)
        coloured = (rgb.max(axis=2) - rgb.min(axis=2)) > 40  # the cells' colour map, not grey or white
        assert coloured.mean() > 0.15
        images.append(_gray(png))
    tare, _, last = _thirds(images[0])
    assert np.mean(np.abs(tare - last)) > 1.0  # the aspirated, stressed cell is not the tare
    # the figure's height follows the cells' extent: compare the last panels at one size
    other = np.asarray(Image.fromarray(images[1].astype(np.uint8)).resize(images[0].shape[::-1]), dtype=float)
    assert np.mean(np.abs(_thirds(images[0])[2] - _thirds(other)[2])) > 1.0  # 200 Pa is not 120 Pa


def test_mesh_is_read_in_um_and_the_tip_enters_the_bore(two_runs):
    directory = two_runs[0]
    columns, summary = read_results(directory)
    fields = read_fields(directory, summary)
    cell_radius_um = summary["inputs"]["cell"]["diameter_um"] / 2
    assert fields.nodes_um[:, 0].max() == pytest.approx(cell_radius_um, rel=1e-3)  # whatever the file's unit
    assert fields.times == [0.0, 1.0, 2.0]
    tip = {t: (fields.nodes_um + fields.values("displacement_um", t)[:, :2])[:, 1].max() for t in fields.times}
    # the undeformed sphere resting on the fillet already pokes its cap above z = 0 (< 0.3 Rp)
    assert 0 < tip[0.0] < 0.3 * summary["scales"]["Rp_um"]
    assert tip[2.0] - tip[0.0] == pytest.approx(columns["length_um"][columns["requested"] == 1][-1], rel=0.05)


def test_a_mesh_in_units_of_Rp_is_read_in_um_too(two_runs, tmp_path):
    """Results written before the mesh went into um (860ff82) store it in units of Rp."""
    import h5py

    for name in ("aspiration.csv", "summary.json", "fields.xdmf", "fields.h5"):
        shutil.copy(two_runs[0] / name, tmp_path / name)
    _, summary = read_results(tmp_path)
    with h5py.File(tmp_path / "fields.h5", "r+") as h5:
        h5["Mesh/mesh/geometry"][...] = h5["Mesh/mesh/geometry"][...] / summary["scales"]["Rp_um"]
    assert read_fields(tmp_path, summary).nodes_um == pytest.approx(read_fields(two_runs[0], summary).nodes_um)


def test_other_fields_and_times_and_the_matplotlib_fallback(two_runs, monkeypatch, capsys):
    directory = two_runs[0]
    assert main(["plot", str(directory), "--field", "cauchy_stress_Pa.zz", "--times", "0", "2"]) == 0
    assert (directory / "shapes.png").stat().st_size > 20_000
    vtk = _gray(directory / "shapes.png")

    def no_opengl(*args, **kwargs):
        raise RuntimeError("no OpenGL here")

    monkeypatch.setattr(plots, "_pyvista_images", no_opengl)
    assert main(["plot", str(directory), "--field", "cauchy_stress_Pa.zz", "--times", "0", "2"]) == 0
    assert "drawing with matplotlib" in capsys.readouterr().err
    fallback = _gray(directory / "shapes.png")
    assert fallback.shape == vtk.shape and np.mean(np.abs(fallback - vtk)) < 3.0  # the same picture
    assert main(["plot", str(directory), "--field", "contact_pressure_Pa"]) == 0


@pytest.mark.parametrize(
    "argv",
    [
        ["--field", "strain_Pa"],
        ["--field", "cauchy_stress_Pa.xy"],
        ["--times", "7"],
        ["--field", "fluid_pressure_Pa"],
        ["--times", "0", "9"],
    ],
)
def test_a_field_or_time_not_in_the_file_is_one_line_and_writes_nothing(two_runs, tmp_path, capsys, argv):
    """Every argument is checked against the results before length.png or shapes.png is written."""
    directory = tmp_path / "results"
    shutil.copytree(two_runs[0], directory)
    for png in directory.glob("*.png"):
        png.unlink()
    capsys.readouterr()
    assert main(["plot", str(directory), *argv]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and argv[-1] in err[0]
    assert list(directory.glob("*.png")) == []


def test_no_fields_gives_length_png_and_a_notice(two_runs, tmp_path, capsys):
    for name in ("aspiration.csv", "summary.json"):
        shutil.copy(two_runs[0] / name, tmp_path / name)
    assert main(["plot", str(tmp_path)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert (tmp_path / "length.png").exists() and not (tmp_path / "shapes.png").exists()
    assert len(out) == 2 and "skipped shapes.png" in out[1]
    assert main(["plot", str(tmp_path), "--field", "pressure_Pa"]) == EXIT_BAD_INPUT  # asked for, so an error
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_default_states():
    protocol = {
        "loading": {
            "protocol": [
                {"ramp_to_Pa": 372.0, "over_s": 0.5},
                {"hold_s": 20.0},
                {"ramp_to_Pa": 10.0, "over_s": 0.5},
                {"hold_s": 10.0},
            ]
        }
    }
    assert default_times([0.0, 0.5, 5.0, 20.5, 21.0, 31.0], protocol) == [0.0, 0.5, 20.5]
    assert default_times([0.0, 0.5, 5.0], protocol) == [0.0, 0.5, 5.0]  # stopped in the hold: its last
    equilibria = {"loading": {"pressures_Pa": [50, 100, 200, 362, 500]}}
    assert default_times([0.0, 1.0, 2.0, 3.0, 4.0, 5.0], equilibria) == [0.0, 3.0, 5.0]
    assert default_times([0.0, 1.0], {"loading": {"pressures_Pa": [60.0]}}) == [0.0, 1.0]

"""aspirate plot: PNGs exist, carry a picture, and differ between different results."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import scene_dict
from PIL import Image

from aspiration.cli import EXIT_BAD_INPUT, main
from aspiration.model.config import parse_scene
from aspiration.run import run_scene

COARSE = {"mesh__mouth_size_over_Rp": 0.1, "mesh__bulk_size_over_Rp": 0.8, "output__fields": False}


@pytest.fixture(scope="module")
def two_results(tmp_path_factory):
    dirs = []
    for pressures in ([60.0, 120.0], [60.0, 200.0]):
        out = tmp_path_factory.mktemp("plot")
        run_scene(parse_scene(scene_dict(**COARSE, loading__pressures_Pa=pressures)), out)
        dirs.append(out)
    return dirs


def test_plot_writes_a_nontrivial_png_that_follows_the_data(two_results, capsys):
    images = []
    for directory in two_results:
        assert main(["plot", str(directory)]) == 0
        png = directory / "length.png"
        assert png.stat().st_size > 10_000
        images.append(np.asarray(Image.open(png).convert("L"), dtype=float))
    assert images[0].shape == images[1].shape
    assert np.mean(np.abs(images[0] - images[1])) > 0.5  # different curves, different pixels


def test_plot_of_a_missing_directory_is_one_line(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "nothing")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no aspiration.csv" in err[0]

"""make figures (docs/figures/make_figures.py), in its quick form: every figure is drawn, is not
blank, and figures.md carries the numbers; the drained biphasic curve lies between the elastic
limits (the reference study's finding, also checked to 0.5% in test_biphasic)."""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest
from conftest import ROOT
from PIL import Image


def _make_figures_module():
    """docs/figures/make_figures.py is a script beside the docs it makes, not package code."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_figures", ROOT / "docs" / "figures" / "make_figures.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


NAMES = ["lengths_dc_dp.png", "lengths_nu.png", "biphasic_steady.png", "creep.png", "shapes.png"]


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    _make_figures_module().make_figures(out, quick=True, work=tmp_path_factory.mktemp("runs"))
    return out


def test_every_figure_is_drawn(figures):
    images = {}
    for name in NAMES:
        path = figures / name
        assert path.stat().st_size > 20_000, name
        images[name] = np.asarray(Image.open(path).convert("L"), dtype=float)
        assert images[name].std() > 10, f"{name} looks blank"
    a, b = images["lengths_dc_dp.png"], images["lengths_nu.png"]
    assert a.shape != b.shape or np.mean(np.abs(a - b)) > 1.0


def test_notes_have_the_numbers_and_the_biphasic_curve_is_between(figures):
    text = (figures / "figures.md").read_text()
    for name in NAMES:
        assert f"]({name})" in text
    rows = dict(re.findall(r"\| (\w[^|]*?) \| 0\.30 \| ([0-9.]+) \|", text))
    compressible = float(rows["compressible elastic (nu = 0.4)"])
    incompressible = float(rows["incompressible elastic (same G)"])
    biphasic = float(rows["biphasic, drained (quasi-static ramp)"])
    assert incompressible < biphasic < compressible

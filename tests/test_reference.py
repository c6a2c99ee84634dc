"""The README's config reference is the one the schema generates (python -m aspiration.io.reference)."""

from __future__ import annotations

import pytest
from conftest import ROOT

from aspiration.io.reference import BEGIN, END, reference
from aspiration.model.config import Scene

pytestmark = pytest.mark.fast


def test_readme_config_reference_is_up_to_date():
    readme = (ROOT / "README.md").read_text()
    section = readme.split(BEGIN, 1)[1].split(END, 1)[0]
    assert section.strip() == reference().strip(), "run: python -m aspiration.io.reference --write README.md"


def test_reference_lists_every_key_of_every_section():
    text = reference()
    for name in Scene.model_fields:
        assert f"`{name}" in text
    for key in (
        "material.permeability_m4_per_Ns",
        "loading.protocol[].hold_s",
        "solver.darcy.lumen_pressure",
        "solver.seating.spring_E_per_Rp",
        "output.times_s",
    ):
        assert f"`{key}`" in text

"""The README's Outputs tables list exactly what the code writes: every column of
aspiration.csv (outputs.CSV_COLUMNS) and every array fields.xdmf can hold (run.output_fields,
built for each kind of model)."""

from __future__ import annotations

import itertools
import re

import pytest
from conftest import ROOT, scene_dict

from aspiration.io.outputs import CSV_COLUMNS
from aspiration.model.config import parse_scene
from aspiration.model.geometry import build_geometry
from aspiration.model.problem import build_problem
from aspiration.model.scales import Scales
from aspiration.run import output_fields
from aspiration.solver.driver import Equilibrium

COARSE = {"mesh__mouth_size_over_Rp": 0.1, "mesh__bulk_size_over_Rp": 0.8}
PROTOCOL = {"loading__pressures_Pa": None, "loading__protocol": [{"ramp_to_Pa": 60.0, "over_s": 0.5}]}
# one scene per set of arrays: elastic, viscoelastic, biphasic with a viscoelastic skeleton
MODELS = {
    "neo-hookean": {},
    "viscoelastic": {
        "material__model": "viscoelastic",
        "material__beta": 1.0,
        "material__relaxation_time_s": 20.0,
        **PROTOCOL,
    },
    "biphasic": {
        "material__model": "biphasic",
        "material__solid": "viscoelastic",
        "material__beta": 1.0,
        "material__relaxation_time_s": 20.0,
        "material__permeability_m4_per_Ns": 7.7e-15,
        **PROTOCOL,
    },
}


def readme_table(after: str) -> list[str]:
    """The backticked names in the first column of the first table after the line `after`."""
    lines = (ROOT / "README.md").read_text().split(after, 1)[1].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    rows = list(itertools.takewhile(lambda line: line.startswith("|"), lines[start:]))[2:]  # below the header
    return [name for row in rows for name in re.findall(r"`([^`]+)`", row.split("|")[1])]


def test_csv_table_lists_every_column():
    assert readme_table("The columns of `aspiration.csv`") == list(CSV_COLUMNS)


def test_outputs_table_names_the_two_tables():
    text = (ROOT / "README.md").read_text()
    assert "The columns of `aspiration.csv`" in text and "The arrays of `fields.pvd` and `fields.xdmf`" in text


@pytest.fixture(scope="module")
def written_arrays() -> set[str]:
    names = set()
    for changes in MODELS.values():
        scene = parse_scene(scene_dict(**COARSE, **changes))
        problem = build_problem(scene, build_geometry(scene))
        names |= {f.function.name for f in output_fields(problem, Equilibrium(problem, scene), Scales.of(scene))}
    return names


def test_fields_table_lists_every_array(written_arrays):
    listed = readme_table("The arrays of `fields.pvd` and `fields.xdmf`")
    assert len(listed) == len(set(listed))
    assert set(listed) == written_arrays

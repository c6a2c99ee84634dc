"""benchmarks/seating_survey.py: its 42 scenes are valid scenes (docs/design.md, "Seating")."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from aspiration.model.config import parse_scene

pytestmark = pytest.mark.fast
SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "seating_survey.py"


def load_survey():
    spec = importlib.util.spec_from_file_location("seating_survey", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_survey_has_42_distinct_valid_scenes():
    scenes = load_survey().survey_scenes()
    assert len(scenes) == 42
    assert len({label for label, _ in scenes}) == 42
    parsed = [parse_scene(data) for _, data in scenes]
    assert {s.mesh.element for s in parsed} == {"triangle", "quadrilateral"}
    assert min(s.cell.diameter_um / s.pipette.inner_diameter_um for s in parsed) == pytest.approx(1.3)

"""Shared fixtures: scenes as plain dicts (mutated per test), built through the real parser."""

from __future__ import annotations

import copy
from pathlib import Path

import dolfinx_solver  # noqa: F401

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture
def elastic_config() -> dict:
    return copy.deepcopy(yaml.safe_load((EXAMPLES / "elastic.yaml").read_text()))


def scene_dict(**sections) -> dict:
    """The elastic example with whole sections or dotted keys replaced."""
    from aspiration.model.config import set_dotted

    data = yaml.safe_load((EXAMPLES / "elastic.yaml").read_text())
    for key, value in sections.items():
        set_dotted(data, key.replace("__", "."), value)  # a__b: keyword arguments cannot hold dots
    return data


# a scene that solves in about a second: coarse mesh, one pressure, no fields
QUICK = {
    "mesh__mouth_size_over_Rp": 0.1,
    "mesh__bulk_size_over_Rp": 0.8,
    "output__fields": False,
    "loading__pressures_Pa": [60.0],
}


def lame_from_young(youngs_modulus: float, poissons_ratio: float) -> tuple[float, float]:
    """(S3) for the forms' tests, which take moduli directly: G = E / (2 (1 + nu)) and
    1/kappa = 3 (1 - 2 nu) / E (0 when incompressible)."""
    shear = youngs_modulus / (2.0 * (1.0 + poissons_ratio))
    return shear, 3.0 * (1.0 - 2.0 * poissons_ratio) / youngs_modulus


def write_scene(path: Path, **sections) -> Path:
    """scene_dict(**sections) written to path as YAML; returns path."""
    path.write_text(yaml.safe_dump(scene_dict(**sections)))
    return path


def mpirun_or_skip() -> str:
    """The mpirun next to the interpreter (the venv's), else on PATH; skip the test if none."""
    import shutil
    import sys

    import pytest

    mpirun = Path(sys.executable).with_name("mpirun")
    found = str(mpirun) if mpirun.exists() else shutil.which("mpirun")
    if found is None:
        pytest.skip("no mpirun next to the interpreter or on PATH")
    return found

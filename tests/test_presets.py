"""solver.accuracy presets fill the keys a scene leaves unset; the scene's own keys win."""

from __future__ import annotations

import pytest
import yaml
from conftest import EXAMPLES, scene_dict

from aspiration.model.config import ConfigError, parse_scene
from aspiration.model.presets import PRESETS


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_sets_the_mesh_and_the_time_tolerances(name):
    scene = parse_scene(scene_dict(solver={"accuracy": name}))
    default = parse_scene(scene_dict())
    mesh = PRESETS[name]["mesh"]
    assert scene.mesh.mouth_size_over_Rp == mesh.get("mouth_size_over_Rp", default.mesh.mouth_size_over_Rp)
    assert scene.mesh.element == mesh.get("element", default.mesh.element)
    tolerance = PRESETS[name]["time_stepping"].get("volume_tolerance", default.solver.time_stepping.volume_tolerance)
    assert scene.solver.time_stepping.volume_tolerance == tolerance
    assert scene.solver.accuracy == name


def test_keys_the_scene_sets_win_over_the_preset():
    scene = parse_scene(
        scene_dict(
            solver={"accuracy": "reference", "time_stepping": {"volume_tolerance": 1e-4}},
            mesh={"mouth_size_over_Rp": 0.04},
        )
    )
    assert scene.mesh.mouth_size_over_Rp == 0.04
    assert scene.mesh.bulk_size_over_Rp == PRESETS["reference"]["mesh"]["bulk_size_over_Rp"]  # not set: the preset's
    assert scene.solver.time_stepping.volume_tolerance == 1e-4


def test_an_unknown_preset_is_one_line():
    with pytest.raises(ConfigError) as err:
        parse_scene(scene_dict(solver={"accuracy": "precise"}))
    message = str(err.value)
    assert "\n" not in message and "solver.accuracy" in message and "reference" in message


def _example(name: str, nu: float, accuracy: str = "default") -> dict:
    data = yaml.safe_load((EXAMPLES / name).read_text())
    data["material"]["poissons_ratio"] = nu
    data["solver"] = {"accuracy": accuracy}
    return data


@pytest.mark.parametrize(
    ("example", "nu", "accuracy", "layer"),
    [
        ("elastic.yaml", 0.4, "default", None),
        ("elastic.yaml", 0.45, "default", None),
        ("elastic.yaml", 0.49, "default", 0.035),
        ("elastic.yaml", 0.5, "default", 0.035),
        ("creep.yaml", 0.5, "default", 0.035),
        ("biphasic.yaml", 0.49, "default", None),  # the skeleton's drained nu says nothing of the mesh
        ("elastic.yaml", 0.5, "fast", None),
        ("elastic.yaml", 0.5, "reference", None),  # its mouth is already finer than the layer
    ],
)
def test_a_nearly_incompressible_cell_gets_the_surface_layer(example, nu, accuracy, layer):
    assert parse_scene(_example(example, nu, accuracy)).mesh.surface_size_over_Rp == layer


def test_the_scene_can_turn_the_surface_layer_off():
    scene = parse_scene(scene_dict(material__poissons_ratio=0.5, mesh={"surface_size_over_Rp": None}))
    assert scene.mesh.surface_size_over_Rp is None

"""solver.accuracy presets fill the keys a scene leaves unset; the scene's own keys win."""

from __future__ import annotations

import pytest
from conftest import scene_dict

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

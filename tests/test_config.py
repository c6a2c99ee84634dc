"""Scene validation: good configs parse; bad ones give one line naming key, value and fix."""

from __future__ import annotations

import pytest
import yaml
from conftest import EXAMPLES, scene_dict

from aspiration.cli import EXIT_BAD_INPUT, main
from aspiration.model.config import ConfigError, parse_scene

pytestmark = pytest.mark.fast


def test_example_parses_with_defaults():
    scene = parse_scene(yaml.safe_load((EXAMPLES / "elastic.yaml").read_text()))
    assert scene.material.shear_modulus_Pa == pytest.approx(480 / 2.8)
    assert scene.pipette.inner_radius_um == 2.5
    assert scene.mesh.quadrature_degree == 4


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"material__poisons_ratio": 0.3}, "material.poisons_ratio: unknown key (did you mean 'poissons_ratio'?)"),
        ({"material__poissons_ratio": 0.7}, "material.poissons_ratio = 0.7: must be <= 0.5"),
        ({"cell__diameter_um": 4.0}, "cell.diameter_um = 4 must exceed pipette.inner_diameter_um = 5"),
        ({"material__youngs_modulus_Pa": "soft"}, "material.youngs_modulus_Pa = 'soft': must be a number"),
        ({"loading__pressures_Pa": [50, 5]}, "loading.pressures_Pa[1] = 5 is below loading.tare_pressure_Pa = 10"),
        (
            {"pipette__corner_radius_um": 2.0},
            "pipette.corner_radius_um = 2 rounds 2.84 um of the end face, more than pipette.wall_thickness_um = 1.25",
        ),
        ({"output__times_s": [5.0]}, "output.times_s is for protocol runs"),
        ({"mesh__element": "hexahedron"}, "mesh.element = 'hexahedron': must be one of"),
        (
            {"pipette__outer_corner_radius_um": 1.0},
            "pipette.outer_corner_radius_um = 1 and the mouth's 0.375 round 1.95 um of the end face, more than "
            "pipette.wall_thickness_um = 1.25",
        ),
        ({"pipette__fillet_exponent": 1.5}, "pipette.fillet_exponent = 1.5: must be >= 2"),
        ({"pipette__outer_corner_radius_um": 0.0}, "pipette.outer_corner_radius_um = 0.0: must be > 0"),
        ({"pipette__outer_corner_radius_um": "round"}, "pipette.outer_corner_radius_um = 'round': must be a number"),
        ({"material__volumetric": "cubic"}, "material.volumetric = 'cubic': must be one of 'quadratic' or 'log'"),
        ({"material__volumetric": None}, "material.volumetric = None: must be one of 'quadratic' or 'log'"),
        ({"material__cortical_tension_N_per_m": -1e-4}, "material.cortical_tension_N_per_m = -0.0001: must be >= 0"),
        (
            {"material__cortical_tension_N_per_m": "1e-4 N/m"},
            "material.cortical_tension_N_per_m = '1e-4 N/m': must be a number",
        ),
        (
            {
                "material__model": "biphasic",
                "material__permeability_m4_per_Ns": 1e-15,
                "material__beta": 1.0,
                "loading__pressures_Pa": None,
                "loading__protocol": [{"hold_s": 1.0}],
            },
            "material.beta belongs to solid: viscoelastic",
        ),
        ({"material__model": "rubber"}, "material.model = 'rubber': must be one of"),
        ({"loading__protocol": [{"hold_s": 10.0}]}, "give exactly one of loading.pressures_Pa"),
        ({"loading__pressures_Pa": None, "loading__protocol": [{"hold_s": 10.0}]}, "needs a time-dependent material"),
    ],
)
def test_bad_scene_is_one_clear_line(change, expected):
    with pytest.raises(ConfigError) as info:
        parse_scene(scene_dict(**change))
    message = str(info.value)
    assert "\n" not in message
    assert expected in message


# the material models with their own keys, each with what a protocol scene needs
MATERIAL_MODELS = {
    "elastic": {},
    "viscoelastic": {"material__model": "viscoelastic", "material__beta": 1.0, "material__relaxation_time_s": 2.0},
    "biphasic": {"material__model": "biphasic", "material__permeability_m4_per_Ns": 1e-15},
}
TIMED = {"loading__pressures_Pa": None, "loading__protocol": [{"ramp_to_Pa": 100.0, "over_s": 0.5}]}
BIPHASIC = {**MATERIAL_MODELS["biphasic"], **TIMED}
MOONEY_RIVLIN = {"material__energy": "mooney-rivlin", "material__second_invariant_share": 0.3}


def model_scene(model: str, **change) -> dict:
    return scene_dict(**MATERIAL_MODELS[model], **({} if model == "elastic" else TIMED), **change)


BAD_ENERGY_KEYS = {
    "share on neo-hookean": (
        {"material__energy": "neo-hookean", "material__second_invariant_share": 0.3},
        "material.second_invariant_share = 0.3 belongs to energy: mooney-rivlin, but material.energy = "
        "'neo-hookean': remove it, or set material.energy: mooney-rivlin",
    ),
    "share on the default energy": (
        {"material__second_invariant_share": 0.3},
        "material.second_invariant_share = 0.3 belongs to energy: mooney-rivlin, but material.energy = "
        "'neo-hookean' (the default): remove it, or set material.energy: mooney-rivlin",
    ),
    "mooney-rivlin without its share": (
        {"material__energy": "mooney-rivlin"},
        "material.energy = 'mooney-rivlin' needs material.second_invariant_share: add it",
    ),
    "unknown energy": (
        {"material__energy": "ogden"},
        "material.energy = 'ogden': must be one of 'neo-hookean' or 'mooney-rivlin'",
    ),
    "share out of range": (
        {"material__energy": "mooney-rivlin", "material__second_invariant_share": 1.0},
        "material.second_invariant_share = 1.0: must be < 1.0",
    ),
}


@pytest.mark.parametrize("case", BAD_ENERGY_KEYS)
@pytest.mark.parametrize("model", MATERIAL_MODELS)
def test_bad_energy_keys_are_one_clear_line_in_every_model(model, case):
    change, expected = BAD_ENERGY_KEYS[case]
    with pytest.raises(ConfigError) as info:
        parse_scene(model_scene(model, **change))
    assert str(info.value) == expected


@pytest.mark.parametrize("model", MATERIAL_MODELS)
def test_every_model_takes_every_energy(model):
    assert parse_scene(model_scene(model)).material.energy == "neo-hookean"
    scene = parse_scene(model_scene(model, **MOONEY_RIVLIN))
    assert (scene.material.model, scene.material.energy, scene.material.second_invariant_share) == (
        model,
        "mooney-rivlin",
        0.3,
    )


@pytest.mark.parametrize(
    ("spelling", "canonical"),
    [
        ({"material__model": "neo-hookean"}, {"material__model": "elastic"}),
        (
            {"material__model": "neo-hookean", "material__energy": "neo-hookean"},
            {"material__model": "elastic", "material__energy": "neo-hookean"},
        ),
        (
            {"material__model": "mooney-rivlin", "material__second_invariant_share": 0.3},
            {"material__model": "elastic", **MOONEY_RIVLIN},
        ),
        (
            {**BIPHASIC, "material__solid": "neo-hookean"},
            {**BIPHASIC, "material__solid": "elastic"},
        ),
    ],
    ids=["neo-hookean", "neo-hookean, energy given", "mooney-rivlin", "biphasic solid: neo-hookean"],
)
def test_named_energy_spellings_are_the_elastic_model_with_that_energy(spelling, canonical):
    """docs/model.md §4: `model: neo-hookean | mooney-rivlin` and a biphasic `solid: neo-hookean`
    are read as what they stand for: the same Scene, which reads back as itself."""
    scene = parse_scene(scene_dict(**spelling))
    assert scene == parse_scene(scene_dict(**canonical))
    assert parse_scene(scene.model_dump(mode="json")) == scene


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (
            {"material__model": "neo-hookean", "material__energy": "mooney-rivlin"},
            "material.model = 'neo-hookean' is the elastic model with energy: neo-hookean, but material.energy = "
            "'mooney-rivlin': write material.model: elastic with the energy you mean",
        ),
        (
            {"material__model": "mooney-rivlin", "material__energy": "neo-hookean"},
            "material.model = 'mooney-rivlin' is the elastic model with energy: mooney-rivlin, but material.energy = "
            "'neo-hookean': write material.model: elastic with the energy you mean",
        ),
        (
            {**BIPHASIC, "material__solid": "neo-hookean", **MOONEY_RIVLIN},
            "material.solid = 'neo-hookean' is the elastic solid with energy: neo-hookean, but material.energy = "
            "'mooney-rivlin': write material.solid: elastic with the energy you mean",
        ),
        (
            {"material__model": "mooney-rivlin"},
            "material.energy = 'mooney-rivlin' needs material.second_invariant_share",
        ),
    ],
)
def test_a_named_energy_with_a_contradicting_or_missing_key_is_one_clear_line(change, expected):
    with pytest.raises(ConfigError) as info:
        parse_scene(scene_dict(**change))
    assert "\n" not in str(info.value) and expected in str(info.value)


def test_every_energy_of_the_schema_has_a_solid():
    """One name in config.Energy, its keys in ENERGY_KEYS, one builder in problem.SOLIDS; and
    solid_of takes the energy, not the model, for every model."""
    import typing

    from aspiration.model.config import ENERGY_KEYS, Energy
    from aspiration.model.problem import SOLIDS, solid_of
    from forms.mooney_rivlin import MooneyRivlin
    from forms.neo_hookean import NeoHookean

    assert set(typing.get_args(Energy)) == set(ENERGY_KEYS) == set(SOLIDS)
    for model in MATERIAL_MODELS:
        neo = parse_scene(model_scene(model)).material
        mooney = parse_scene(model_scene(model, **MOONEY_RIVLIN)).material
        assert type(solid_of(neo, float)) is NeoHookean
        solid = solid_of(mooney, float)
        assert type(solid) is MooneyRivlin and solid.second_invariant_share == 0.3


def test_model_options_are_off_by_default():
    """(S4)'s volumetric energy and no cortical tension, unless a scene asks; the outer edge is
    rounded like the mouth (docs/model.md §2), and a scene may round it otherwise."""
    scene = parse_scene(scene_dict())
    assert scene.pipette.outer_corner_um == scene.pipette.corner_um and scene.material.volumetric == "quadratic"
    assert scene.material.cortical_tension_N_per_m == 0.0
    rounded = parse_scene(scene_dict(pipette__outer_corner_radius_um=0.5, material__volumetric="log"))
    assert rounded.pipette.outer_corner_um == 0.5 and rounded.material.volumetric == "log"


@pytest.mark.parametrize(("wall_um", "expected_um"), [(1.25, 0.375), (0.8, 0.188), (0.6, 0.047)])
def test_default_outer_rounding_is_capped_to_fit_the_end_face(wall_um, expected_um):
    """A thin wall leaves the outer edge what the mouth's rounding leaves of the end face."""
    scene = parse_scene(scene_dict(pipette__wall_thickness_um=wall_um))
    assert scene.pipette.outer_corner_um == pytest.approx(expected_um, abs=1e-3)


def test_missing_key_is_named():
    data = scene_dict()
    del data["material"]["youngs_modulus_Pa"]
    with pytest.raises(ConfigError, match=r"^material.youngs_modulus_Pa: required key is missing$"):
        parse_scene(data)


@pytest.mark.parametrize("bad", ["unknown", "nu", "small_cell", "string"])
def test_cli_rejects_bad_config_with_exit_2(tmp_path, capsys, bad):
    changes = {
        "unknown": {"cell__radius_um": 3.0},
        "nu": {"material__poissons_ratio": 0.7},
        "small_cell": {"cell__diameter_um": 4.0},
        "string": {"pipette__inner_diameter_um": "five"},
    }[bad]
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(scene_dict(**changes)))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("aspirate: error: ")
    assert not (tmp_path / "out").exists()


def test_check_accepts_example(capsys):
    assert main(["check", str(EXAMPLES / "elastic.yaml")]) == 0
    assert "ok" in capsys.readouterr().out


def test_unknown_commands_are_one_line(capsys):
    assert main(["fitt", "x.yaml"]) == EXIT_BAD_INPUT


def test_installed_console_script(tmp_path):
    """`aspirate` from pyproject's console script: exit 0 on a good scene, 2 and one line on a bad one."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    exe = Path(sys.executable).with_name("aspirate")
    exe = exe if exe.exists() else shutil.which("aspirate")
    assert exe, "the aspirate console script is not installed"
    good = subprocess.run([str(exe), "check", str(EXAMPLES / "elastic.yaml")], capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(scene_dict(material__poissons_ratio=0.7)))
    run = subprocess.run([str(exe), "run", str(bad)], capture_output=True, text=True)
    assert run.returncode == EXIT_BAD_INPUT
    assert run.stderr.strip().count("\n") == 0 and "poissons_ratio" in run.stderr


@pytest.mark.parametrize("example", sorted(p.name for p in EXAMPLES.glob("*.yaml")))
def test_every_example_passes_check(example, tmp_path):
    path = EXAMPLES / example
    if "base" in yaml.safe_load(path.read_text()):  # a sweep file: validates every scene it makes
        assert main(["sweep", str(path), "--check", "--out", str(tmp_path)]) == 0
    else:
        assert main(["check", str(path)]) == 0

"""Malformed scenes: `aspirate check` exits 2 with exactly one clear line that names the key.

Each file in tests/data/bad_configs is a full scene (examples/elastic.yaml or
examples/creep.yaml) with one thing wrong, described in its leading comment.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from aspiration.cli import EXIT_BAD_INPUT, main

pytestmark = pytest.mark.fast

BAD_CONFIGS = Path(__file__).resolve().parent / "data" / "bad_configs"

# file -> a substring the one error line must contain (the key path, and for some the hint)
EXPECTED = {
    "unknown_section.yaml": "plotting: unknown key",
    "typo_key.yaml": "mesh.elemnt: unknown key (did you mean 'element'?)",
    "nu_above_half.yaml": "material.poissons_ratio = 0.7: must be <= 0.5",
    "nu_negative.yaml": "material.poissons_ratio = -0.2: must be >= 0",
    "youngs_modulus_negative.yaml": "material.youngs_modulus_Pa = -480.0: must be > 0",
    "youngs_modulus_string.yaml": "material.youngs_modulus_Pa = '480 Pa': must be a number",
    "cell_smaller_than_pipette.yaml": "cell.diameter_um = 4 must exceed pipette.inner_diameter_um = 5",
    "corner_larger_than_wall.yaml": "pipette.corner_radius_um = 1.5 rounds 2.13 um of the end face, more than "
    "pipette.wall_thickness_um = 1.25",
    "zero_wall_thickness.yaml": "pipette.wall_thickness_um = 0.0: must be > 0",
    "empty_pressures.yaml": "loading.pressures_Pa = []: must not be empty",
    "pressure_below_tare.yaml": "loading.pressures_Pa[0] = 5 is below loading.tare_pressure_Pa = 10",
    "ramp_below_tare.yaml": "loading.protocol[2].ramp_to_Pa = 0 is below loading.tare_pressure_Pa = 10",
    "pressures_and_protocol.yaml": "give exactly one of loading.pressures_Pa (equilibria) or loading.protocol",
    "viscoelastic_without_relaxation_time.yaml": "material.relaxation_time_s: required key is missing",
    "mooney_rivlin_without_share.yaml": "material.energy = 'mooney-rivlin' needs material.second_invariant_share: "
    "add it",
    "share_on_neo_hookean.yaml": "material.second_invariant_share = 0.3 belongs to energy: mooney-rivlin, but "
    "material.energy = 'neo-hookean' (the default): remove it, or set material.energy: mooney-rivlin",
    "segment_neither_ramp_nor_hold.yaml": "loading.protocol[1]",
    "negative_hold.yaml": "loading.protocol[1].hold_s = -180.0: must be > 0",
    "negative_ramp_duration.yaml": "loading.protocol[0].over_s = -0.5: must be >= 0",
    "output_time_after_protocol.yaml": "output.times_s[1] = 400 is after the end of the protocol (301 s)",
    "unknown_element.yaml": "mesh.element = 'hexahedron': must be one of",
    "refinement_too_high.yaml": "mesh.refinement = 9: must be <= 5",
    "invalid_yaml.yaml": "not valid YAML",
    "top_level_list.yaml": "the top level must be a mapping",
    "missing_material.yaml": "material: required key is missing",
    "tension_crushes_cell.yaml": "material.cortical_tension_N_per_m = 0.003 crushes the 13.7 um cell",
    "tension_shrinks_cell_below_pipette.yaml": "material.cortical_tension_N_per_m = 0.0005 shrinks the cell to 4.63 um",
    "newton_rtol_one.yaml": "solver.newton.rtol = 1.0: must be < 1",
    "band_past_contact_margin.yaml": "mesh.mouth_band_over_Rp = 3 exceeds mesh.contact_margin_over_Rp = 2",
    "pressure_repeated.yaml": "loading.pressures_Pa[2] = 100 equals loading.pressures_Pa[1]",
    "pressure_equals_tare.yaml": "loading.pressures_Pa[0] = 10 equals loading.tare_pressure_Pa",
    "step_bounds_out_of_order.yaml": "solver.stepping.min_increment = 0.5 exceeds "
    "solver.stepping.initial_increment = 0.2",
    "seating_ladder_rising.yaml": "solver.seating.spring_E_per_Rp[1] = 10 is not below the rung before it (0.1)",
    "output_time_zero.yaml": "output.times_s[0] = 0: must be > 0",
    "least_squares_on_biphasic.yaml": "mesh.volume_least_squares_over_G = 10 weighs the u-p solid's volume "
    "constraint, and a biphasic cell has none",
}


def test_every_bad_config_has_an_expectation():
    on_disk = {p.name for p in BAD_CONFIGS.glob("*.yaml")}
    assert on_disk == set(EXPECTED)
    for path in BAD_CONFIGS.glob("*.yaml"):
        assert path.read_text().startswith("# Wrong: "), f"{path.name}: say what is wrong in a leading comment"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_config_gives_one_line_naming_the_key(name, capsys):
    path = BAD_CONFIGS / name
    assert main(["check", str(path)]) == EXIT_BAD_INPUT
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("aspirate: error:"), err
    assert EXPECTED[name] in lines[0], err
    assert "Traceback" not in err

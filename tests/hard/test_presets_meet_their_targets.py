"""The default preset meets 0.5% on the three examples (shortened), against the reference
preset (issue 6). Slow: part of make test-hard, not CI."""

from __future__ import annotations

import copy

import pytest
import yaml
from conftest import EXAMPLES

from aspiration.model.config import parse_scene
from aspiration.run import run_scene

SHORTENED = {  # example: (protocol or pressures, sample times)
    "elastic": ({"pressures_Pa": [50.0, 200.0, 362.0]}, None),
    "creep": ({"protocol": [{"ramp_to_Pa": 372.0, "over_s": 0.5}, {"hold_s": 30.0}]}, [0.5, 10.0, 30.5]),
    "biphasic": ({"protocol": [{"ramp_to_Pa": 372.0, "over_s": 0.5}, {"hold_s": 5.0}]}, [0.5, 1.0, 5.5]),
}


def lengths(example, accuracy, out):
    data = yaml.safe_load((EXAMPLES / f"{example}.yaml").read_text())
    loading, times = SHORTENED[example]
    data["loading"] = {"tare_pressure_Pa": data["loading"]["tare_pressure_Pa"], **copy.deepcopy(loading)}
    data["output"] = {"fields": False, **({"times_s": times} if times else {})}
    data["solver"] = {"accuracy": accuracy}
    result = run_scene(parse_scene(data), out)
    assert result.status == "completed", result.message
    return [s.length for s in result.requested[1:]]


@pytest.mark.hard
@pytest.mark.parametrize("example", sorted(SHORTENED))
def test_default_preset_is_within_half_a_percent_of_the_reference(example, tmp_path):
    default = lengths(example, "default", tmp_path / "default")
    reference = lengths(example, "reference", tmp_path / "reference")
    error = max(abs(a / b - 1) for a, b in zip(default, reference))
    print(f"\nPRESET {example}: default against reference {error:.2e}")
    assert error < 5e-3

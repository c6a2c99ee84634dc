"""The fast and default presets meet their targets (2% and 0.5%, presets.TARGETS) on the three
examples (shortened), against the reference preset. Slow: part of make test-hard, not CI."""

from __future__ import annotations

import copy
from functools import cache

import pytest
import yaml
from conftest import EXAMPLES

from aspiration.model.config import parse_scene
from aspiration.model.presets import TARGETS
from aspiration.run import run_scene

SHORTENED = {  # example: (protocol or pressures, sample times)
    "elastic": ({"pressures_Pa": [50.0, 200.0, 362.0]}, None),
    "creep": ({"protocol": [{"ramp_to_Pa": 372.0, "over_s": 0.5}, {"hold_s": 30.0}]}, [0.5, 10.0, 30.5]),
    "biphasic": ({"protocol": [{"ramp_to_Pa": 372.0, "over_s": 0.5}, {"hold_s": 5.0}]}, [0.5, 1.0, 5.5]),
}


@cache
def reference_lengths(example, out):
    return lengths(example, "reference", out)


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
@pytest.mark.parametrize("accuracy", ["fast", "default"])
@pytest.mark.parametrize("example", sorted(SHORTENED))
def test_a_preset_meets_its_target_against_the_reference(example, accuracy, tmp_path_factory):
    found = lengths(example, accuracy, tmp_path_factory.mktemp(accuracy))
    reference = reference_lengths(example, tmp_path_factory.mktemp("reference"))
    error = max(abs(a / b - 1) for a, b in zip(found, reference))
    print(f"\nPRESET {example}: {accuracy} against reference {error:.2e}")
    assert error < TARGETS[accuracy]

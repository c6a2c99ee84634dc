"""One pressure convention: what a user writes in a protocol and in pressures_Pa, and reads in
aspiration.csv, summary.json and the logs, is the total suction below the bath, written as a
round number."""

from __future__ import annotations

import csv
import json

import pytest
import yaml
from conftest import scene_dict

from aspiration.cli import EXIT_OK, main

COARSE = {"mesh__mouth_size_over_Rp": 0.1, "mesh__bulk_size_over_Rp": 0.8, "output__fields": False}
TARE, TOP = 10.0, 62.0  # 62 Pa in units of G (171.43 Pa) is not a float that comes back as 62 exactly


@pytest.fixture(scope="module")
def creep_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("convention")
    config = folder / "scene.yaml"
    config.write_text(
        yaml.safe_dump(
            scene_dict(
                **COARSE,
                material={
                    "model": "viscoelastic",
                    "youngs_modulus_Pa": 480.0,
                    "poissons_ratio": 0.4,
                    "beta": 1.0,
                    "relaxation_time_s": 1.0,
                },
                loading={
                    "tare_pressure_Pa": TARE,
                    "protocol": [
                        {"ramp_to_Pa": TOP, "over_s": 0.5},
                        {"hold_s": 1.0},
                        {"ramp_to_Pa": TARE, "over_s": 0.5},
                        {"hold_s": 5.0},
                    ],
                },
            )
        )
    )
    assert main(["-q", "run", str(config), "--out", str(folder / "out")]) == EXIT_OK
    rows = list(csv.DictReader((folder / "out" / "aspiration.csv").open()))
    return rows, json.loads((folder / "out" / "summary.json").read_text())


def test_protocol_pressures_are_the_total_suction_as_written(creep_run):
    rows, _ = creep_run
    requested = [r for r in rows if r["requested"] == "1"]
    assert [r["pressure_Pa"] for r in requested] == ["10", "62", "62", "10", "10"]  # tare, segment ends
    assert max(float(r["pressure_Pa"]) for r in rows) == TOP
    lengths = [float(r["length_over_Rp"]) for r in rows]
    assert abs(lengths[-1]) < 0.05 * max(lengths)  # released to the tare, the cell creeps back towards its tare shape


def test_summary_holds_round_numbers(creep_run):
    _, summary = creep_run
    assert [p["pressure_Pa"] for p in summary["requested_times"]] == [TOP, TOP, TARE, TARE]
    text = json.dumps(summary)
    assert "99999999" not in text and "00000001" not in text

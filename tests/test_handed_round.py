"""What a run writes can be handed round: plots with the requested states picked out, the run's
own parameters and reference curves, a stated and unclipped colour range, the displacement
from the tare, µm throughout, a sweep picture; fields.pvd as one ParaView dataset with every
array at every time (read back with VTK); and a run cut short that says so and keeps the
fields of the last state it finished."""

from __future__ import annotations

import csv
import json
import re

import matplotlib.text
import numpy as np
import pytest
import yaml
from conftest import scene_dict
from matplotlib.figure import Figure

import aspiration.post.plots as plots
from aspiration.cli import EXIT_FAILED, EXIT_OK, main
from aspiration.io.results import read_fields, read_results
from aspiration.model.config import parse_scene
from aspiration.model.half_space import (
    AVERAGE_CELL,
    WALL_FACTOR,
    sato_history_length_over_Rp,
    sato_length_over_Rp,
    standard_linear_solid,
)

COARSE = {"mesh__mouth_size_over_Rp": 0.1, "mesh__bulk_size_over_Rp": 0.8}
VISCOELASTIC = {
    "model": "viscoelastic",
    "youngs_modulus_Pa": 480.0,
    "poissons_ratio": 0.4,
    "beta": 1.0,
    "relaxation_time_s": 2.0,
}
PROTOCOL = {"tare_pressure_Pa": 10.0, "protocol": [{"ramp_to_Pa": 100.0, "over_s": 0.5}, {"hold_s": 3.0}]}


def _run(tmp_path, name, **changes) -> tuple[int, object]:
    config = tmp_path / f"{name}.yaml"
    config.write_text(yaml.safe_dump(scene_dict(**COARSE, **changes)))
    out = tmp_path / name
    return main(["-q", "run", str(config), "--out", str(out)]), out


@pytest.fixture(scope="module")
def creep(tmp_path_factory):
    code, out = _run(tmp_path_factory.mktemp("creep"), "creep", material=VISCOELASTIC, loading=PROTOCOL)
    assert code == EXIT_OK
    return out


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """The same creep, stopped by the state limit partway up the ramp: a run cut short."""
    code, out = _run(
        tmp_path_factory.mktemp("stopped"),
        "stopped",
        material=VISCOELASTIC,
        loading=PROTOCOL,
        solver={"stepping": {"max_states": 10}},
    )
    assert code == EXIT_FAILED
    return out


def _figures_drawn(monkeypatch) -> list[Figure]:
    saved = []
    original = Figure.savefig

    def keep(self, *args, **kwargs):
        saved.append(self)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    return saved


def _texts(figure: Figure) -> list[str]:
    return [t.get_text() for t in figure.findobj(matplotlib.text.Text) if t.get_text()]


# -- length.png ---------------------------------------------------------------------------------


def test_length_plot_marks_the_requested_states_on_a_thin_line(creep, monkeypatch):
    figures = _figures_drawn(monkeypatch)
    plots.plot_length(creep)
    ax = figures[-1].axes[0]
    rows = list(csv.DictReader((creep / "aspiration.csv").open()))
    requested = sum(r["requested"] == "1" for r in rows)
    by_label = {line.get_label(): line for line in ax.get_lines()}
    line, markers = by_label["finite elements"], by_label["requested states"]
    assert line.get_marker() in ("None", None, "") and line.get_linewidth() < 1.0
    assert len(line.get_xdata()) == len(rows) and len(markers.get_xdata()) == requested < len(rows)


def test_length_plot_title_and_reference_are_the_runs_own_material(creep, monkeypatch):
    figures = _figures_drawn(monkeypatch)
    plots.plot_length(creep)
    texts = " ".join(_texts(figures[-1]))
    assert "E = 480 Pa" in texts and "β = 1" in texts and "λ = 2 s" in texts and "tare 10 Pa" in texts
    sls = standard_linear_solid(480.0, 1.0, 2.0)
    assert f"Φ = {WALL_FACTOR:g}" in texts and f"k1 = {sls['k1_Pa']:.4g} Pa" in texts and "τ = 4 s" in texts


def test_sato_history_is_S1_for_a_step_and_recovers_after_a_release():
    t = np.array([0.5, 10.0, 100.0])
    step = sato_history_length_over_Rp(t, [0.0, 0.0], [10.0, 372.0], **AVERAGE_CELL)
    assert step == pytest.approx(sato_length_over_Rp(t, 362.0, **AVERAGE_CELL), rel=1e-12)
    released = sato_history_length_over_Rp(
        [2000.0], [0.0, 0.5, 180.5, 181.0], [10.0, 372.0, 372.0, 10.0], **AVERAGE_CELL
    )
    assert abs(released[0]) < 1e-9
    assert standard_linear_solid(360.0, 160.0 / 240.0, 33.0 * 240.0 / 400.0) == pytest.approx(AVERAGE_CELL)


def test_biphasic_time_axis_shows_the_drainage_with_both_limits(tmp_path, monkeypatch):
    material = {
        "model": "biphasic",
        "youngs_modulus_Pa": 480.0,
        "poissons_ratio": 0.4,
        "permeability_m4_per_Ns": 7.7e-15,
    }
    code, out = _run(
        tmp_path,
        "biphasic",
        material=material,
        output__fields=False,
        loading={"tare_pressure_Pa": 10.0, "protocol": [{"ramp_to_Pa": 100.0, "over_s": 0.2}, {"hold_s": 10.0}]},
    )
    assert code == EXIT_OK
    figures = _figures_drawn(monkeypatch)
    plots.plot_length(out)
    ax = figures[-1].axes[0]
    assert ax.get_xscale() == "symlog"
    scene = parse_scene(json.loads((out / "summary.json").read_text())["inputs"])
    drainage = scene.material.drainage_time_s(scene.pipette.inner_radius_um)
    assert 0.3 < drainage < 3.0  # about a second for this cell (docs/model.md §4)
    labels = [line.get_label() for line in ax.get_lines()]
    assert any("undrained" in label for label in labels) and any("drained: E = 480 Pa" in label for label in labels)


# -- shapes.png ---------------------------------------------------------------------------------


def test_colour_range_is_the_whole_range_and_stated_unless_clip(creep, monkeypatch):
    figures = _figures_drawn(monkeypatch)
    plan = plots.plan_shapes(creep)
    values = np.concatenate([p.values for p in plots.shape_panels(plan)])
    peak = np.nanmax(values)
    whole = plots._colour_scale(plots.shape_panels(plan), plan.fields.topology, plan.choice)
    assert whole.high == pytest.approx(peak) and whole.extend == "neither"
    plots.draw_shapes(plan, creep / "shapes.png")
    assert any(f"to {peak:.4g}" in text for text in _texts(figures[-1]))
    clipped = plots._colour_scale(plots.shape_panels(plan), plan.fields.topology, plan.choice, clip=True)
    if clipped.high < peak:  # a stress spot at the contact corner: --clip says what it did
        assert clipped.extend != "neither" and "--clip" in clipped.label


def test_displacement_is_coloured_from_the_tare(creep):
    plan = plots.plan_shapes(creep, "displacement_um")
    panels = plots.shape_panels(plan)
    assert np.nanmax(np.abs(panels[0].values)) < 1e-12  # the tare panel: no change from the tare
    assert np.nanmax(panels[-1].values) > 0.1  # um, the aspirated tip
    assert "from the tare" in plan.choice.label


def test_every_figure_writes_micrometres_one_way(creep, tmp_path, monkeypatch):
    figures = _figures_drawn(monkeypatch)
    assert main(["plot", str(creep), "--field", "displacement_um.z"]) == EXIT_OK
    plots.plot_sweep([("creep", creep)], tmp_path / "sweep.png")
    texts = [text for figure in figures for text in _texts(figure)]
    assert any("µm" in text for text in texts)
    assert not [text for text in texts if re.search(r"\bum\b", text)]


def test_the_sweep_picture_leaves_out_a_scene_still_running(creep, tmp_path):
    """A scene with states but no summary.json yet (another rank is still solving it)."""
    running = tmp_path / "running"
    running.mkdir()
    (running / "aspiration.csv").write_text((creep / "aspiration.csv").read_text())
    assert plots.plot_sweep([("creep", creep), ("running", running)], tmp_path / "sweep.png").exists()


# -- ParaView: fields.pvd -----------------------------------------------------------------------


def test_pvd_is_one_dataset_with_every_array_at_every_time(creep):
    import pyvista

    summary = json.loads((creep / "summary.json").read_text())
    reader = pyvista.PVDReader(str(creep / "fields.pvd"))
    assert reader.time_values == pytest.approx(summary["field_times"]) and len(reader.time_values) == 3
    arrays = {
        "displacement_um",
        "pressure_Pa",
        "contact_pressure_Pa",
        "cauchy_stress_Pa",
        "elastic_stress_Pa",
        "maxwell_stress_Pa",
    }
    rows = [r for r in csv.DictReader((creep / "aspiration.csv").open()) if r["requested"] == "1"]
    tips = []
    for t in reader.time_values:
        reader.set_active_time_value(t)
        blocks = reader.read()
        assert blocks.n_blocks == 1
        cell = blocks[0]
        assert arrays <= set(cell.point_data.keys())
        assert cell.points[:, 0].max() == pytest.approx(13.7 / 2, rel=1e-3)  # µm: Warp By Vector at scale 1
        on_axis = np.abs(cell.points[:, 0]) < 1e-9
        tip = np.argmax(np.where(on_axis, cell.points[:, 1], -np.inf))
        tips.append(cell.point_data["displacement_um"][tip, 1])
    assert tips[-1] - tips[0] == pytest.approx(float(rows[-1]["length_um"]), rel=1e-6)


# -- a run cut short ----------------------------------------------------------------------------


def test_a_run_cut_short_writes_its_last_state_and_says_so(stopped, monkeypatch):
    import pyvista

    rows = list(csv.DictReader((stopped / "aspiration.csv").open()))
    summary = json.loads((stopped / "summary.json").read_text())
    assert summary["status"] == "failed" and rows[-1]["requested"] == "0"
    last = float(rows[-1]["time_s"])
    assert summary["field_times"][-1] == pytest.approx(last)
    assert pyvista.PVDReader(str(stopped / "fields.pvd")).time_values[-1] == pytest.approx(last)
    assert read_fields(stopped, summary).times[-1] == pytest.approx(last)
    figures = _figures_drawn(monkeypatch)
    assert main(["plot", str(stopped)]) == EXIT_OK
    for figure in figures:  # length.png and shapes.png
        assert any(f"run failed at t = {last:g} s" in text for text in _texts(figure))


def test_an_equilibrium_run_cut_short_writes_its_last_state_at_k_plus_a_half(tmp_path):
    # far beyond what 10 states reach (dp/E 3): the run stops on the way, whichever way it stops
    code, out = _run(tmp_path, "elastic", loading__pressures_Pa=[60.0, 1440.0], solver={"stepping": {"max_states": 10}})
    assert code == EXIT_FAILED
    summary = json.loads((out / "summary.json").read_text())
    assert summary["field_times"] == [0.0, 1.0, 1.5]  # the tare, 60 Pa, then the last state on the way
    columns, _ = read_results(out)
    title = plots._state_title(1.5, *read_results(out))
    assert title.startswith(f"suction {columns['pressure_Pa'][-1]:g} Pa")  # the last row, not a requested one

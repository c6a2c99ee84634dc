"""The pure-Python controllers, in milliseconds: the load-step and time-step controllers
(aspiration.solver.stepping) and the seal placement (aspiration.solver.equilibrium.seal_for_arc)."""

from __future__ import annotations

import math

import pytest

from aspiration.model.config import SteppingSettings, TimeSteppingSettings
from aspiration.solver.equilibrium import seal_for_arc
from aspiration.solver.stepping import StepController, StepTooSmall, TimeController

pytestmark = pytest.mark.fast


def test_load_steps_grow_after_easy_solves_and_shrink_after_hard_ones():
    settings = SteppingSettings()
    c = StepController.start(settings)
    assert c.increment == settings.initial_increment
    c.succeeded(settings.target_iterations)
    assert c.increment == pytest.approx(settings.initial_increment * settings.growth)
    c.succeeded(settings.target_iterations + 1)  # a little over target: kept
    assert c.increment == pytest.approx(settings.initial_increment * settings.growth)
    c.succeeded(settings.target_iterations + 3)  # hard: shrunk, by at most a quarter
    assert c.increment == pytest.approx(settings.initial_increment * settings.growth * 0.75)


def test_a_load_step_never_passes_a_milestone_nor_leaves_a_sliver_before_it():
    c = StepController(SteppingSettings(max_increment=0.5), 0.3)
    assert c.propose(1.0) == pytest.approx(0.3)
    assert c.propose(-1.0) == pytest.approx(-0.3)  # unloading
    assert c.propose(0.1) == pytest.approx(0.1)  # stops on the milestone
    assert c.propose(0.33) == pytest.approx(0.33)  # 0.03 left after 0.3 is a sliver: take it all
    c.increment = 10.0
    assert c.propose(5.0) == pytest.approx(0.5)  # max_increment


def test_cutbacks_end_in_a_one_line_failure_below_the_minimum():
    settings = SteppingSettings(min_increment=1e-3)
    c = StepController.start(settings)
    tried = c.propose(1.0)
    c.failed(tried)
    assert c.increment == pytest.approx(tried * settings.cutback)
    with pytest.raises(StepTooSmall, match="below the minimum 0.001"):
        for _ in range(20):
            c.failed(c.increment)


def test_time_steps_follow_newton_and_the_error_monitors():
    c = TimeController(TimeSteppingSettings(), time_scale_s=10.0, target_iterations=8)
    c.restart()
    assert c.dt == pytest.approx(0.01 * 10.0)
    c.succeeded(3, [])
    assert c.dt == pytest.approx(0.15)  # easy: x1.5
    c.succeeded(3, [0.5])
    assert c.dt == pytest.approx(0.075)  # the error monitor wants half
    c.succeeded(3, [100.0])
    assert c.dt == pytest.approx(0.1125)  # growth capped at x1.5 by Newton, x2 by the monitor
    c.succeeded(12, [])
    assert c.dt == pytest.approx(0.1125 * 0.7)
    c.failed(0.2)
    assert c.dt == pytest.approx(0.1)


def test_a_time_step_respects_the_ramp_cap_the_maximum_and_the_milestone():
    c = TimeController(TimeSteppingSettings(max_over_time_scale=1.0), time_scale_s=2.0, target_iterations=8)
    c.restart(cap=0.05)
    assert c.dt == pytest.approx(0.02)  # 0.01 x 2 s, below the cap
    c.dt = 100.0
    assert c.propose(10.0) == pytest.approx(0.05)  # the ramp cap
    c.restart()
    c.dt = 100.0
    assert c.propose(10.0) == pytest.approx(2.0)  # the maximum, 1 relaxation time
    assert c.propose(2.2) == pytest.approx(2.2)  # no sliver before a segment end
    assert c.minimum == pytest.approx(1e-7 * 2.0)


def test_fixed_time_steps_return_after_a_cutback():
    c = TimeController(TimeSteppingSettings(fixed_step_s=0.5), time_scale_s=1.0, target_iterations=8)
    c.restart()
    assert c.propose(10.0) == 0.5 and c.propose(0.2) == 0.2
    c.failed(0.5)
    c.succeeded(20, [0.1])
    assert c.dt == 0.5


@pytest.mark.parametrize(
    ("arc", "angle", "expected"),
    [
        ((0.0, 0.5, 1.0), 0.5, 0.5),  # inside: stays
        ((0.0, 0.5, 1.0), 0.15, 0.15),  # inside, off-centre: stays (where it sits does not matter)
        ((0.0, 0.5, 1.0), 0.95, 0.5),  # band sticks out: to the centroid
        ((0.0, 0.05, 1.0), 1.5, 0.1),  # centroid near the edge: moved just enough for the band
        ((0.0, 0.97, 1.0), -1.0, 0.9),
        ((0.3, 0.35, 0.4), 1.0, 0.35),  # narrower than the band: centred on the arc
    ],
)
def test_the_seal_band_is_kept_inside_the_sealed_arc(arc, angle, expected):
    half = 0.1
    placed = seal_for_arc(arc, angle, half)
    assert placed == pytest.approx(expected)
    first, _, last = arc
    if last - first >= 2 * half:
        assert first - 1e-12 <= placed - half and placed + half <= last + 1e-12
    assert math.isfinite(placed)

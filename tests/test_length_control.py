"""Length control (aspiration.solver.length_control): the bordered Newton with L prescribed finds
the suction of the pressure-controlled equilibrium, and the continuation falls back on it.
The `mpi` tests also run under mpirun -n 2."""

from __future__ import annotations

from dataclasses import replace

import dolfinx_solver  # noqa: F401

import pytest
from conftest import QUICK, scene_dict

from aspiration.api import Simulation
from aspiration.model.config import parse_scene
from aspiration.solver import continuation, length_control
from aspiration.solver.driver import AspirationRun, RunFailed, State
from aspiration.solver.length_control import TipLength
from aspiration.solver.newton import NewtonReport


def _run(**sections) -> AspirationRun:
    sim = Simulation(parse_scene(scene_dict(**{**QUICK, **sections})))
    run = AspirationRun(sim.scene, sim.problem, sim.equilibrium, lambda state: None)
    run.seat()
    return run


@pytest.mark.mpi
@pytest.mark.parametrize("pressure_Pa", [60.0, 200.0, 400.0])
def test_the_length_of_an_equilibrium_gives_back_its_suction(pressure_Pa):
    """Solve to 0.8 and then 1.0 times a pressure; go back to the first state and prescribe the
    second's L: the bordered Newton converges to the second's suction (1e-7 relative) and L."""
    run = _run()
    continuation.continue_through(run, [0.8 * pressure_Pa])
    start = run.problem.w.x.array.copy(), float(run.problem.knobs.suction.value)
    continuation.continue_through(run, [pressure_Pa])
    reached = run.states[-1]
    run.problem.w.x.array[:] = start[0]
    run.problem.w.x.scatter_forward()
    run.problem.knobs.suction.value = start[1]
    border = TipLength(run.problem.knobs, run.eq.tip, run.tare_tip, target=reached.length)
    ok, reports = run.advance(lambda: None, border=border)
    assert ok, reports[-1].reason
    assert float(run.problem.knobs.suction.value) == pytest.approx(reached.suction, rel=1e-7)
    assert run.eq.tip() - run.tare_tip == pytest.approx(reached.length, abs=1e-9)


def test_a_failed_bordered_solve_restores_the_state_and_the_suction(monkeypatch):
    run = _run()
    before = run.problem.w.x.array.copy(), float(run.problem.knobs.suction.value)
    border = TipLength(run.problem.knobs, run.eq.tip, run.tare_tip, target=0.4)
    settings = run.eq.loading.settings
    monkeypatch.setattr(run.eq.loading, "settings", settings.model_copy(update={"max_iterations": 1}))
    ok, _ = run.advance(lambda: None, border=border)
    assert not ok
    assert (run.problem.w.x.array == before[0]).all()
    assert float(run.problem.knobs.suction.value) == before[1]


@pytest.mark.mpi
def test_where_pressure_control_gives_up_length_control_reaches_the_target(monkeypatch):
    """Pressure control made to fail above 100 Pa: the run still lands on 150 Pa, by steps in
    L and the secant onto the target, with the L of pressure control alone (1e-6), and the
    states it keeps have L rising."""
    alone = _run()
    continuation.continue_through(alone, [150.0])
    run = _run()
    held, solve, land = run.scales.stress(100.0), run.eq.solve, length_control._land
    landing = []

    def refuse_above_100_Pa(solver=None, *, seating=False, border=None):
        if border is None and not seating and not landing and float(run.problem.knobs.suction.value) > held:
            return False, [NewtonReport(False, 0, "refused by the test", (1.0,), 0.0)]
        return solve(solver, seating=seating, border=border)

    def flagged_land(*args):
        landing.append(True)
        return land(*args)

    monkeypatch.setattr(run.eq, "solve", refuse_above_100_Pa)
    monkeypatch.setattr(length_control, "_land", flagged_land)
    continuation.continue_through(run, [150.0])
    assert landing and run.states[-1].requested
    assert run.scales.to_Pa(run.states[-1].suction) == pytest.approx(150.0, rel=1e-12)
    assert run.states[-1].length == pytest.approx(alone.states[-1].length, rel=1e-6)
    assert any(not s.requested and s.suction > held for s in run.states)  # the steps in L
    assert all(b.length > a.length for a, b in zip(run.states, run.states[1:]))  # the secant's iterates are not kept


def test_a_suction_that_peaks_and_falls_is_reported_as_a_limit_point(monkeypatch):
    """The fallback's verdict, on a made-up suction along L: one that peaks and falls more than
    LIMIT_DROP is a limit point of the model, and the message gives the peak."""
    run = _run()
    continuation.continue_through(run, [100.0])
    record, peak, start = run.record, run.states[-1].suction, run.states[-1].length

    def falling(reports, requested):
        state = record(reports, requested)
        run.states[-1] = replace(state, suction=peak * (1 - (state.length - start)))
        return run.states[-1]

    monkeypatch.setattr(run, "record", falling)
    outcome = length_control.follow_length(run, run.scales.stress(500.0))
    assert not outcome.landed
    assert "a limit point of the model" in outcome.message and "peaks at dp = 100 Pa" in outcome.message


def test_length_control_that_gives_up_is_not_handed_the_same_stop_again(monkeypatch):
    """Length control that only steps back (it keeps one state just below) and gives up: pressure
    control, refused above 100 Pa, must not hand over again from each such state for ever (seen
    on quads as a trade of 0.2 Pa back and forth); it stops, with what length control found."""
    run = _run()
    continuation.continue_through(run, [100.0])
    held, solve = run.scales.stress(100.0), run.eq.solve
    knobs, calls = run.problem.knobs, []

    def refuse_above_100_Pa(solver=None, *, seating=False, border=None):
        if border is None and not seating and float(knobs.suction.value) > held * (1 + 1e-12):
            return False, [NewtonReport(False, 0, "refused by the test", (1.0,), 0.0)]
        return solve(solver, seating=seating, border=border)

    def steps_back_and_gives_up(run, target):
        calls.append(target)
        assert len(calls) <= 3, "handed over again and again"
        below = float(knobs.suction.value) * 0.99  # pressure control can come back up from there
        ok, reports = run.advance(lambda: setattr(knobs.suction, "value", below))
        assert ok
        run.record(reports, requested=False)
        return length_control.LengthOutcome(False, "; length control gave up (the test)")

    monkeypatch.setattr(run.eq, "solve", refuse_above_100_Pa)
    monkeypatch.setattr(continuation, "follow_length", steps_back_and_gives_up)
    with pytest.raises(RunFailed, match=r"below the minimum .*length control gave up \(the test\)"):
        continuation.continue_through(run, [150.0])
    assert len(calls) == 1


def _along_L(*points) -> list:
    """States at (L/Rp, suction) in order, as length control records them."""
    return [
        State(k, suction, length, 0, False, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0) for k, (length, suction) in enumerate(points)
    ]


@pytest.mark.fast
@pytest.mark.parametrize(
    "tail, limit",
    [
        ([(5.1, 590.0), (5.3, 585.0), (5.5, 580.0), (5.7, 570.0)], True),  # 3% down over 0.6 Rp of L
        ([(5.1, 590.0), (5.3, 599.0), (5.5, 592.0), (5.7, 597.0)], False),  # a sawtooth under the peak
        ([(5.1, 560.0), (5.2, 570.0), (5.3, 575.0)], False),  # 4% down, but over 0.3 Rp only
        ([(5.1, 470.0)], True),  # 22% below at once
    ],
)
def test_a_suction_that_stays_below_its_peak_on_average_over_half_an_Rp_of_L_is_past_a_limit_point(tail, limit):
    """E 260 Pa, nu 0.5, Dc/Dp 2 on a 2.5 Rp band: the suction peaks near 600 Pa at L/Rp 5 and
    falls 5-9% over the next Rp of L, with a sawtooth of about 2% (aspiration.mesh_check)."""
    states = _along_L((4.0, 560.0), (5.0, 600.0), *tail)
    peak = states[1]
    assert length_control.fell_past_peak(peak, states) is limit

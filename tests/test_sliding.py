"""The sliding correction (aspiration.solver.sliding): what it does to a trial step, and that it
changes the Newton path, not the equilibrium."""

from __future__ import annotations

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
from conftest import QUICK, scene_dict

from aspiration.api import Simulation
from aspiration.model.config import parse_scene
from aspiration.solver.sliding import SlidingCorrection


def _pressed_on_the_lip(**sections):
    """The quick scene solved to its one pressure: surface nodes pressed on the rounding."""
    simulation = Simulation(parse_scene(scene_dict(**{**QUICK, **sections})))
    solution = simulation.solve()
    assert solution.completed, solution.message
    return simulation, solution


def test_a_tangential_step_is_put_back_at_its_linearised_gap():
    """Sliding the pressed nodes a distance d along the wall tangent lifts them off the curved
    lip by O(d^2); corrected, the gap is the linearised one to O(d^4): at least 100x closer,
    and the uncorrected error falls at rate 2 with d."""
    simulation, _ = _pressed_on_the_lip()
    correction = SlidingCorrection(simulation.problem)
    w = simulation.problem.w
    start = w.x.array.copy()
    correction.begin()
    pressed = correction.gap0 < 0
    assert pressed.sum() >= 3
    tangent = np.column_stack([-correction.normal0[:, 1], correction.normal0[:, 0]])
    lift, left = [], []
    for d in (0.04, 0.02, 0.01):
        w.x.array[:] = start
        dofs = correction._dofs[pressed]
        w.x.array[dofs] += d * tangent[pressed]
        w.x.scatter_forward()
        lifted, _, _ = correction._sample()
        correction.apply()
        corrected, _, _ = correction._sample()
        lift.append(np.abs(lifted - correction.gap0)[pressed].max())  # linearised gap: unchanged
        left.append(np.abs(corrected - correction.gap0)[pressed].max())
    w.x.array[:] = start
    w.x.scatter_forward()
    rates = np.log2(np.array(lift[:-1]) / np.array(lift[1:]))
    assert np.all(rates > 1.8), rates
    assert all(c < 1e-2 * u for c, u in zip(left, lift)), (lift, left)


@pytest.mark.parametrize("pressures", [[60.0], [20.0, 40.0, 60.0]])
def test_the_equilibrium_does_not_depend_on_the_correction(pressures):
    """The same state with and without it, in one load step or three."""
    lengths = []
    for on in (True, False):
        _, solution = _pressed_on_the_lip(solver__contact__sliding_correction=on, loading__pressures_Pa=pressures)
        lengths.append(solution.states[-1].length)
    assert lengths[0] == pytest.approx(lengths[1], rel=1e-9)


def _shoving(by: float):
    """A correction that moves the pressed surface by `by` Rp radially after every trial step."""

    def shove(self) -> int:
        self.w.x.array[self._dofs[self._owned[:, 0], 0]] += by
        self.w.x.scatter_forward()
        return 0

    return shove


def test_a_solve_the_correction_cannot_converge_is_repeated_as_plain_newton(monkeypatch):
    """A correction that breaks every step: each solve fails with it, is repeated as plain
    damped Newton, and the run completes with plain Newton's L."""
    _, plain = _pressed_on_the_lip(solver__contact__sliding_correction=False)
    monkeypatch.setattr(SlidingCorrection, "apply", _shoving(0.3))  # throws the surface off the lip
    _, repeated = _pressed_on_the_lip()
    loading = [r for state in repeated.states[1:] for r in state.newton]
    assert loading and all(r.corrected_attempt is not None and not r.corrected_attempt.converged for r in loading)
    assert repeated.states[-1].length == pytest.approx(plain.states[-1].length, rel=1e-9)


def test_a_corrected_attempt_that_fails_gets_half_the_limit_and_the_plain_one_all_of_it(monkeypatch):
    """The correction converges fast or not at all; plain damped Newton may need the whole limit
    to carry a snap over the lip (aspiration.solver.newton.CORRECTED_SHARE)."""
    simulation, _ = _pressed_on_the_lip()
    monkeypatch.setattr(SlidingCorrection, "apply", _shoving(1e-3))  # keeps the residual from settling
    solver = simulation.equilibrium.loading
    solver.settings = solver.settings.model_copy(update={"max_iterations": 24})
    simulation.problem.knobs.suction.value *= 1.2
    report = solver.solve()
    assert report.converged, report.trace()
    assert report.corrected_attempt is not None
    assert report.corrected_attempt.reason == "no convergence in 12 iterations"
    assert report.iterations == 12 + len(report.damping)

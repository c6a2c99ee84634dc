"""Newton iterations that cannot go on. A failed LU factorisation is a failed Newton iteration,
and the next one factorises afresh; a step none of whose trials is admissible says what they broke.

PETSc's MUMPS interface keeps MUMPS's error code after a failed numeric factorisation and skips
every later one, so the next linear solve raised (INFOG(1) = -3) out of a run instead of being a
cut-back step. Found on E 260 Pa, nu 0.45, Dc/Dp 3, whose Jacobian is singular once in ~800."""

from __future__ import annotations

from conftest import QUICK, scene_dict

from aspiration.api import Simulation
from aspiration.model.config import parse_scene


def test_a_singular_jacobian_fails_one_attempt_and_the_next_factorises_afresh():
    simulation = Simulation(parse_scene(scene_dict(**QUICK)))
    solver = simulation.equilibrium.loading
    assemble, calls = solver.assemble_jacobian, []

    def singular_once():
        A = assemble()
        calls.append(1)
        if len(calls) == 1:  # the corrected attempt's first Jacobian: zero, MUMPS fails (INFOG(1) < 0)
            A.zeroEntries()
            A.assemble()
        return A

    solver.assemble_jacobian = singular_once
    simulation.problem.knobs.suction.value = 0.2
    report = solver.solve()
    assert report.corrected_attempt is not None
    assert report.corrected_attempt.reason == "the Jacobian could not be factorised"
    assert report.converged, report.trace()


class _Refusing:
    """A trial check that refuses every iterate."""

    requirement = "the cell on the glass"

    def start(self) -> None:
        pass

    def admits(self) -> bool:
        return False


def test_a_solve_whose_every_trial_the_check_refuses_says_so():
    """The failure names what the trials broke: here the check's requirement, not a NaN."""
    simulation = Simulation(parse_scene(scene_dict(**QUICK)))
    solver = simulation.equilibrium.loading
    solver.check = _Refusing()
    simulation.problem.knobs.suction.value = 0.2
    report = solver.solve()
    assert not report.converged
    assert report.reason == "no damped step keeps the cell on the glass"

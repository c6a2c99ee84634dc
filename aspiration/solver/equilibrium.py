"""One equilibrium at the current knobs: Newton, then the checks a converged state must pass.

- Lost contact: a cell under suction cannot float free. Only the glass holds it axially, so a
  Newton iterate without contact has a free rigid mode, and the next step jumps the cell about
  1 Rp out of the mouth, onto a spurious branch where the suction has no surface left to act on
  and every state is an equilibrium. A loading iterate that lifts the whole cell off is therefore
  damped back (`ContactKept`), and a loading solve that ends without contact failed.
- Folds: a state whose surface crosses itself (the lip tucks the surface layer under itself, a
  crease) has the cell passing through itself, which the model without self-contact cannot
  exclude otherwise: it failed too.
- The seal (forms.pressure_load): the suction acts on the free surface on the lumen side of the
  seal, and fades out where the cell is pressed on the glass harder than the suction pulls
  (`sealed_over_suction`): in that sealed arc the glass carries the whole normal traction. So
  the seal's band must lie in that arc, and then where does not matter (moving it changes L by
  less than 1e-12, docs/robustness.md). A state solved with the band outside is re-solved with
  the seal at the arc's centroid.
- Penetration: the penalty's penetration t h / (penalty_factor G) is reported per state in the
  CSV; above `solver.contact.max_penetration_over_Rp` the run warns once.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace

from aspiration.model.config import Scene
from aspiration.model.problem import AspirationProblem
from aspiration.solver.newton import Border, NewtonReport, NewtonSolver
from aspiration.solver.quantities import (
    ContactState,
    FluidOutflow,
    MaxStretch,
    SmallestVolumeRatio,
    SurfaceFolds,
    TipDisplacement,
    VolumeChange,
)
from aspiration.solver.residual_location import ResidualLocation
from aspiration.solver.sliding import SlidingCorrection

log = logging.getLogger("aspiration")

MAX_SEAL_RESOLVES = 4


def seal_for_arc(arc: tuple[float, float, float], angle: float, half_width: float) -> float:
    """Where the seal's band [angle - half_width, angle + half_width] belongs on a sealed arc
    (first, centroid, last): where it is if it lies inside; else at the centroid, moved just far
    enough for the band to fit; at the arc's middle if the arc is narrower than the band."""
    first, centroid, last = arc
    if first <= angle - half_width and angle + half_width <= last:
        return angle
    if last - first < 2 * half_width:
        return 0.5 * (first + last)
    return min(max(centroid, first + half_width), last - half_width)


class ContactKept:
    """Newton's trial check for loading solves: an iterate may not lift the whole cell off the
    glass if the attempt started on it (at a 10 Pa tare the few pressed points are in the contact
    law's soft onset, and a full step can lift them all). An admitted iterate touches, so only
    the attempt's start and the trials are sampled."""

    requirement = "the cell on the glass"

    def __init__(self, contact: ContactState):
        self.contact = contact
        self.touching = False

    def start(self) -> None:
        self.contact.update()
        self.touching = self.contact.touches()

    def admits(self) -> bool:
        if not self.touching:
            return True
        self.contact.update()
        return self.contact.touches()


class Equilibrium:
    """Solves for one equilibrium at the current knobs, with the acceptance checks above."""

    def __init__(self, problem: AspirationProblem, scene: Scene, jit_options: dict | None = None):
        self.problem = problem
        self.scene = scene
        sliding = SlidingCorrection(problem) if scene.solver.contact.sliding_correction else None
        locate = ResidualLocation(problem.W, problem.geometry.placement)

        self.contact = ContactState(problem)

        def newton(residual, prefix: str, settings=scene.solver.newton, check=None) -> NewtonSolver:
            return NewtonSolver(
                residual,
                problem.w,
                problem.bcs,
                prefix=prefix,
                settings=settings,
                linear_solver=scene.solver.linear_solver,
                jit_options=jit_options,
                correction=sliding,
                locate=locate,
                check=check,
            )

        self.loading = newton(problem.residual, "aspiration_load_", check=ContactKept(self.contact))
        rungs = scene.solver.newton.model_copy(update={"rtol": scene.solver.seating.rtol})
        self.seating = newton(problem.seating_residual, "aspiration_seat_", rungs)
        self.folds = SurfaceFolds(problem)
        self.tip = TipDisplacement(problem)
        self.volume = VolumeChange(problem)
        self.stretch = MaxStretch(problem)
        self.squeeze = SmallestVolumeRatio(problem)
        self.outflow = FluidOutflow(problem) if problem.fluid_outflow is not None else None
        self.max_penetration = scene.solver.contact.max_penetration_over_Rp
        self.sealed = scene.solver.contact.sealed_over_suction
        self.band = float(problem.contact.smoothing.value)
        self.warned: set[str] = set()  # what the runs on this equilibrium warned about once (a fit shares one)
        self.used_length = math.inf  # L/Rp up to which the caller reads the states: the mesh warnings keep to them

    def solve(
        self, solver: NewtonSolver | None = None, *, seating: bool = False, border: Border | None = None
    ) -> tuple[bool, list[NewtonReport]]:
        """Newton, then the contact and seal checks; False leaves the start state intact.
        While seating the cell may not touch yet, and the seal only shapes the path. With a
        border (aspiration.solver.length_control) the suction is solved for too."""
        solver = solver or self.loading
        problem = self.problem
        start = problem.w.x.array.copy()
        suction = float(problem.knobs.suction.value)
        seal = problem.knobs.seal_angle
        saved_seal = float(seal.value)
        reports: list[NewtonReport] = []
        for resolve in range(MAX_SEAL_RESOLVES + 1):
            report = solver.solve(border)
            reports.append(report)
            if not report.converged:
                break
            self.contact.update()
            arc = self.contact.arc()
            if arc is None and not seating:
                reports[-1] = replace(report, converged=False, reason="lost contact with the pipette")
                solver.reject()
                break
            if self.folds():
                reports[-1] = replace(report, converged=False, reason="the surface folds under the lip (a crease)")
                solver.reject()
                break
            settled = arc is None or seating or resolve == MAX_SEAL_RESOLVES
            sealed = self.contact.arc(self.sealed * float(problem.knobs.suction.value) + self.band)
            if settled or not self._move_seal(sealed or arc):
                if resolve == MAX_SEAL_RESOLVES:  # an arc narrower than the band: its edges only
                    log.debug(
                        "the seal did not settle on the sealed arc; kept at %.2f deg", math.degrees(float(seal.value))
                    )
                return True, reports
            log.debug("re-solving with the seal at %.2f deg", math.degrees(float(seal.value)))
        problem.w.x.array[:] = start
        problem.w.x.scatter_forward()
        seal.value = saved_seal
        problem.knobs.suction.value = suction
        return False, reports

    def _move_seal(self, arc: tuple[float, float, float]) -> bool:
        """If the seal band the state was solved with is not inside the arc, move the seal to the
        arc's centroid (band inside; an arc narrower than the band gets it centred): True if moved."""
        knobs = self.problem.knobs
        used = float(knobs.seal_angle.value)
        new = seal_for_arc(arc, used, float(knobs.seal_half_width.value))
        knobs.seal_angle.value = new
        return abs(new - used) > 1e-6

    def seal_radius(self) -> float:
        """Radius of the seal's point on the glass: where its ray from the mouth rounding's centre
        meets the wall (seal angles are measured from 225 deg)."""
        wall = self.problem.geometry.wall
        angle = math.radians(225.0) + float(self.problem.knobs.seal_angle.value)
        return wall.ray_hit(wall.mouth.centre, angle)[0]

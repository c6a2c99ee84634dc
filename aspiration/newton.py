"""PETSc SNES Newton around a dolfinx NonlinearProblem, with the checks dolfinx leaves to us.

dolfinx's `NonlinearProblem.solve` does not raise on failure and leaves the failed iterate in
the solution: `NewtonSolver.solve` reports the outcome and restores the starting state.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

import dolfinx_solver  # noqa: F401
from dolfinx import fem
from dolfinx.fem.petsc import NonlinearProblem
from petsc4py import PETSc

from aspiration.config import NewtonSettings

_REASONS = {v: k for k, v in vars(PETSc.SNES.ConvergedReason).items() if isinstance(v, int)}


@dataclass(frozen=True)
class NewtonReport:
    converged: bool
    iterations: int
    reason: str
    residual_norms: tuple[float, ...]
    seconds: float

    @property
    def contraction(self) -> tuple[float, ...]:
        """r_{k+1} / r_k^2: bounded near the solution when convergence is quadratic."""
        r = self.residual_norms
        return tuple(r[k + 1] / r[k] ** 2 for k in range(len(r) - 1) if r[k] > 0)


@dataclass
class SolverStats:
    solves: int = 0
    failures: int = 0
    iterations: int = 0
    seconds: float = 0.0
    reports: list[NewtonReport] = field(default_factory=list, repr=False)


def petsc_options(settings: NewtonSettings, linear_solver: str) -> dict:
    return {
        "snes_type": "newtonls",
        "snes_linesearch_type": settings.line_search,
        "snes_rtol": settings.rtol,
        "snes_atol": settings.atol,
        "snes_stol": 0.0,  # converge on the residual, never on a small step
        "snes_max_it": settings.max_iterations,
        "snes_divergence_tolerance": 1e8,
        "ksp_type": "preonly",
        "pc_type": "lu",
        "pc_factor_mat_solver_type": linear_solver,
        "ksp_error_if_not_converged": False,
        # MUMPS's automatic scaling costs 8% of a run here and changes nothing: the system is
        # nondimensional (lengths by Rp, stresses by G)
        **({"mat_mumps_icntl_8": 0} if linear_solver == "mumps" else {}),
    }


class NewtonSolver:
    """One compiled residual/Jacobian pair and its SNES, built once and reused every step."""

    def __init__(self, residual, w: fem.Function, bcs, *, prefix: str, settings: NewtonSettings,
                 linear_solver: str = "mumps", jit_options: dict | None = None):
        self.w = w
        self.problem = NonlinearProblem(
            residual, w, bcs=bcs, petsc_options_prefix=prefix,
            petsc_options=petsc_options(settings, linear_solver), jit_options=jit_options,
            form_compiler_options={"scalar_type": PETSc.ScalarType},
        )
        self.stats = SolverStats()

    @property
    def snes(self) -> PETSc.SNES:
        return self.problem.solver

    def solve(self) -> NewtonReport:
        start = self.w.x.array.copy()
        snes = self.snes
        snes.setConvergenceHistory(reset=True)
        t0 = time.perf_counter()
        self.problem.solve()
        seconds = time.perf_counter() - t0
        reason = snes.getConvergedReason()
        history = snes.getConvergenceHistory()[0]
        report = NewtonReport(
            converged=reason > 0 and bool(np.all(np.isfinite(self.w.x.array))),
            iterations=snes.getIterationNumber(),
            reason=_REASONS.get(reason, str(reason)),
            residual_norms=tuple(float(r) for r in history),
            seconds=seconds,
        )
        if not report.converged:
            self.w.x.array[:] = start
            self.w.x.scatter_forward()
        self._record(report)
        return report

    def reject(self) -> None:
        """Count the last solve as failed: it converged to a state the caller cannot accept."""
        self.stats.failures += 1

    def _record(self, report: NewtonReport) -> None:
        s = self.stats
        s.solves += 1
        s.failures += not report.converged
        s.iterations += report.iterations
        s.seconds += report.seconds
        s.reports.append(report)

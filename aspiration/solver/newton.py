"""Damped Newton for one compiled residual, with a direct LU (MUMPS by default) and the checks
dolfinx leaves to us.

Each iteration assembles the residual and its exact (semismooth where the contact law has a
kink) Jacobian, factorises it and steps. The step is damped, not the state rejected, when the
full step is not admissible:
- an iterate whose residual is not finite (an element turned inside out: J <= 0 makes the
  neo-Hookean stress NaN) is halved back toward the last iterate;
- an iterate whose residual grew more than `RESIDUAL_GROWTH` times is halved too, down to
  `MIN_DAMPING`, below which the damped step is taken anyway (contact active sets can need a
  step through a worse residual, and a line search that insists on descent stalls there).
A step correction (aspiration.solver.sliding) adjusts each trial iterate before its residual is
measured; a solve that does not converge with it within `CORRECTED_SHARE` of the iteration limit
is repeated from its start without it, with the whole limit.
A `Border` makes the load parameter one more unknown, fixed by one more equation on the state
(aspiration.solver.length_control prescribes L and finds the suction): each iteration solves the
bordered system by block elimination with the same factorisation, and the residual norm is
taken with the border equation's. A solve that cannot go on (factorisation failed, no
admissible damping, the iteration limit) restores the starting state and says why;
`NewtonReport.trace` has every iterate's residual and damping for the -v log.

Dirichlet conditions: a solve that starts off them (a displacement-controlled solve starts off
its new boundary values) lifts the residual, so that the first step moves the whole body and
not just the constrained layer. A solve that starts on them (every continuation step of a scene
with the homogeneous axis condition) stays on them, the lifting would add zero, and it is
skipped; the check is made once per solve.
"""

from __future__ import annotations

import functools
import hashlib
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

import dolfinx_solver  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI
from petsc4py import PETSc

from aspiration.model.config import NewtonSettings
from aspiration.solver.allocator import steady_allocator

# PETSc log events around our own assembly (make bench reads them with PCSetUp and KSPSolve)
RESIDUAL_EVENT, JACOBIAN_EVENT = PETSc.Log.Event("NewtonResidual"), PETSc.Log.Event("NewtonJacobian")

RESIDUAL_GROWTH = 2.0  # a trial iterate may raise the residual norm by at most this factor...
MIN_DAMPING = 1.0 / 16  # ...unless the step is already damped this far
MAX_HALVINGS = 10  # below 2^-10 of the Newton step there is nothing left to try
CYCLE_TOLERANCE = 1e-2  # |r_k - r_(k-2)| below this fraction of r_k: Newton is cycling
# The corrected attempt converges within about 30 iterations or not at all; plain damped Newton
# carries a snap of the contact (a surface element passing the lip) through in 20-50. So the
# corrected attempt gets this share of the iteration limit and the plain one all of it.
CORRECTED_SHARE = 0.5


BORDER_STEP = 1e-7  # the central difference of the residual in the load parameter (it is smooth in it)


class Border(Protocol):
    """The load parameter as an unknown, and the scalar equation that fixes it instead."""

    def value(self) -> float: ...  # the load parameter now

    def set(self, value: float) -> None: ...

    def gap(self) -> float: ...  # the border equation's residual at the current state (collective)

    def row(self, v: np.ndarray) -> float: ...  # the equation's gradient applied to owned dofs (collective)


class StepCorrection(Protocol):
    """Adjusts a trial iterate after the Newton step (aspiration.solver.sliding)."""

    def begin(self) -> None: ...  # the iterate the step starts from

    def apply(self) -> int: ...  # correct the trial iterate in place


class TrialCheck(Protocol):
    """Whether a trial iterate may be taken at all (collective). It is asked only about a trial
    that passes the residual's tests, and one it admits is the next iterate."""

    requirement: str  # what it keeps, for the failure reason

    def start(self) -> None: ...  # the iterate an attempt starts from

    def admits(self) -> bool: ...  # the trial iterate now in w


@dataclass(frozen=True)
class NewtonReport:
    converged: bool
    iterations: int
    reason: str
    residual_norms: tuple[float, ...]
    seconds: float
    damping: tuple[float, ...] = ()  # the step length taken at each iteration
    corrected_attempt: NewtonReport | None = None  # the failed attempt with the step correction, if any
    largest_residual: str = ""  # a failed solve: where its last residual is largest (ResidualLocation)

    def trace(self) -> str:
        """One line per iterate: residual norm and the damping that led to it."""
        steps = (1.0, *self.damping)
        trace = "; ".join(f"{k}: {r:.3e} (x{a:g})" for k, (r, a) in enumerate(zip(self.residual_norms, steps)))
        if self.largest_residual:
            trace += f"; {self.largest_residual}"
        if self.corrected_attempt is None:
            return trace
        first = self.corrected_attempt
        return f"with the sliding correction ({first.reason}): {first.trace()}; then plain: {trace}"


@dataclass
class SolverStats:
    solves: int = 0
    failures: int = 0
    iterations: int = 0
    seconds: float = 0.0
    reports: list[NewtonReport] = field(default_factory=list, repr=False)


class NewtonSolver:
    """One compiled residual/Jacobian pair, its matrix and LU solver, built once and reused."""

    def __init__(
        self,
        residual,
        w: fem.Function,
        bcs,
        *,
        prefix: str,
        settings: NewtonSettings,
        linear_solver: str = "mumps",
        jit_options: dict | None = None,
        correction: StepCorrection | None = None,
        locate: Callable[[np.ndarray], str] | None = None,
        check: TrialCheck | None = None,
    ):
        self.w, self.bcs, self.settings = w, list(bcs), settings
        self.correction = correction
        self.check = check
        self.locate = locate  # names where a failed solve's residual is largest (collective)
        options, jit_options = {"scalar_type": PETSc.ScalarType}, kernel_jit_options(jit_options)
        self.residual_form = fem.form(residual, form_compiler_options=options, jit_options=jit_options)
        jacobian = ufl.derivative(residual, w, ufl.TrialFunction(w.function_space))
        self.jacobian_form = fem.form(jacobian, form_compiler_options=options, jit_options=jit_options)
        self.A = fem_petsc.create_matrix(self.jacobian_form)
        self.b = fem_petsc.create_vector(w.function_space)
        self.dx = self.A.createVecRight()
        self._column, self._along = self.b.duplicate(), self.A.createVecRight()  # a border's extra solve
        self._lu = (prefix, linear_solver)
        self.ksp = _lu_solver(self.A, prefix, linear_solver)
        self.stats = SolverStats()
        self._lift = bool(self.bcs)  # whether this solve started off the Dirichlet conditions

    def residual_norm(self) -> float:
        """Assemble the residual at the current state into b; its 2-norm (NaN if not finite)."""
        b, x = self.b, self.w.x.petsc_vec
        RESIDUAL_EVENT.begin()
        with b.localForm() as local:
            local.set(0.0)
        fem_petsc.assemble_vector(b, self.residual_form)
        if self._lift:
            fem_petsc.apply_lifting(b, [self.jacobian_form], bcs=[self.bcs], x0=[x], alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(b, self.bcs, x0=x, alpha=-1.0)
        RESIDUAL_EVENT.end()
        norm = b.norm()
        return norm if np.isfinite(norm) else float("nan")

    def _merit(self, border: Border | None) -> float:
        norm = self.residual_norm()
        return norm if border is None else float(np.hypot(norm, border.gap()))

    def _load_column(self, border: Border) -> np.ndarray:
        """dR/d(load parameter) at the current state, owned entries; leaves b as it found it."""
        residual = self.b.array_r.copy()
        load = border.value()
        h = BORDER_STEP * max(1.0, abs(load))
        border.set(load + h)
        self.residual_norm()
        column = self.b.array_r.copy()
        border.set(load - h)
        self.residual_norm()
        column = (column - self.b.array_r) / (2 * h)
        border.set(load)
        self.b.array_w[:] = residual
        return column

    def _violates_bcs(self) -> bool:
        if not self.bcs:
            return False
        gap = np.zeros_like(self.w.x.array)
        for bc in self.bcs:
            bc.set(gap, x0=self.w.x.array)
        return self.w.function_space.mesh.comm.allreduce(bool(np.any(gap != 0.0)), op=MPI.LOR)

    def assemble_jacobian(self) -> PETSc.Mat:
        """The Jacobian at the current state, in A (the Dirichlet rows set to the identity)."""
        JACOBIAN_EVENT.begin()
        self.A.zeroEntries()
        fem_petsc.assemble_matrix(self.A, self.jacobian_form, bcs=self.bcs, diag=1.0)
        self.A.assemble()
        JACOBIAN_EVENT.end()
        return self.A

    def _factorise(self) -> bool:
        self.assemble_jacobian()
        self.ksp.setOperators(self.A)
        try:
            self.ksp.setUp()
            failed = self.ksp.getPC().getFailedReason() != 0
        except PETSc.Error:
            failed = True
        if failed:
            # PETSc's MUMPS interface skips every later numeric factorisation once one has failed
            # (INFOG(1) < 0 stays set), and the next solve then raises: start from a fresh solver
            self.ksp.destroy()
            self.ksp = _lu_solver(self.A, *self._lu)
        return not failed

    def solve(self, border: Border | None = None) -> NewtonReport:
        t0 = time.perf_counter()
        w = self.w
        start = w.x.array.copy(), None if border is None else border.value()
        self._lift = self._violates_bcs()
        report = self._iterate(self.correction, border)
        if not report.converged and self.correction is not None:
            # the correction accelerates; where it does not converge, plain damped Newton may
            self._restore(start, border)
            plain = self._iterate(None, border)
            report = replace(plain, iterations=report.iterations + plain.iterations, corrected_attempt=report)
        if not report.converged:
            self._restore(start, border)
        report = replace(report, seconds=time.perf_counter() - t0)
        self._record(report)
        return report

    def _iterate(self, correction: StepCorrection | None, border: Border | None = None) -> NewtonReport:
        s = self.settings
        norms = [self._merit(border)]
        damping: list[float] = []

        def stop(converged: bool, reason: str) -> NewtonReport:
            where = "" if converged or self.locate is None else self.locate(self.b.array_r)
            steps = tuple(damping)
            return NewtonReport(converged, len(damping), reason, tuple(norms), 0.0, steps, largest_residual=where)

        if not np.isfinite(norms[0]):
            return stop(False, "the starting state has a non-finite residual")
        if self.check is not None:
            self.check.start()
        tolerance = max(s.rtol * norms[0], s.atol)
        cap = s.max_iterations if correction is None else max(1, int(s.max_iterations * CORRECTED_SHARE))
        while True:
            if norms[-1] <= tolerance and (damping or norms[0] <= s.atol):
                return stop(True, "residual below tolerance")
            if len(damping) == cap:
                return stop(False, f"no convergence in {cap} iterations")
            column = None if border is None else self._load_column(border)
            if not self._factorise():
                return stop(False, "the Jacobian could not be factorised")
            self.ksp.solve(self.b, self.dx)
            load_step = 0.0 if border is None else self._border_step(border, column)
            # a 2-cycle (the residual back where it was two iterations ago: an active set or a
            # fade flipping) is broken by starting this step at half length
            cycling = len(norms) >= 3 and abs(norms[-1] - norms[-3]) <= CYCLE_TOLERANCE * norms[-1]
            step = self._damped_step(norms[-1], 0.5 if cycling else 1.0, correction, border, load_step)
            if isinstance(step, str):
                return stop(False, f"no damped step keeps {step}")
            norms.append(step[1])
            damping.append(step[0])

    def _border_step(self, border: Border, column: np.ndarray) -> float:
        """Block elimination of [J c; r^T 0] [dw; dl] = -[R; gap]: with a = J^-1 R and
        y = J^-1 c, dl = (gap - r.a) / (r.y) and dw = -(a + y dl). Leaves -dw in dx, returns dl."""
        owned = self.w.x.index_map.size_local * self.w.x.block_size
        self._column.array_w[:] = column
        self.ksp.solve(self._column, self._along)
        a, y = self.dx.array_r[:owned], self._along.array_r[:owned]
        load_step = (border.gap() - border.row(a)) / border.row(y)
        self.dx.array_w[:owned] = a + y * load_step
        return load_step

    def _damped_step(
        self,
        norm: float,
        alpha: float = 1.0,
        correction: StepCorrection | None = None,
        border: Border | None = None,
        load_step: float = 0.0,
    ) -> tuple[float, float] | str:
        """Step w -= alpha dx (then corrected), and the load parameter by alpha load_step, with the
        largest admissible alpha from the one given; returns (alpha, new norm), or, if no alpha
        is admissible, what the trials broke."""
        w = self.w
        before = w.x.array.copy()
        load = None if border is None else border.value()
        owned = w.x.index_map.size_local * w.x.block_size
        step = self.dx.array_r[:owned]
        if correction is not None:
            correction.begin()
        broken: dict[str, None] = {}  # what refused trials broke, in order
        for _ in range(MAX_HALVINGS + 1):
            w.x.array[:owned] = before[:owned] - alpha * step
            w.x.scatter_forward()
            if border is not None:
                border.set(load + alpha * load_step)
            if correction is not None:
                correction.apply()
            trial = self._merit(border)
            if np.isfinite(trial) and (trial <= RESIDUAL_GROWTH * norm or alpha <= MIN_DAMPING):
                if self.check is None or self.check.admits():
                    return alpha, trial
                broken[self.check.requirement] = None
            elif not np.isfinite(trial):
                broken["the residual finite"] = None
            alpha *= 0.5
        self._restore((before, load), border)
        return " and ".join(broken)

    def _restore(self, start: tuple[np.ndarray, float | None], border: Border | None = None) -> None:
        values, load = start
        self.w.x.array[:] = values
        self.w.x.scatter_forward()
        if border is not None and load is not None:
            border.set(load)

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


def kernel_jit_options(jit_options: dict | None = None) -> dict:
    """JIT options for the residual and Jacobian kernels, a third of an iteration: optimised for
    this CPU, with sums reassociated so that they vectorise. Not -ffast-math: its finite-math
    assumption would hide the NaN by which an inverted element rejects a trial iterate. Code for
    this CPU must not be loaded on another one sharing the cache (a cluster's home directory), so
    the CPU's name goes into the flags and with them into the cache key. The caller's options win."""
    flags = ["-O3", "-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math"]
    if platform.machine().lower() in ("x86_64", "amd64"):
        flags += ["-march=native", f"-DASPIRATION_CPU={_cpu_tag()}"]
    return {"cffi_extra_compile_args": flags, **(jit_options or {})}


@functools.cache
def _cpu_tag() -> str:
    """A short hash of this CPU's model and instruction sets."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        text = platform.processor()
    described = {line for line in text.splitlines() if line.partition(":")[0].strip() in ("model name", "flags")}
    return hashlib.sha1("\n".join(sorted(described)).encode()).hexdigest()[:12]


def _lu_solver(A: PETSc.Mat, prefix: str, linear_solver: str) -> PETSc.KSP:
    steady_allocator()
    ksp = PETSc.KSP().create(A.comm)
    ksp.setOptionsPrefix(prefix)
    ksp.setType("preonly")
    ksp.setOperators(A)
    pc = ksp.getPC()
    pc.setType("lu")
    pc.setFactorSolverType(linear_solver)
    ksp.setFromOptions()
    if linear_solver == "mumps":
        # MUMPS's automatic scaling costs 8% of a run and changes nothing: the system is nondimensional
        pc.setFactorSetUpSolverType()
        pc.getFactorMatrix().setMumpsIcntl(8, 0)
    ksp.setErrorIfNotConverged(False)
    return ksp


def newton_effort(reports: list[NewtonReport]) -> int:
    """What the step controllers compare with their target: the iterations of the hardest single
    Newton solve of the step (a seal re-solve restarts next to the solution)."""
    return max((r.iterations for r in reports), default=0)

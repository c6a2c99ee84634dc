"""Is a converged equilibrium stable under the prescribed suction? The inertia of the tangent.

The mixed (u, p) tangent of a hyperelastic cell has the saddle-point form [[A, B^T], [B, -C]],
with C the pressure mass over kappa (zero at nu = 0.5). Where A is positive on the displacements
that keep the constraint B u = C p, the tangent has exactly as many negative eigenvalues as the
pressure has degrees of freedom (Sylvester's law of inertia, through the Schur complement). A
state with more is past a limit point or a bifurcation of the discrete model: under a prescribed
suction some displacement lowers the energy without bound or onto another branch (the small
cell drawn into the pipette beyond its peak suction, docs/robustness.md).

The count comes from MUMPS's LDL^T factorisation of the symmetrised tangent (its number of
negative pivots is the number of negative eigenvalues). The tangent is symmetric but for the
suction's follower load and the contact's corner terms: on the envelope's cells (A - A^T) is
0.03-1% of A in norm. Only an elastic scene's tangent has this meaning: a viscoelastic or
biphasic step's tangent is that of a time-discretised update.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from petsc4py import PETSc

from aspiration.solver.newton import NewtonSolver

MUMPS_NEGATIVE_PIVOTS = 12  # INFOG(12): negative pivots of a symmetric factorisation, its inertia
MUMPS_SEQUENTIAL_ROOT = 13  # ICNTL(13) = 1: the root front factorised without ScaLAPACK, whose pivots go uncounted


@dataclass
class TangentInertia:
    """The unstable modes of the tangent at the solver's current state (collective)."""

    solver: NewtonSolver

    @cached_property
    def pressure_dofs(self) -> int:
        """Over all ranks: the mixed space is (u, p)."""
        pressure, _ = self.solver.w.function_space.sub(1).collapse()
        return pressure.dofmap.index_map.size_global

    def unstable_modes(self) -> int | None:
        """Negative eigenvalues of the symmetrised tangent beyond the pressure's count; None if
        the factorisation failed (a singular tangent: the state is on its stability limit)."""
        A = self.solver.assemble_jacobian()
        transposed = A.copy().transpose()
        symmetric = A.copy()
        symmetric.axpy(1.0, transposed)
        symmetric.scale(0.5)
        transposed.destroy()
        symmetric.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        ksp = PETSc.KSP().create(A.comm)
        try:
            ksp.setType("preonly")
            ksp.setOperators(symmetric)
            pc = ksp.getPC()
            pc.setType("cholesky")  # MUMPS's symmetric indefinite LDL^T, as the matrix is not flagged SPD
            pc.setFactorSolverType("mumps")
            pc.setFactorSetUpSolverType()
            pc.getFactorMatrix().setMumpsIcntl(MUMPS_SEQUENTIAL_ROOT, 1)
            try:
                ksp.setUp()
            except PETSc.Error:
                return None
            if pc.getFailedReason() != 0:
                return None
            return pc.getFactorMatrix().getMumpsInfog(MUMPS_NEGATIVE_PIVOTS) - self.pressure_dofs
        finally:
            ksp.destroy()
            symmetric.destroy()

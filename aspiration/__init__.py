"""aspiration: large-deformation finite-element model of micropipette aspiration of cells."""

import dolfinx_solver  # noqa: F401  (sets up the MPI/PETSc libraries; must precede dolfinx)

__version__ = "0.1.0"

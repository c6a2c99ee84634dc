"""aspiration: large-deformation finite-element model of micropipette aspiration of cells.

The Python API (aspiration.api): `solve(scene)` returns a `Solution`; `load_scene(path)` and
`parse_scene(mapping)` make a validated `Scene`. They load FEniCSx on first use, so that
`aspirate --version` and config checks stay fast.
"""

import dolfinx_solver  # noqa: F401  (sets up the MPI/PETSc libraries; must precede dolfinx)

__version__ = "0.1.0"

_API = {
    "solve": "aspiration.api",
    "Simulation": "aspiration.api",
    "Solution": "aspiration.api",
    "StopSolve": "aspiration.api",
    "State": "aspiration.api",
    "Scene": "aspiration.model.config",
    "load_scene": "aspiration.model.config",
    "parse_scene": "aspiration.model.config",
    "ConfigError": "aspiration.model.config",
}
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        import importlib

        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'aspiration' has no attribute {name!r}")

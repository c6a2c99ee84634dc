"""Results written as the run goes: aspiration.csv row by row, fields.xdmf state by state,
summary.json at the end (and on failure). A run that stops keeps everything it finished."""

from __future__ import annotations

import csv
import json
import math
import platform
from dataclasses import dataclass
from pathlib import Path

from mpi4py import MPI

import dolfinx_solver  # noqa: F401
import dolfinx
from dolfinx import fem
from dolfinx.io import XDMFFile

CSV_COLUMNS = (
    "step", "time_s", "pressure_Pa", "length_um", "length_over_Rp", "newton_iterations",
    "requested", "penetration_over_Rp", "seal_radius_um", "volume_change", "max_stretch",
    "fluid_outflow_um3_per_s", "fluid_expelled_um3",
)


class CsvLog:
    """One row per converged state, flushed at once (rank 0 writes)."""

    def __init__(self, path: Path, comm: MPI.Comm):
        self._file = open(path, "w", newline="") if comm.rank == 0 else None  # noqa: SIM115
        self._writer = csv.DictWriter(self._file, CSV_COLUMNS) if self._file else None
        if self._writer:
            self._writer.writeheader()
            self._file.flush()

    def write(self, row: dict) -> None:
        if self._writer:
            self._writer.writerow({k: _fmt(row.get(k)) for k in CSV_COLUMNS})
            self._file.flush()

    def close(self) -> None:
        if self._file:
            self._file.close()


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


@dataclass
class OutputField:
    """A named, unit-scaled copy of a nodal function for the writer."""

    function: fem.Function
    source: object  # a Function or Expression to interpolate from
    scale: float

    def refresh(self) -> None:
        self.function.interpolate(self.source)
        self.function.x.array[:] *= self.scale


class FieldLog:
    """fields.xdmf: the quadratic mesh once (in um, like the displacement, so that ParaView's
    Warp By Vector needs no scale factor), then every field at every written state."""

    def __init__(self, path: Path, mesh: dolfinx.mesh.Mesh, fields: list[OutputField], length_um: float):
        self._xdmf = XDMFFile(mesh.comm, str(path), "w")
        x = mesh.geometry.x
        nondimensional = x.copy()
        x *= length_um
        try:
            self._xdmf.write_mesh(mesh)
        finally:
            x[:] = nondimensional  # exactly the solver's geometry again
        self._fields = fields

    def write(self, t: float) -> None:
        for f in self._fields:
            f.refresh()
            self._xdmf.write_function(f.function, t)
        self._xdmf.flush()  # a killed run keeps every written state

    def close(self) -> None:
        self._xdmf.close()


def versions() -> dict:
    import gmsh
    from petsc4py import PETSc

    import aspiration

    return {
        "aspiration": aspiration.__version__,
        "dolfinx": dolfinx.__version__,
        "petsc": ".".join(map(str, PETSc.Sys.getVersion())),
        "gmsh": gmsh.__version__,
        "python": platform.python_version(),
    }


def write_json(path: Path, data: dict, comm: MPI.Comm) -> None:
    if comm.rank == 0:
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
        tmp.replace(path)

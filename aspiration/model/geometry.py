"""The scene's geometry: mesh, markers and measures, built once (cf. pulse.Geometry)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import dolfinx_solver  # noqa: F401

import dolfinx
import dolfinx.fem
import numpy as np
import ufl
from mpi4py import MPI

from aspiration.model.config import Scene
from aspiration.model.wall import cell_radius, pipette_wall
from meshes import CellMesh, CellPlacement, PipetteWall, Tags, cell_in_pipette

# Facet integrals see the sharp contact onset: they are cheap (1D), so integrate them finely.
SURFACE_QUADRATURE_DEGREE = 6


@dataclass(frozen=True)
class Geometry:
    """Nondimensional geometry (units of Rp) with the measures every form uses."""

    cell_mesh: CellMesh
    wall: PipetteWall
    quadrature_degree: int

    @property
    def mesh(self) -> dolfinx.mesh.Mesh:
        return self.cell_mesh.mesh

    @property
    def facet_tags(self) -> dolfinx.mesh.MeshTags:
        return self.cell_mesh.facet_tags

    @property
    def placement(self) -> CellPlacement:
        return self.cell_mesh.placement

    @property
    def fillet_centre(self) -> tuple[float, float]:
        """The centre of the mouth rounding: the seal's angles are measured around it."""
        return self.wall.mouth.centre

    @cached_property
    def dx(self) -> ufl.Measure:
        return ufl.Measure("dx", self.mesh, metadata={"quadrature_degree": self.quadrature_degree})

    @cached_property
    def ds(self) -> ufl.Measure:
        return ufl.Measure(
            "ds", self.mesh, subdomain_data=self.facet_tags, metadata={"quadrature_degree": SURFACE_QUADRATURE_DEGREE}
        )

    @property
    def ds_contact(self) -> ufl.Measure:
        """The surface that can reach the pipette: suction and contact live here only."""
        return self.ds(int(Tags.CONTACT_SURFACE))

    @property
    def ds_outer(self) -> ufl.Measure:
        return self.ds((int(Tags.CONTACT_SURFACE), int(Tags.FREE_SURFACE)))

    @cached_property
    def cell_size(self) -> dolfinx.fem.Function:
        """h per cell (DG0), the scale of the contact penalty and of the fluid's Nitsche term."""
        return cell_size(self.mesh)

    @cached_property
    def contact_facets(self) -> np.ndarray:
        """(cell, local facet) pairs of the contact surface's owned facets, as fem.Expression.eval
        takes them."""
        topology, tdim = self.mesh.topology, self.mesh.topology.dim
        topology.create_connectivity(tdim - 1, tdim)
        topology.create_connectivity(tdim, tdim - 1)
        facets = self.facet_tags.find(int(Tags.CONTACT_SURFACE))
        pairs = dolfinx.fem.compute_integration_domains(dolfinx.fem.IntegralType.exterior_facet, topology, facets)
        return np.asarray(pairs, dtype=np.int32).reshape(-1, 2)

    @property
    def num_cells(self) -> int:
        return self.mesh.topology.index_map(self.mesh.topology.dim).size_global


def cell_size(mesh: dolfinx.mesh.Mesh) -> dolfinx.fem.Function:
    """A DG0 field of cell diameters (FFCx has no CellDiameter on curved cells): the h of the
    contact penalty and of the fluid's Nitsche term."""
    h = dolfinx.fem.Function(dolfinx.fem.functionspace(mesh, ("DG", 0)), name="cell_size")
    tdim, index_map = mesh.topology.dim, mesh.topology.index_map(mesh.topology.dim)
    cells = np.arange(index_map.size_local + index_map.num_ghosts, dtype=np.int32)
    h.x.array[:] = dolfinx.cpp.mesh.h(mesh._cpp_object, tdim, cells)
    return h


def build_geometry(scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD) -> Geometry:
    m = scene.mesh
    tongue = m.tongue_size_over_Rp if m.tongue_size_over_Rp is not None else 2 * m.mouth_size_over_Rp
    wall = pipette_wall(scene.pipette)
    cell_mesh = cell_in_pipette(
        cell_radius(scene),
        wall,
        mouth_size=min(m.scaled(m.mouth_size_over_Rp), wall.mouth.size),  # no element wider than the lip's rounding
        tongue_size=m.scaled(tongue),
        bulk_size=m.scaled(m.bulk_size_over_Rp),
        mouth_band=m.mouth_band_over_Rp,
        contact_margin=m.contact_margin_over_Rp,
        surface_size=None if m.surface_size_over_Rp is None else m.scaled(m.surface_size_over_Rp),
        surface_depth=m.surface_depth_over_Rp,
        element=m.element,
        comm=comm,
    )
    return Geometry(cell_mesh, wall, m.quadrature_degree)

"""Shared gmsh session handling: element family options, quadratic geometry, hand-off to dolfinx."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Literal

import dolfinx_solver  # noqa: F401  (must precede dolfinx)

import gmsh
from dolfinx.io import gmsh as dolfinx_gmsh
from dolfinx.mesh import Mesh, MeshTags
from mpi4py import MPI

Element = Literal["quadrilateral", "triangle"]
GMSH_RANK = 0


@contextlib.contextmanager
def gmsh_model(name: str, comm: MPI.Comm) -> Iterator[gmsh.model | None]:
    """A fresh gmsh model on rank 0 (None elsewhere); gmsh is finalized afterwards if it was
    started here.

    The gmsh library installs its own C-level signal handlers, which would turn a later SIGTERM
    into an abrupt exit: the Python handlers in force before are re-installed afterwards."""
    if comm.rank != GMSH_RANK:
        yield None
        return
    handlers = _python_signal_handlers()
    started_here = not gmsh.isInitialized()
    if started_here:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(name)
    try:
        yield gmsh.model
    finally:
        gmsh.model.remove()
        if started_here:
            gmsh.finalize()
        _restore(handlers)


def _python_signal_handlers() -> dict:
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not None}


def _restore(handlers: dict) -> None:
    for signum, handler in handlers.items():
        signal.signal(signum, handler)


def set_element_options(element: Element, *, size_from_points: bool = False) -> None:
    """Mesh options for all-quad or all-triangle second-order meshes. Sizes come from a
    background field unless size_from_points."""
    if element == "quadrilateral":
        # Frontal-Delaunay for quads + full-quad recombination: a leftover triangle would
        # give dolfinx a mixed-cell mesh it refuses.
        gmsh.option.setNumber("Mesh.Algorithm", 8)
        gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 2)
        gmsh.option.setNumber("Mesh.RecombineAll", 1)
    elif element == "triangle":
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.RecombineAll", 0)
    else:
        raise ValueError(f"element must be 'quadrilateral' or 'triangle', got {element!r}")
    gmsh.option.setNumber("Mesh.ElementOrder", 2)
    gmsh.option.setNumber("Mesh.SecondOrderIncomplete", 0)  # 9-node quads (Q2 geometry)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", int(size_from_points))
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)


def generate_and_convert(model: gmsh.model | None, comm: MPI.Comm) -> tuple[Mesh, MeshTags]:
    """Generate the 2D second-order mesh on rank 0 and distribute it over comm: the mesh and its
    facet tags (every mesh here tags its boundary curves)."""
    if model is not None:
        model.mesh.generate(2)
        model.mesh.setOrder(2)
    data = dolfinx_gmsh.model_to_mesh(model if model is not None else gmsh.model, comm, GMSH_RANK, gdim=2)
    if data.facet_tags is None:
        raise RuntimeError("the gmsh model has no physical boundary curves to tag")
    return data.mesh, data.facet_tags


SIZE_GROWTH = 0.3  # element size grows by this much per unit distance from a refined point
REFINED_RADIUS = 0.25  # the smallest size holds within this distance of its point


def grade_sizes(model: gmsh.model, refined: list[tuple], bulk_size: float) -> None:
    """Background size: bulk_size, reduced linearly toward each refined entity.

    refined: (dim, tag, size[, hold, growth]) with dim 0 (a point) or 1 (a curve); the size holds
    within `hold` of the entity (default REFINED_RADIUS) and grows by `growth` per unit distance
    beyond (default SIZE_GROWTH).
    """
    field = model.mesh.field
    thresholds = []
    for dim, tag, size, *grading in refined:
        hold, growth = grading if grading else (REFINED_RADIUS, SIZE_GROWTH)
        dist = field.add("Distance")
        field.setNumbers(dist, "PointsList" if dim == 0 else "CurvesList", [tag])
        if dim == 1:
            field.setNumber(dist, "Sampling", 200)
        th = field.add("Threshold")
        field.setNumber(th, "InField", dist)
        field.setNumber(th, "SizeMin", size)
        field.setNumber(th, "SizeMax", bulk_size)
        field.setNumber(th, "DistMin", hold)
        field.setNumber(th, "DistMax", hold + max(bulk_size - size, 0.0) / growth)
        thresholds.append(th)
    smallest = field.add("Min")
    field.setNumbers(smallest, "FieldsList", thresholds)
    field.setAsBackgroundMesh(smallest)

"""Reading a results directory back: aspiration.csv and summary.json (read_results), and the
fields of fields.xdmf with their HDF5 data (read_fields), without dolfinx, for `aspirate plot`."""

from __future__ import annotations

import csv
import io
import json
import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aspiration.model.config import ConfigError, parse_scene, read_text

log = logging.getLogger("aspiration")

# The P2 cells of fields.xdmf (VTK/XDMF node order: vertices, then edge midpoints, then the
# centre) cut into linear triangles, so that every node is drawn with its own value.
SUBTRIANGLES = {
    "Triangle_6": ((0, 3, 5), (3, 1, 4), (5, 4, 2), (3, 4, 5)),
    "Quadrilateral_9": ((0, 4, 8), (0, 8, 7), (4, 1, 5), (4, 5, 8), (8, 5, 2), (8, 2, 6), (7, 8, 6), (7, 6, 3)),
}
NODES_PER_CELL = {"Triangle_6": 6, "Quadrilateral_9": 9}
EDGE_MIDPOINTS = {
    "Triangle_6": ((3, 0, 1), (4, 1, 2), (5, 2, 0)),
    "Quadrilateral_9": ((4, 0, 1), (5, 1, 2), (6, 2, 3), (7, 3, 0)),
}


class ResultsError(ValueError):
    """A results directory that cannot be plotted; str() is one line."""


MAX_RESULTS_BYTES = 256 << 20  # 5000 states of aspiration.csv are about 1 MB
PLOTTED_COLUMNS = ("time_s", "pressure_Pa", "length_um", "length_over_Rp", "requested")


def read_results(directory: Path) -> tuple[dict[str, np.ndarray], dict]:
    """aspiration.csv as float columns and summary.json as a mapping ({} if absent), or a
    one-line ResultsError for anything that is not what a run writes."""
    csv_path, summary_path = directory / "aspiration.csv", directory / "summary.json"
    if directory.exists() and not directory.is_dir():
        raise ResultsError(f"{directory}: is a file, not a results directory")
    if not csv_path.exists():
        raise ResultsError(f"{directory}: no aspiration.csv here (is it a results directory?)")
    text = read_text(csv_path, MAX_RESULTS_BYTES, ResultsError)
    try:
        rows = list(csv.DictReader(io.StringIO(text)))
    except csv.Error as exc:
        raise ResultsError(f"{csv_path}: not an aspiration.csv ({exc})") from None
    if not rows:
        raise ResultsError(f"{csv_path}: no converged state yet")
    missing = [name for name in PLOTTED_COLUMNS if name not in rows[0]]
    if missing:
        raise ResultsError(f"{csv_path}: not an aspiration.csv (no column {', '.join(missing)})")
    try:
        columns = {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows]) for k in PLOTTED_COLUMNS}
    except (ValueError, TypeError) as exc:  # a short row gives None
        raise ResultsError(f"{csv_path}: not an aspiration.csv ({exc})") from None
    summary = {}
    if summary_path.exists():
        try:
            summary = json.loads(read_text(summary_path, MAX_RESULTS_BYTES, ResultsError))
        except ValueError as exc:
            raise ResultsError(f"{summary_path}: not JSON ({exc})") from None
        _check_summary(summary, summary_path)
    return columns, summary


def _check_summary(summary, path: Path) -> None:
    """What the plots read from summary.json: a valid scene under inputs and Rp under scales."""
    if not isinstance(summary, dict):
        raise ResultsError(f"{path}: not a summary.json (the top level is not a mapping)")
    try:
        parse_scene(summary.get("inputs"), "inputs")
        float(summary["scales"]["Rp_um"])
    except ConfigError as exc:
        raise ResultsError(f"{path}: inputs are not a valid scene ({str(exc).splitlines()[0]})") from None
    except (KeyError, TypeError, ValueError):
        raise ResultsError(f"{path}: no scales.Rp_um: not a summary.json") from None


class NoFields(ResultsError):
    """The run wrote no fields (output.fields: false)."""


@dataclass(frozen=True)
class _DataItem:
    text: str
    shape: tuple[int, ...]
    format: str


@dataclass
class FieldsFile:
    """fields.xdmf read without dolfinx: the mesh (coordinates in um) and each function's
    snapshots, read on demand from the HDF5 file (or inline XML data)."""

    xdmf: Path
    topology: str  # "Triangle_6" or "Quadrilateral_9"
    nodes_um: np.ndarray  # (N, 2): r, z
    cells: np.ndarray  # (C, 6 or 9)
    series: dict[str, dict[float, _DataItem]]

    @property
    def times(self) -> list[float]:
        return sorted({t for snaps in self.series.values() for t in snaps})

    def values(self, name: str, time: float) -> np.ndarray:
        """The nodal values of `name` at `time`, shape (N, components)."""
        data = _read_item(self.xdmf.parent, self.series[name][time])
        return data.reshape(len(data), -1)


def _read_item(base: Path, item: _DataItem) -> np.ndarray:
    if item.format == "XML":
        return np.array(item.text.split(), dtype=float).reshape(item.shape)
    if item.format != "HDF":
        raise ResultsError(f"fields.xdmf: DataItem format {item.format!r} is not supported (HDF or XML)")
    try:
        import h5py
    except ImportError:
        raise ResultsError("reading fields.h5 needs h5py, which is not installed (pip install h5py)") from None

    filename, _, dataset = item.text.strip().rpartition(":")
    path = base / filename
    try:  # locking=False: a run that is still writing the file does not block (or break) us
        with h5py.File(path, "r", locking=False) as h5:
            return np.asarray(h5[dataset][...])
    except (OSError, KeyError) as exc:
        raise ResultsError(f"{path}: cannot read {dataset} ({exc})") from None


def _data_item(element: ET.Element | None, where: str) -> _DataItem:
    item = None if element is None else element.find("DataItem")
    if item is None or not (item.text or "").strip():
        raise ResultsError(f"fields.xdmf: {where} has no DataItem")
    shape = tuple(int(n) for n in item.get("Dimensions", "").split())
    return _DataItem(item.text.strip(), shape, item.get("Format", "XML"))


def read_fields(directory: Path, summary: dict) -> FieldsFile:
    """Parse fields.xdmf (as dolfinx writes it: one mesh grid, then one temporal collection per
    function) and read the mesh. The coordinates are returned in um whether the file stores them
    in units of Rp or in um: which one is told by the undeformed cell's radius."""
    xdmf = directory / "fields.xdmf"
    if not xdmf.exists():
        if summary.get("inputs", {}).get("output", {}).get("fields") is False:
            raise NoFields(f"{directory}: no fields were written (the run had output.fields: false)")
        raise NoFields(f"{directory}: no fields.xdmf here")
    try:
        return _parse_fields(xdmf, summary)
    except ResultsError:
        raise
    except (ValueError, TypeError, IndexError) as exc:  # numbers or shapes that no run writes
        raise ResultsError(f"{xdmf}: not a fields file this plot reads ({exc})") from None


def _parse_fields(xdmf: Path, summary: dict) -> FieldsFile:
    directory = xdmf.parent
    try:
        domain = ET.fromstring(read_text(xdmf, MAX_RESULTS_BYTES, ResultsError)).find("Domain")
    except ET.ParseError as exc:
        raise ResultsError(f"{xdmf}: not readable XML ({exc}); is the run still writing it?") from None
    if domain is None:
        raise ResultsError(f"{xdmf}: no Domain element")
    mesh, series = None, {}
    for grid in domain.findall("Grid"):
        if grid.get("GridType") == "Collection":
            for snap in grid.findall("Grid"):
                time, attribute = snap.find("Time"), snap.find("Attribute")
                if time is None or attribute is None:
                    continue
                name = attribute.get("Name", grid.get("Name"))
                series.setdefault(name, {})[float(time.get("Value"))] = _data_item(attribute, f"field {name}")
        elif mesh is None and grid.find("Topology") is not None:
            mesh = grid
    if mesh is None:
        raise ResultsError(f"{xdmf}: no mesh grid")
    topology = mesh.find("Topology")
    kind = topology.get("TopologyType", "")
    if kind not in SUBTRIANGLES:
        raise ResultsError(f"{xdmf}: mesh of {kind or 'unknown'} cells; shapes.png draws Triangle_6 or Quadrilateral_9")
    cells = _read_item(directory, _data_item(topology, "the topology")).astype(np.int64)
    cells = cells.reshape(-1, NODES_PER_CELL[kind])
    nodes = _read_item(directory, _data_item(mesh.find("Geometry"), "the geometry"))
    nodes = nodes.reshape(len(nodes), -1)[:, :2].astype(float)
    if "displacement_um" not in series:
        raise ResultsError(f"{xdmf}: no displacement_um to draw the deformed cell with")
    _check_node_order(kind, nodes, cells, xdmf)
    return FieldsFile(xdmf, kind, nodes * _mesh_unit_um(nodes, summary, xdmf), cells, series)


def _mesh_unit_um(nodes: np.ndarray, summary: dict, xdmf: Path) -> float:
    """um per mesh coordinate unit: Rp_um if the mesh is nondimensional (units of Rp), else 1.
    The undeformed cell is a half-disk on the axis, so its largest r is the cell radius."""
    try:
        rp_um = float(summary["scales"]["Rp_um"])
        cell_um = 0.5 * float(summary["inputs"]["cell"]["diameter_um"])
    except (KeyError, TypeError, ValueError):
        raise ResultsError(
            f"{xdmf.parent}: summary.json lacks scales.Rp_um or the cell diameter (needed to put the mesh in um)"
        ) from None
    r_max = float(nodes[:, 0].max())
    in_rp, in_um = abs(r_max * rp_um / cell_um - 1), abs(r_max / cell_um - 1)
    unit = rp_um if in_rp <= in_um else 1.0
    if min(in_rp, in_um) > 0.05:
        log.warning(
            "fields.xdmf: mesh radius %.4g matches the cell radius neither in Rp nor in um; assuming %s",
            r_max,
            "Rp" if unit != 1.0 else "um",
        )
    log.debug("fields.xdmf: mesh coordinates in %s", "units of Rp" if unit != 1.0 else "um")
    return unit


def _check_node_order(kind: str, nodes: np.ndarray, cells: np.ndarray, xdmf: Path) -> None:
    """Edge nodes must lie near their edge's middle (curved boundary edges a little off)."""
    for mid, a, b in EDGE_MIDPOINTS[kind]:
        chord = nodes[cells[:, b]] - nodes[cells[:, a]]
        off = nodes[cells[:, mid]] - 0.5 * (nodes[cells[:, a]] + nodes[cells[:, b]])
        if np.any(np.linalg.norm(off, axis=1) > 0.3 * np.linalg.norm(chord, axis=1) + 1e-12):
            raise ResultsError(f"{xdmf}: {kind} nodes are not in the VTK/XDMF order this plot expects")

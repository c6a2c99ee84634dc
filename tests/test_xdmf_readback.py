"""Read fields.xdmf/.h5 back without dolfinx (xml.etree and h5py), as a lab's tools would.

One coarse equilibrium run (tare + 60 Pa + 120 Pa) is checked for: the XDMF time values, every
field at every time with the shape ParaView is told about, the mesh in um, the tip displacement
against what aspiration.csv and summary.json report, and the pipette outline files.
"""

from __future__ import annotations

import csv
import json
import math
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from conftest import scene_dict

from aspiration.model.config import parse_scene
from aspiration.model.wall import cell_placement, pipette_wall
from aspiration.run import run_scene

PRESSURES_PA = [60.0, 120.0]
TIMES = [0.0, 1.0, 2.0]  # the tare is state 0, then one state per requested pressure
# name -> (XDMF AttributeType, values per node): dolfinx pads the 2D vector to 3 components
# and writes the 3x3 (r, z, theta) tensors as 9 (row-major)
FIELDS = {
    "displacement_um": ("Vector", 3),
    "pressure_Pa": ("Scalar", 1),
    "contact_pressure_Pa": ("Scalar", 1),
    "cauchy_stress_Pa": ("Tensor", 9),
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    scene = parse_scene(
        scene_dict(mesh__mouth_size_over_Rp=0.1, mesh__bulk_size_over_Rp=0.8, loading__pressures_Pa=PRESSURES_PA)
    )
    out = tmp_path_factory.mktemp("readback")
    result = run_scene(scene, out)
    assert result.status == "completed", result.message
    return scene, out


def _xdmf(out):
    root = ET.parse(out / "fields.xdmf").getroot()
    (domain,) = root.findall("Domain")
    return domain


def _h5_path(item: ET.Element) -> tuple[str, str]:
    file, path = item.text.strip().split(":", 1)
    return file, path


def test_mesh_is_the_quadratic_cell_in_um(run):
    scene, out = run
    domain = _xdmf(out)
    (mesh,) = [g for g in domain.findall("Grid") if g.get("GridType") == "Uniform"]
    topology, geometry = mesh.find("Topology"), mesh.find("Geometry")
    topology_type, nodes_per_cell = {"quadrilateral": ("Quadrilateral_9", 9), "triangle": ("Triangle_6", 6)}[
        scene.mesh.element
    ]
    assert topology.get("TopologyType") == topology_type
    assert geometry.get("GeometryType") == "XY"  # (r, z): no third coordinate in the file
    with h5py.File(out / "fields.h5", "r") as h5:
        file, path = _h5_path(geometry.find("DataItem"))
        assert file == "fields.h5"
        x = h5[path][...]
        cells = h5[_h5_path(topology.find("DataItem"))[1]][...]
    n_cells = int(topology.get("NumberOfElements"))
    assert x.shape == tuple(int(d) for d in geometry.find("DataItem").get("Dimensions").split()) and x.shape[1] == 2
    assert cells.shape == (n_cells, nodes_per_cell) and cells.min() == 0 and cells.max() == len(x) - 1

    # in um: the undeformed sphere (units of Rp inside the solver) scaled by Rp
    rp = scene.pipette.inner_radius_um
    place = cell_placement(scene)
    rc_um, zc_um = place.cell_radius * rp, place.centre_z * rp
    assert np.all(x[:, 0] >= 0.0)
    assert np.all(np.hypot(x[:, 0], x[:, 1] - zc_um) <= rc_um * (1 + 1e-12))
    tip = _tip_node(x)
    assert x[tip, 1] == pytest.approx(place.tip[1] * rp, rel=1e-12, abs=1e-12)


def _tip_node(x: np.ndarray) -> int:
    """The geometry node on the axis with the largest z: the aspirated tip."""
    on_axis = np.flatnonzero(np.abs(x[:, 0]) <= 1e-12)
    return int(on_axis[np.argmax(x[on_axis, 1])])


def test_every_field_at_every_time_with_its_shape(run):
    _, out = run
    domain = _xdmf(out)
    collections = {g.get("Name"): g for g in domain.findall("Grid") if g.get("CollectionType") == "Temporal"}
    assert set(collections) == set(FIELDS)
    with h5py.File(out / "fields.h5", "r") as h5:
        x = h5["Mesh/mesh/geometry"][...]
        n_nodes, off_axis = len(x), x[:, 0] > 0
        for name, (kind, width) in FIELDS.items():
            steps = collections[name].findall("Grid")
            assert [float(g.find("Time").get("Value")) for g in steps] == TIMES
            for step in steps:
                (attribute,) = step.findall("Attribute")
                assert (attribute.get("Name"), attribute.get("AttributeType"), attribute.get("Center")) == (
                    name,
                    kind,
                    "Node",
                )
                item = attribute.find("DataItem")
                assert tuple(int(d) for d in item.get("Dimensions").split()) == (n_nodes, width)
                file, path = _h5_path(item)
                assert file == "fields.h5"
                values = h5[path]
                assert values.shape == (n_nodes, width) and values.dtype == np.float64
                finite = values[...] if kind != "Tensor" else values[off_axis]  # the axis: its own test
                assert np.all(np.isfinite(finite))
        u = h5["Function/displacement_um/2"][...]
        assert np.abs(u[:, :2]).max() > 0.1 and np.all(u[:, 2] == 0.0)  # the padding is exactly zero
        contact = h5["Function/contact_pressure_Pa/2"][...]
        assert contact.min() >= 0.0 and contact.max() > 0.0
        sigma = h5["Function/cauchy_stress_Pa/2"][off_axis]
        scale = np.abs(sigma).max()
        # (r, z, theta): no r-theta or z-theta shear (no torsion), symmetric r-z, a hoop stress
        assert np.abs(sigma[:, [2, 5, 6, 7]]).max() <= 1e-12 * scale
        assert np.abs(sigma[:, 1] - sigma[:, 3]).max() <= 1e-10 * scale
        assert np.abs(sigma[:, 8]).max() > 1e-3 * scale


def test_stress_is_finite_on_the_axis(run):
    """The hoop stretch u_r/R is 0/0 at the axis nodes where the output interpolates the stress:
    it needs its limit du_r/dr there (forms.kinematics), or the axis is NaN in ParaView."""
    _, out = run
    with h5py.File(out / "fields.h5", "r") as h5:
        on_axis = h5["Mesh/mesh/geometry"][:, 0] == 0.0
        assert on_axis.sum() > 2
        for k in range(len(TIMES)):
            assert np.all(np.isfinite(h5[f"Function/cauchy_stress_Pa/{k}"][on_axis]))


def test_tip_displacement_is_the_reported_length(run):
    scene, out = run
    rp = scene.pipette.inner_radius_um
    rows = [r for r in csv.DictReader((out / "aspiration.csv").open()) if r["requested"] == "1"]
    equilibria = json.loads((out / "summary.json").read_text())["equilibria"]
    assert [float(r["pressure_Pa"]) for r in rows] == [scene.loading.tare_pressure_Pa, *PRESSURES_PA]
    assert [e["pressure_Pa"] for e in equilibria] == PRESSURES_PA
    with h5py.File(out / "fields.h5", "r") as h5:
        tip = _tip_node(h5["Mesh/mesh/geometry"][...])
        uz = [h5[f"Function/displacement_um/{k}"][tip, 1] for k in range(len(TIMES))]
    lengths = [(u - uz[0]) / rp for u in uz]
    assert lengths[0] == 0.0 and lengths[-1] > 0.1
    for k in (1, 2):
        # summary.json keeps 12 significant digits; aspiration.csv has 10
        assert lengths[k] == pytest.approx(equilibria[k - 1]["length_over_Rp"], rel=1e-11, abs=1e-14)
        assert lengths[k] == pytest.approx(float(rows[k]["length_over_Rp"]), rel=1e-9)


def test_pipette_outline_files(run):
    scene, out = run
    rp = scene.pipette.inner_radius_um
    ro = rp + scene.pipette.wall_um
    mouth = pipette_wall(scene.pipette).mouth
    (cr, cz), s, n = (mouth.centre[0] * rp, mouth.centre[1] * rp), mouth.size * rp, mouth.exponent
    with (out / "pipette.csv").open() as f:
        reader = csv.reader(f)
        assert next(reader) == ["r_um", "z_um"]
        points = np.array([[float(v) for v in row] for row in reader])
    assert np.array_equal(points[0], points[-1])  # closed
    assert points[:, 0].min() == rp and points[:, 0].max() == ro
    assert points[:, 1].min() == 0.0 and points[:, 1].max() == pytest.approx(4 * rp)
    assert [rp, cz] in points.tolist() and [cr, 0.0] in points.tolist()  # the rounding's ends
    rounding = points[(points[:, 0] <= cr) & (points[:, 1] <= cz)]
    assert len(rounding) > 8
    p, q = cr - rounding[:, 0], cz - rounding[:, 1]
    assert (p**n + q**n) ** (1 / n) == pytest.approx(s, rel=1e-9)
    assert np.all(points[:, 0] >= rp) and np.all(points[:, 1] >= 0.0)  # the wall is r >= Rp, z >= 0

    # the undeformed cell touches the rounding without entering the wall
    with h5py.File(out / "fields.h5", "r") as h5:
        x = h5["Mesh/mesh/geometry"][...]
    near = x[np.hypot(x[:, 0] - cr, x[:, 1] - cz) < 2 * s]
    assert pipette_wall(scene.pipette).distance(near / rp).min() == pytest.approx(0.0, abs=1e-6)
    assert np.all((near[:, 0] < rp) | (near[:, 1] < 0) | (np.hypot(cr - near[:, 0], cz - near[:, 1]) > s))

    lines = (out / "pipette.vtk").read_text().splitlines()
    assert lines[0] == "# vtk DataFile Version 3.0" and lines[2:4] == ["ASCII", "DATASET POLYDATA"]
    header = lines[4].split()
    assert header[0] == "POINTS" and header[2] == "double"
    n = int(header[1])
    vtk_points = np.array([[float(v) for v in line.split()] for line in lines[5 : 5 + n]])
    assert vtk_points.shape == (n, 3) and np.all(vtk_points[:, 2] == 0.0)
    assert np.array_equal(vtk_points[:, :2], points[:-1])
    assert lines[5 + n].split() == ["LINES", "1", str(n + 2)]
    assert [int(v) for v in lines[6 + n].split()] == [n + 1, *range(n), 0]
    assert not math.isnan(vtk_points.sum())

"""The cell mesh (meshes.cell): its tagged surfaces for any mouth band the config allows."""

from __future__ import annotations

import math

import dolfinx_solver  # noqa: F401

import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from meshes import Tags
from meshes.cell import cell_in_pipette
from meshes.pipette import PipetteWall

pytestmark = [pytest.mark.fast, pytest.mark.mpi]

WALL = PipetteWall(1.5, 0.15, 0.15, 3.0)  # the study's pipette (wall 0.5 Rp, roundings 0.15 Rp), in Rp


@pytest.mark.parametrize("band", [1.0, 2.0, 3.0])  # narrower than, as wide as and wider than the margin
def test_the_contact_surface_ends_at_the_margin_whatever_the_mouth_band(band):
    rc = 2.0
    cell = cell_in_pipette(rc, WALL, mouth_size=0.1, bulk_size=0.5, mouth_band=band, contact_margin=2.0)
    ds = ufl.Measure("ds", domain=cell.mesh, subdomain_data=cell.facet_tags)
    length = MPI.COMM_WORLD.allreduce(fem.assemble_scalar(fem.form(1.0 * ds(int(Tags.CONTACT_SURFACE)))))
    assert cell.contact_arc_end == pytest.approx(cell.placement.touch_polar_angle + 2.0 / rc)
    assert length == pytest.approx(rc * cell.contact_arc_end, rel=1e-4)  # the arc from the tip
    free = MPI.COMM_WORLD.allreduce(fem.assemble_scalar(fem.form(1.0 * ds(int(Tags.FREE_SURFACE)))))
    assert length + free == pytest.approx(math.pi * rc, rel=1e-4)


@pytest.mark.parametrize("rc", [1.3, 2.0, 4.0])
def test_the_cell_rests_on_a_circular_mouth_fillet_where_the_closed_form_puts_it(rc):
    """On a circular fillet (n = 2) of radius rf centred at (1 + rf, rf), a sphere of radius Rc on
    the axis touches it when its centre is Rc + rf from the fillet's centre."""
    wall = PipetteWall(1.5, 0.15, 0.15, 2.0)
    centre_r, centre_z = wall.mouth.centre
    expected = centre_z - math.sqrt((rc + 0.15) ** 2 - centre_r**2)
    zc, point = wall.touch(rc)
    assert zc == pytest.approx(expected, abs=1e-6)  # the fillet is sampled at 20000 points
    assert math.hypot(point[0], point[1] - zc) == pytest.approx(rc, rel=1e-12)
    assert math.hypot(point[0] - centre_r, point[1] - centre_z) == pytest.approx(0.15, abs=1e-6)

"""Serial and parallel agree. The `mpi` tests also run under `mpirun -n 2 pytest -m mpi`."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
import ufl
import yaml
from conftest import mpirun_or_skip, scene_dict
from dolfinx import fem
from mpi4py import MPI

from aspiration.api import solve
from aspiration.model.config import parse_scene
from aspiration.model.geometry import build_geometry
from aspiration.model.problem import build_problem
from aspiration.solver.quantities import TipDisplacement

COARSE = {"mesh__mouth_size_over_Rp": 0.1, "mesh__bulk_size_over_Rp": 0.8, "loading__pressures_Pa": [60.0, 120.0]}


def _solve(comm: MPI.Comm) -> list[float]:
    solution = solve(parse_scene(scene_dict(**COARSE)), comm)
    assert solution.completed, solution.message
    return [s.length for s in solution.requested]


@pytest.mark.mpi
def test_half_disk_volume_and_tip_are_global():
    scene = parse_scene(scene_dict(**COARSE))
    geometry = build_geometry(scene, MPI.COMM_WORLD)
    rc = geometry.placement.cell_radius
    R = ufl.SpatialCoordinate(geometry.mesh)[0]
    local = fem.assemble_scalar(fem.form(R * geometry.dx))
    # int r dr dz over the half-disk = V / (2 pi); quadratic geometry makes it close
    assert MPI.COMM_WORLD.allreduce(local) == pytest.approx(2 * rc**3 / 3, rel=1e-4)
    problem = build_problem(scene, geometry)
    assert TipDisplacement(problem)() == 0.0  # exactly one owner of the tip dof, else it raises


@pytest.mark.mpi
def test_distributed_solve_matches_each_ranks_serial_solve():
    parallel = _solve(MPI.COMM_WORLD)
    serial = _solve(MPI.COMM_SELF)
    assert parallel == pytest.approx(serial, rel=1e-8, abs=1e-12)


def test_mpirun_cli_matches_serial_cli(tmp_path):
    mpirun = mpirun_or_skip()
    config = tmp_path / "scene.yaml"
    config.write_text(yaml.safe_dump(scene_dict(**COARSE)))
    aspirate = [sys.executable, "-m", "aspiration", "-q", "run", str(config), "--out"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    subprocess.run([*aspirate, str(tmp_path / "np1")], check=True, env=env, timeout=600)
    subprocess.run([str(mpirun), "-n", "2", *aspirate, str(tmp_path / "np2")], check=True, env=env, timeout=600)

    def lengths(name):
        rows = csv.DictReader((tmp_path / name / "aspiration.csv").open())
        return [float(r["length_over_Rp"]) for r in rows if r["requested"] == "1"]

    assert lengths("np2") == pytest.approx(lengths("np1"), rel=1e-8, abs=1e-12)


PROTOCOL_MATERIALS = {
    "viscoelastic": {
        "model": "viscoelastic",
        "youngs_modulus_Pa": 480.0,
        "poissons_ratio": 0.4,
        "beta": 1.0,
        "relaxation_time_s": 2.0,
    },
    "biphasic": {
        "model": "biphasic",
        "youngs_modulus_Pa": 480.0,
        "poissons_ratio": 0.4,
        "permeability_m4_per_Ns": 7.7e-15,
    },
}


@pytest.mark.mpi
@pytest.mark.parametrize("model", PROTOCOL_MATERIALS)
def test_creep_is_the_same_on_any_number_of_ranks(model):
    protocol = [{"ramp_to_Pa": 100.0, "over_s": 0.5}, {"hold_s": 4.0}]
    data = scene_dict(
        **{**COARSE, "loading__pressures_Pa": None}, material=PROTOCOL_MATERIALS[model], loading__protocol=protocol
    )

    def creep(comm):
        solution = solve(data, comm)
        assert solution.completed, solution.message
        return [(s.time, s.length, s.volume_change, s.fluid_expelled or 0.0) for s in solution.states]

    parallel, serial = creep(MPI.COMM_WORLD), creep(MPI.COMM_SELF)
    assert len(parallel) == len(serial)
    assert np.allclose(parallel, serial, rtol=1e-8, atol=1e-12)


def test_an_exception_on_one_rank_ends_the_mpirun_job(tmp_path):
    """Without the hook rank 0 would wait in the barrier for ever (the timeout fails the test)."""
    mpirun = mpirun_or_skip()
    script = tmp_path / "raise_on_rank_1.py"
    script.write_text(
        "from aspiration.cli import abort_all_ranks_on_uncaught_exception\n"
        "abort_all_ranks_on_uncaught_exception()\n"
        "from mpi4py import MPI\n"
        "if MPI.COMM_WORLD.rank == 1:\n"
        "    raise RuntimeError('only rank 1 fails')\n"
        "MPI.COMM_WORLD.barrier()\n"
    )
    env = dict(os.environ, OMP_NUM_THREADS="1")
    done = subprocess.run(
        [str(mpirun), "-n", "2", sys.executable, str(script)], env=env, timeout=120, capture_output=True, text=True
    )
    assert done.returncode != 0
    assert "only rank 1 fails" in done.stderr

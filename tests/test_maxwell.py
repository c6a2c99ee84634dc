"""Homogeneous checks of the Maxwell mode (S7) and its stress update (forms/maxwell.py):
start-up of simple shear and step-shear relaxation against docs/model.md §6, the order of the time
integration, and incremental objectivity under a 90-degree rotation within one step."""

from __future__ import annotations

import math

import dolfinx_solver  # noqa: F401

import dolfinx
import numpy as np
import pytest
from dolfinx import fem
from mpi4py import MPI

from forms.maxwell import MaxwellMode

MESH = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
GV, LAM = 2.0, 3.0


class Update:
    """The compiled update S_{n+1}(S_n, F_n, F_{n+1}, dt) and tau = F S F^T, at one point."""

    def __init__(self):
        c = lambda shape: fem.Constant(MESH, np.zeros(shape))  # noqa: E731
        self.S, self.F0, self.F1, self.dt = c((3, 3)), c((3, 3)), c((3, 3)), fem.Constant(MESH, 1.0)
        mode = MaxwellMode(GV, LAM)
        S1 = mode.updated_pullback(self.S, self.F0, self.F1, self.dt)
        point = np.array([[0.3, 0.3]])
        self._S1 = fem.Expression(S1, point)
        self._tau = fem.Expression(mode.cauchy_stress(self.S, self.F1), point)

    def step(self, S, F0, F1, dt):
        self.S.value[:], self.F0.value[:], self.F1.value[:], self.dt.value = S, F0, F1, dt
        return self._S1.eval(MESH, np.array([0], dtype=np.int32)).reshape(3, 3)

    def tau(self, S, F):
        self.S.value[:], self.F1.value[:] = S, F
        return self._tau.eval(MESH, np.array([0], dtype=np.int32)).reshape(3, 3)


@pytest.fixture(scope="module")
def update():
    return Update()


def shear(gamma):
    F = np.eye(3)
    F[0, 1] = gamma
    return F


def start_up(update, rate, t_end, steps):
    S, dt = np.zeros((3, 3)), t_end / steps
    for n in range(steps):
        S = update.step(S, shear(rate * n * dt), shear(rate * (n + 1) * dt), dt)
    tau = update.tau(S, shear(rate * t_end))
    return tau[0, 1], tau[0, 0] - tau[1, 1]


def start_up_exact(rate, t):
    eta = GV * LAM
    x = t / LAM
    return eta * rate * (1 - math.exp(-x)), 2 * eta * LAM * rate**2 * (1 - (1 + x) * math.exp(-x))


@pytest.mark.parametrize("rate", [0.05, 0.5])
def test_start_up_of_simple_shear(update, rate):
    t = 2 * LAM
    shear_stress, n1 = start_up(update, rate, t, steps=400)
    exact_shear, exact_n1 = start_up_exact(rate, t)
    assert shear_stress == pytest.approx(exact_shear, rel=1e-4)
    assert n1 == pytest.approx(exact_n1, rel=1e-4)


def test_step_shear_then_relaxation(update):
    gamma0 = 0.4
    S = update.step(np.zeros((3, 3)), np.eye(3), shear(gamma0), 1e-9 * LAM)  # the step: dt << lambda
    for t_end, steps in ((0.5 * LAM, 1), (2.0 * LAM, 7)):
        R = S.copy()
        for _ in range(steps):
            R = update.step(R, shear(gamma0), shear(gamma0), t_end / steps)
        tau = update.tau(R, shear(gamma0))
        decay = math.exp(-t_end / LAM)
        assert tau[0, 1] == pytest.approx(GV * gamma0 * decay, rel=1e-7)
        assert tau[0, 0] - tau[1, 1] == pytest.approx(GV * gamma0**2 * decay, rel=1e-7)


def test_time_integration_is_second_order(update):
    """N1 converges at the design order 2 as dt halves. tau_xy is integrated exactly: its
    forcing is linear in gamma, which the exponential rule integrates without error."""
    rate, t = 0.5, LAM
    exact_shear, exact_n1 = start_up_exact(rate, t)
    results = [start_up(update, rate, t, steps) for steps in (4, 8, 16, 32)]
    n1_errors = [abs(n1 - exact_n1) for _, n1 in results]
    for coarse, fine in zip(n1_errors[:-1], n1_errors[1:]):
        assert abs(math.log2(coarse / fine) - 2.0) < 0.2
    assert all(abs(s - exact_shear) < 1e-12 * exact_shear for s, _ in results)


def test_rotation_within_one_step_is_objective(update):
    F0 = np.array([[1.1, 0.2, 0.0], [-0.05, 0.95, 0.0], [0.0, 0.0, 1.02]])
    F1 = np.array([[1.3, 0.35, 0.0], [0.1, 0.9, 0.0], [0.0, 0.0, 1.05]])
    S0 = update.step(np.zeros((3, 3)), np.eye(3), F0, 0.3)
    Q = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 degrees in one step
    tau = update.tau(update.step(S0, F0, F1, 0.7), F1)
    tau_rotated = update.tau(update.step(S0, F0, Q @ F1, 0.7), Q @ F1)
    assert np.max(np.abs(tau_rotated - Q @ tau @ Q.T)) < 1e-10 * np.max(np.abs(tau))

"""fit.json, fit.csv and fit.png."""

from __future__ import annotations

import csv
import logging
from pathlib import Path

import numpy as np
from mpi4py import MPI

from aspiration.studies.fit.classic import classic_curve
from aspiration.studies.fit.data import Measured
from aspiration.studies.fit.fitting import FitResult
from aspiration.studies.fit.least_squares import _at_bound, scatter

log = logging.getLogger("aspiration")

RESULT_FILES = ("fit.json", "fit.csv", "fit.png")


# -- outputs ----------------------------------------------------------------------------------
def summary(result: FitResult, classic: dict) -> dict:
    from aspiration.io.outputs import versions

    Rp = result.scene.pipette.inner_radius_um
    fit, fitted = result.fit, result.scene.fit.parameters.fitted
    r_um = fit.residuals * Rp
    return {
        "status": result.status,
        "message": result.limit or fit.message,
        "model": result.scene.material.model,
        "data": {"path": result.data.source, "kind": result.data.kind, "points": len(r_um)},
        "parameters": {
            n: {
                "value": fit.values[n],
                "stderr": fit.stderr[n],
                "initial": p.initial,
                "bounds": p.bounds,
                "at_bound": _at_bound(fit.values[n], p.bounds),
            }
            for n, p in fitted.items()
        },
        "fixed": {n: v for n, v in result.scene.material.model_dump().items() if n not in fitted and n != "model"},
        "correlation": _correlation(fit.jacobian),
        "residual": {
            "rms_um": float(np.sqrt(np.mean(r_um**2))),
            "max_abs_um": float(np.max(np.abs(r_um))),
            "sigma_um": scatter(r_um, len(fitted)),
            "sum_of_squares_um2": float(r_um @ r_um),
            "degrees_of_freedom": len(r_um) - len(fitted),
        },
        "classic": classic,
        "check": result.check,
        "mesh": {"mouth_band_over_Rp": result.mouth_band_over_Rp},
        "warnings": result.warnings,
        "cost": {
            "passes": result.passes,
            "evaluations": fit.evaluations,
            "solves": result.solves,
            "solve_s": result.solve_seconds,
            "wall_time_s": result.wall_seconds,
        },
        "inputs": result.scene.model_dump(mode="json"),
        "versions": versions(),
    }


def _correlation(jacobian: np.ndarray) -> list[list[float]]:
    cov = np.linalg.pinv(jacobian.T @ jacobian)
    d = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    return (cov / np.outer(d, d)).round(6).tolist()


def dense_curve(result: FitResult) -> tuple[np.ndarray, np.ndarray]:
    """The fitted model on a fine grid of the data's range, L/Rp."""
    x = result.data.x
    if result.data.kind == "equilibria":
        grid = np.linspace(result.scene.loading.tare_pressure_Pa, x.max(), 200)
        return grid, result.model.lengths(result.fit.values, grid)
    # from the first measured time: within the ramp the rescaled curve is only approximate
    grid = np.linspace(x.min(), x.max(), 400)
    return grid, result.model.lengths(result.fit.values, grid)


def write_outputs(out: Path, result: FitResult, classic: dict, comm: MPI.Comm) -> None:
    from aspiration.io.outputs import write_json

    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        _write_csv(out / "fit.csv", result, classic)
        _plot(out / "fit.png", result, classic)
    write_json(out / "fit.json", summary(result, classic), comm)


def _write_csv(path: Path, result: FitResult, classic: dict) -> None:
    Rp, data = result.scene.pipette.inner_radius_um, result.data
    model = (data.length_um / Rp + result.fit.residuals) * Rp
    half_space = classic_curve(classic, result.scene, data, data.x) * Rp
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([data.x_name, "length_um", "fit_length_um", "residual_um", "half_space_length_um"])
        for row in zip(data.x, data.length_um, model, model - data.length_um, half_space):
            writer.writerow([f"{v:.10g}" for v in row])


def _plot(path: Path, result: FitResult, classic: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    Rp, data = result.scene.pipette.inner_radius_um, result.data
    grid, fitted = dense_curve(result)
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(6.4, 5.6), sharex=True, height_ratios=[3, 1], constrained_layout=True
    )
    top.plot(data.x, data.length_um, "o", ms=3, mfc="none", color="0.3", label="data")
    top.plot(grid, fitted * Rp, "-", color="C0", label="finite elements, " + _parameter_label(result))
    half_space = "(S1) Sato" if data.kind == "creep" else "(S2) Theret"
    top.plot(
        grid,
        classic_curve(classic, result.scene, data, grid) * Rp,
        "--",
        color="C1",
        label=f"half space {half_space}, " + _classic_label(classic, data),
    )
    top.set_ylabel("aspiration length L (µm)")
    top.legend(fontsize=8, loc="lower right")
    top.set_title(f"{Path(data.source).name}: {result.status}", fontsize=10)
    bottom.axhline(0.0, color="0.6", lw=0.8)
    bottom.plot(data.x, result.fit.residuals * Rp, ".", ms=3, color="C0")
    bottom.set_ylabel("fit − data (µm)")
    bottom.set_xlabel("time (s)" if data.kind == "creep" else "suction dp (Pa)")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _parameter_label(result: FitResult) -> str:
    v = result.fit.values
    text = f"E = {v['youngs_modulus_Pa']:.4g} Pa"
    if "beta" in v:
        text += f", beta = {v['beta']:.3g}, lambda = {v['relaxation_time_s']:.3g} s"
    return text


def _classic_label(classic: dict, data: Measured) -> str:
    if data.kind == "equilibria":
        return f"E = {classic['theret']['youngs_modulus_Pa']:.4g} Pa"
    s = classic.get("sato")
    return f"k1 = {s['k1_Pa']:.3g}, k2 = {s['k2_Pa']:.3g} Pa, tau = {s['tau_s']:.3g} s" if s else "too few points"

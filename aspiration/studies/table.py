"""`aspirate table`: the correction table, a sweep preset over Poisson's ratio and Dc/Dp.

Each scene of the grid is loaded through several pressures dp/E <= 0.5; the table gives the
slope c of L/Rp against dp/E (least-squares line with intercept) and its curvature (the
quadratic coefficient of a least-squares parabola through the same points), next to the
half-space slope 3 Phi / (2 pi) of (S2). A lab turns its measured slope into E with them:
docs/sweeps.md, "Correcting half-space moduli".

Why a free intercept: L is measured from the tare state, and the cell first seats on the
rounded lip (a Hertz-like contact, stiff at first, see docs/verification.md), so the line
through the loaded points does not pass through the tare point. Forcing it through the origin
would fold that seating offset into the slope, by intercept / mean load.
"""

from __future__ import annotations

import argparse
import copy
import csv
import math
from pathlib import Path

import numpy as np
import yaml

from aspiration.model.config import ConfigError, read_yaml, set_dotted
from aspiration.model.half_space import THERET_SLOPE, WALL_FACTOR
from aspiration.studies.sweep import (
    SWEEP_CSV,
    Sweep,
    parse_sweep,
    read_rows,
)

TABLE_CSV, TABLE_PNG = "table.csv", "table.png"
NU_KEY, DIAMETER_KEY = "material.poissons_ratio", "cell.diameter_um"
MIN_POINTS = 3  # a line and a parabola need at least three loads

# The reference study's pipette and an average chondrocyte's E (docs/model.md §1); the cell diameter and
# Poisson's ratio come from the grid, the pressures from the loads.
DEFAULT_BASE = {
    "cell": {"diameter_um": 13.7},
    "pipette": {"inner_diameter_um": 5.0, "wall_thickness_um": 1.25, "corner_radius_um": 0.375},
    "material": {"model": "elastic", "youngs_modulus_Pa": 480.0, "poissons_ratio": 0.4},
    "loading": {"tare_pressure_Pa": 10.0, "pressures_Pa": [100.0]},
}
DEFAULT_NU = [0.3, 0.35, 0.4, 0.45, 0.5]
# At Dc/Dp = 1.5 the continuation stops before 0.5 E on the default mesh (docs/sweeps.md)
DEFAULT_DC_OVER_DP = [2.0, 3.0, 4.0, 6.0, 8.0, 10.0]
DEFAULT_LOADS = [0.1, 0.2, 0.3, 0.4, 0.5]
TABLE_COLUMNS = (
    "poissons_ratio",
    "dc_over_dp",
    "slope",
    "intercept",
    "curvature",
    "fit_centre_over_E",
    "slope_over_theret",
    "points",
    "max_load_over_E",
    "status",
    "scene_id",
)


def table_sweep(args: argparse.Namespace) -> tuple[Sweep, dict]:
    """The sweep behind the table: the base with --set applied, the loads as pressures in Pa."""
    base = read_yaml(args.base) if args.base is not None else copy.deepcopy(DEFAULT_BASE)
    if not isinstance(base, dict):
        raise ConfigError(f"{args.base}: the top level must be a mapping of sections (cell, pipette, ...)")
    for setting in args.settings:
        key, sep, value = setting.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set {setting!r}: write KEY=VALUE, e.g. mesh.mouth_size_over_Rp=0.1")
        set_dotted(base, key.strip(), yaml.safe_load(value))
    loads = checked_loads(args.loads)
    E, Dp = _number(base, "material", "youngs_modulus_Pa"), _number(base, "pipette", "inner_diameter_um")
    data = {
        "base": base,
        "common": {"loading.pressures_Pa": [round(x * E, 9) for x in loads]},
        "grid": {NU_KEY: list(args.nu), DIAMETER_KEY: [round(r * Dp, 9) for r in args.dc_over_dp]},
        "output": {"directory": str(args.out)},
        "ranks_per_scene": args.ranks_per_scene,
        "quantities": ["length_over_Rp"],
    }
    return parse_sweep(data, "table"), base


def checked_loads(loads: list[float]) -> list[float]:
    if len(loads) < MIN_POINTS:
        raise ConfigError(
            f"--loads {' '.join(map(str, loads))}: give at least {MIN_POINTS} loads for a line and its curvature"
        )
    if any(b <= a for a, b in zip(loads, loads[1:])) or loads[0] <= 0:
        raise ConfigError(f"--loads {' '.join(map(str, loads))}: the loads must be positive and increasing")
    return loads


def _number(base: dict, section: str, key: str) -> float:
    value = (base.get(section) or {}).get(key)
    if not isinstance(value, int | float):
        raise ConfigError(f"{section}.{key} = {value!r}: the table needs it as a number in the base scene")
    return float(value)


# -- the fit ------------------------------------------------------------------------------------


def fit_slope(loads: np.ndarray, lengths: np.ndarray) -> dict:
    """Slope and intercept of the least-squares line of L/Rp against dp/E, and the quadratic
    coefficient of the least-squares parabola through the same points. For loads symmetric
    about their mean x0 the parabola's tangent at x0 is the line's slope, so the slope at
    another mean load x is about slope + 2 curvature (x - x0)."""
    slope, intercept = np.polyfit(loads, lengths, 1)
    curvature = np.polyfit(loads, lengths, 2)[0]
    return {
        "slope": float(slope),
        "intercept": float(intercept),
        "curvature": float(curvature),
        "fit_centre_over_E": float(np.mean(loads)),
        "slope_over_theret": float(slope / THERET_SLOPE),
        "points": len(loads),
        "max_load_over_E": float(max(loads)),
    }


def corrected_modulus(
    slope_um_per_Pa: float,
    mean_pressure_Pa: float,
    pipette_radius_um: float,
    slope: float,
    curvature: float,
    fit_centre_over_E: float,
) -> float:
    """E from a lab's least-squares slope dL/d(dp) over loads of mean dp: the table row's line,
    moved to the lab's mean load along its curvature (docs/sweeps.md). With m = slope / Rp,
    m E = slope + 2 curvature (dp/E - centre) is a quadratic in E; its positive root."""
    m = slope_um_per_Pa / pipette_radius_um
    at_zero = slope - 2 * curvature * fit_centre_over_E
    discriminant = at_zero**2 + 8 * curvature * m * mean_pressure_Pa
    if discriminant < 0:
        raise ValueError("the lab's mean load is beyond the reach of the table's parabola: extend --loads")
    return (at_zero + math.sqrt(discriminant)) / (2 * m)


def table_rows(sweep_rows: list[dict], base: dict) -> list[dict]:
    """One row per scene of sweep.csv: its grid point and the fit, for scenes that reached every
    load. A scene that stopped early gets none: its loads would span another window, and the
    slope depends on the window through the curvature."""
    E, Dp = _number(base, "material", "youngs_modulus_Pa"), _number(base, "pipette", "inner_diameter_um")
    rows = []
    for row in sweep_rows:
        loads, lengths = [], []
        for name, value in row.items():
            if name.startswith("length_over_Rp_at_") and name.endswith("Pa") and value not in ("", None):
                loads.append(float(name.removeprefix("length_over_Rp_at_").removesuffix("Pa")) / E)
                lengths.append(float(value))
        order = np.argsort(loads)
        out = {
            "poissons_ratio": float(row[NU_KEY]),
            "dc_over_dp": float(row[DIAMETER_KEY]) / Dp,
            "points": len(loads),
            "max_load_over_E": max(loads, default=None),
            "status": row["status"],
            "scene_id": row["scene_id"],
        }
        if row["status"] == "completed" and len(loads) >= MIN_POINTS:
            out |= fit_slope(np.array(loads)[order], np.array(lengths)[order])
        rows.append(out)
    return sorted(rows, key=lambda r: (r["poissons_ratio"], r["dc_over_dp"]))


def write_table(out: Path, base: dict, ids: set[str]) -> list[str]:
    """table.csv and table.png from this table's rows of sweep.csv (rank 0); returns the grid
    points without a fit."""
    _, sweep_rows = read_rows(out / SWEEP_CSV)
    rows = table_rows([r for r in sweep_rows if r["scene_id"] in ids], base)
    with open(out / TABLE_CSV, "w", newline="") as f:
        writer = csv.DictWriter(f, TABLE_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    plot_table(rows, out / TABLE_PNG)
    return [f"nu = {r['poissons_ratio']:g}, Dc/Dp = {r['dc_over_dp']:g}" for r in rows if "slope" not in r]


def plot_table(rows: list[dict], path: Path) -> None:
    """Slope and curvature against Dc/Dp, a line per nu, with the (S2) slope."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 7.2), sharex=True)
    for nu in sorted({r["poissons_ratio"] for r in rows}):
        fitted = [r for r in rows if r["poissons_ratio"] == nu and "slope" in r]
        x = [r["dc_over_dp"] for r in fitted]
        for axis, key in ((top, "slope"), (bottom, "curvature")):
            axis.plot(x, [r[key] for r in fitted], "o-", label=f"ν = {nu:g}" if axis is top else None)
    top.axhline(THERET_SLOPE, color="k", linestyle="--", linewidth=1, label=f"(S2), Φ = {WALL_FACTOR:g}")
    top.set_ylabel("slope c of L/Rp against Δp/E")
    top.legend(fontsize=8)
    bottom.set_ylabel("curvature (quadratic coefficient)")
    bottom.set_xlabel("Dc/Dp")
    bottom.set_xscale("log")
    ratios = sorted({r["dc_over_dp"] for r in rows})
    bottom.set_xticks(ratios, labels=[f"{v:g}" for v in ratios])
    bottom.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    for axis in (top, bottom):
        axis.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

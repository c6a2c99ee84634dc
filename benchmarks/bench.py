"""make bench: what a run costs and how accurate it is, on this machine.

1. Whole-process wall time of the examples, cold (empty JIT cache) and warm.
2. Accuracy against cost for the elastic example over mesh levels and both element families:
   the error of L/Rp against a Richardson extrapolation of the finest levels, the wall time
   split (Jacobian and residual assembly, LU, the rest), dofs and Newton iterations.
3. Time-step levels for the creep and biphasic examples (shortened holds): the max-norm error
   of L(t) over fixed sample times against the finest level.
Writes docs/benchmarks.md and docs/benchmarks.png (error against time, Pareto front marked).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ["elastic", "creep", "biphasic", "biphasic-viscoelastic"]
LEVELS = [0.1, 0.07, 0.05, 0.035, 0.025]  # mouth size / Rp; bulk = 10x
FAMILIES = ["triangle", "quadrilateral"]


def aspirate(args: list[str], cache: Path) -> float:
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), OMP_NUM_THREADS="1")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "aspiration", "-q", *args], check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def process_times(work: Path) -> list[dict]:
    rows = []
    for name in EXAMPLES:
        cache = work / f"cache-{name}"
        config = ROOT / "examples" / f"{name}.yaml"
        cold = aspirate(["run", str(config), "--out", str(work / f"{name}-cold")], cache)
        warm = aspirate(["run", str(config), "--out", str(work / f"{name}-warm")], cache)
        summary = json.loads((work / f"{name}-warm" / "summary.json").read_text())
        rows.append(
            {
                "example": name,
                "cold_s": cold,
                "warm_s": warm,
                **summary["wall_time_s"],
                "states": summary["converged_states"],
                "newton": summary["newton"]["loading"]["iterations"],
                "failed_steps": summary["newton"]["loading"]["failures"],
                "seating_newton": summary["newton"]["seating"]["iterations"],
                "dofs": summary["mesh"]["dofs"],
                "final_L_over_Rp": summary["final"]["length_over_Rp"],
            }
        )
    return rows


PETSC_EVENTS = {
    "jacobian_s": "NewtonJacobian",
    "residual_s": "NewtonResidual",
    "factor_s": "PCSetUp",
    "lu_solve_s": "KSPSolve",
}


def petsc_times() -> dict[str, float]:
    """Cumulative seconds in the PETSc events of the Newton solves (logging begun in main)."""
    from petsc4py import PETSc

    return {key: PETSc.Log.Event(name).getPerfInfo()["time"] for key, name in PETSC_EVENTS.items()}


def timed_run(data: dict, out: Path):
    """run_scene with the wall time and its PETSc split."""
    from aspiration.model.config import parse_scene
    from aspiration.run import run_scene

    before = petsc_times()
    t0 = time.perf_counter()
    result = run_scene(parse_scene(data), out)
    wall = time.perf_counter() - t0
    split = {k: v - before[k] for k, v in petsc_times().items()}
    newton = sum(r.iterations for s in result.states for r in s.newton) or 1
    split["other_s"] = result.timings.get("solve_s", wall) - sum(split.values())
    split["per_iteration_ms"] = 1e3 * result.timings.get("solve_s", wall) / newton
    return result, wall, split


def fit_time(work: Path) -> dict:
    """`aspirate fit examples/fit-creep.yaml`, warm (the creep example compiled the same forms)."""
    out = work / "fit-creep"
    wall = aspirate(["fit", str(ROOT / "examples" / "fit-creep.yaml"), "--out", str(out)], work / "cache-creep")
    result = json.loads((out / "fit.json").read_text())
    return {"wall_s": wall, "parameters": result["parameters"]}


def accuracy_cost(work: Path) -> list[dict]:
    import logging

    import yaml

    from aspiration.io.logs import configure

    configure(logging.ERROR)
    base = yaml.safe_load((ROOT / "examples" / "elastic.yaml").read_text())
    rows = []
    for family in FAMILIES:
        for mouth in LEVELS:
            data = yaml.safe_load(yaml.safe_dump(base))
            data["mesh"] = {"element": family, "mouth_size_over_Rp": mouth, "bulk_size_over_Rp": 10 * mouth}
            data["output"] = {"fields": False}
            result, wall, split = timed_run(data, work / f"{family}-{mouth}")
            lengths = [s.length for s in result.requested[1:]]
            rows.append(
                {
                    "family": family,
                    "mouth": mouth,
                    "status": result.status,
                    "wall_s": wall,
                    "dofs": result.counts["dofs"],
                    "cells": result.counts["cells"],
                    "newton": sum(s.iterations for s in result.states),
                    "states": len(result.states),
                    "L": lengths,
                    **{k: v for k, v in result.timings.items()},
                    **split,
                }
            )
            print(family, mouth, result.status, f"{wall:.1f}s", lengths[-1] if lengths else None, flush=True)
    return rows


TIME_STUDIES = {  # example: (hold_s, sample times, tolerance key, tolerances; the default second)
    "creep": (60.0, [0.5, 5.0, 10.0, 20.0, 40.0, 60.5], "stress_tolerance_over_G", [1.6e-2, 4e-3, 1e-3, 6.25e-5]),
    "biphasic": (10.0, [0.5, 1.0, 2.0, 5.0, 10.5], "volume_tolerance", [4.8e-2, 1.2e-2, 3e-3, 1.9e-4]),
}


def time_levels(work: Path) -> list[dict]:
    """Each example with a shortened hold over time-tolerance levels; the error is the max over
    the sample times of |L - L_finest| / L_finest."""
    import logging

    import yaml

    from aspiration.io.logs import configure

    configure(logging.ERROR)
    rows = []
    for name, (hold, times, key, tolerances) in TIME_STUDIES.items():
        base = yaml.safe_load((ROOT / "examples" / f"{name}.yaml").read_text())
        base["loading"]["protocol"] = [base["loading"]["protocol"][0], {"hold_s": hold}]
        base["output"] = {"fields": False, "times_s": times}
        runs = []
        for tol in tolerances:
            data = yaml.safe_load(yaml.safe_dump(base))
            data.setdefault("solver", {})["time_stepping"] = {key: tol}
            result, wall, split = timed_run(data, work / f"time-{name}-{tol:g}")
            samples = {round(s.time, 9): s.length for s in result.states if s.requested}
            runs.append(
                {
                    "example": name,
                    "tolerance": tol,
                    "default": tol == tolerances[1],
                    "wall_s": wall,
                    "states": len(result.states),
                    "status": result.status,
                    "newton": sum(s.iterations for s in result.states),
                    "L": [samples.get(round(t, 9)) for t in times],
                    **split,
                }
            )
            print(name, tol, result.status, f"{wall:.1f}s", flush=True)
        finest = runs[-1]["L"]
        for r in runs:
            ok = r["status"] == "completed" and None not in r["L"] and None not in finest
            r["error"] = max_relative_difference(r["L"], finest) if ok and r is not runs[-1] else None
        rows += runs
    return rows


def max_relative_difference(values: list[float], reference: list[float]) -> float:
    """max |a - b| / b over paired samples: the error measure of every study here."""
    return max(abs(a - b) / b for a, b in zip(values, reference))


def richardson_reference(study: list[dict], family: str) -> tuple[list[float] | None, float | None, str]:
    """L at the five pressures extrapolated from the finest three levels of one family; the
    observed order comes from the last pressure. Falls back to the finest level when the
    order is outside [0.5, 5] (the contact noise floor dominates)."""
    import numpy as np

    levels = sorted(
        (r for r in study if r["family"] == family and r["status"] == "completed" and len(r["L"]) == 5),
        key=lambda r: -r["mouth"],
    )[-3:]
    if len(levels) < 3:
        return None, None, "fewer than three finished levels"
    (c, m, f) = (np.array(r["L"]) for r in levels)
    ratio = levels[1]["mouth"] / levels[2]["mouth"]
    d1, d2 = abs(c[-1] - m[-1]), abs(m[-1] - f[-1])
    order = float(np.log(d1 / d2) / np.log(ratio)) if d1 > 0 and d2 > 0 else None
    if order is None or not 0.5 <= order <= 5:
        return (
            list(f),
            order,
            f"finest level (observed order {order:.2f} outside [0.5, 5])"
            if order is not None
            else "finest level (no observed order)",
        )
    return (
        list(f + (f - m) / (ratio**order - 1)),
        order,
        f"Richardson from mouth {levels[0]['mouth']:g}, "
        f"{levels[1]['mouth']:g}, {levels[2]['mouth']:g} Rp, observed order {order:.2f}",
    )


def default_mesh() -> tuple[str, float]:
    from aspiration.model.config import MeshSettings

    mesh = MeshSettings()
    return mesh.element, mesh.mouth_size_over_Rp


def elastic_budget(process: list[dict], study: list[dict], default: tuple[str, float]) -> list[str]:
    """What the warm elastic example spends, against the issue's target (2 s, 100 Newton iterations)."""
    run = next(r for r in process if r["example"] == "elastic")
    level = next((r for r in study if (r["family"], r["mouth"]) == default), None)
    startup = run["warm_s"] - run["mesh_s"] - run["jit_s"] - run["solve_s"] - run["io_s"]
    its = run["newton"] + run["seating_newton"]
    lines = [
        "",
        "## The elastic example against its target (2 s, 15 states, 100 Newton iterations)",
        "",
        f"Warm, the whole process takes {run['warm_s']:.1f} s: {startup:.2f} s of Python start-up and imports "
        f"(dolfinx, petsc4py, pydantic), {run['mesh_s'] + run['jit_s']:.2f} s of mesh and cached forms, "
        f"{run['solve_s']:.2f} s of solve and {run['io_s']:.2f} s of output. The solve is {its} Newton "
        f"iterations ({run['seating_newton']} of them seating) over {run['states']} states, "
        f"{1e3 * run['solve_s'] / its:.1f} ms each, with {run['failed_steps']} failed Newton solves "
        "(each cut a step back).",
    ]
    if level is not None:
        total = level.get("solve_s") or 1.0
        lines[-1] += (
            f" On this mesh ({level['dofs']} dofs) an iteration is "
            f"{100 * level['jacobian_s'] / total:.0f}% Jacobian assembly and "
            f"{100 * level['factor_s'] / total:.0f}% LU factorisation (MUMPS, numeric only)."
        )
    lines += ["", 'What bounds it, and what was tried to lower it: docs/design.md, "Cost of a run".']
    return lines


def write_report(process: list[dict], study: list[dict], timing: list[dict], fit: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    done = [r for r in study if r["status"] == "completed" and len(r["L"]) == 5]
    reference_L, order, how = richardson_reference(study, "triangle")
    if reference_L is None:  # fewer than three levels finished: the finest one, and say so
        finest = min((r for r in done if r["family"] == "triangle"), key=lambda r: r["mouth"])
        reference_L, how = finest["L"], f"the finest level, mouth {finest['mouth']:g} Rp ({how})"
    for r in done:
        r["error"] = max_relative_difference(r["L"], reference_L)
    quad_L, quad_order, quad_how = richardson_reference(study, "quadrilateral")
    cross = max_relative_difference(quad_L, reference_L) if quad_L is not None else None
    pareto, best = [], np.inf
    for r in sorted(done, key=lambda r: r["wall_s"]):
        if r["error"] < best:
            best = r["error"]
            pareto.append(r)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    for family, marker in zip(FAMILIES, "os"):
        pts = [r for r in done if r["family"] == family]
        ax.loglog([r["wall_s"] for r in pts], [r["error"] for r in pts], marker, label=family)
        for r in pts:
            ax.annotate(
                f"{r['mouth']:g}", (r["wall_s"], r["error"]), fontsize=7, xytext=(3, 3), textcoords="offset points"
            )
    ax.loglog([r["wall_s"] for r in pareto], [r["error"] for r in pareto], "k--", lw=0.8, label="Pareto front")
    ax.axhline(5e-3, color="grey", lw=0.6, ls=":")
    ax.set_xlabel("wall time, warm (s)")
    ax.set_ylabel("max relative error of L/Rp over the 5 pressures")
    ax.legend()
    fig.savefig(ROOT / "docs" / "benchmarks.png", dpi=120)

    lines = [
        "# Benchmarks",
        "",
        f"Generated by `make bench` on {platform.node()} ({platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}), {time.strftime('%Y-%m-%d')}. "
        "Wall times on this shared VM drift (the same warm elastic run has taken 4.5 s and 6.0 s an hour "
        "apart): compare the rows of one report, not numbers across reports.",
        "",
        "## Whole process (`aspirate run examples/NAME.yaml`)",
        "",
        "Cold: empty JIT cache; warm: the same command again. The split is from summary.json of the warm run.",
        "",
        "| example | cold (s) | warm (s) | mesh (s) | forms (s) | solve (s) | I/O (s) | states "
        "| Newton its (seating) | dofs | final L/Rp |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in process:
        lines.append(
            f"| {r['example']} | {r['cold_s']:.1f} | {r['warm_s']:.1f} | {r['mesh_s']:.2f} | {r['jit_s']:.2f} | "
            f"{r['solve_s']:.2f} | {r['io_s']:.2f} | {r['states']} | "
            f"{r['newton'] + r['seating_newton']} ({r['seating_newton']}) | {r['dofs']} | "
            f"{r['final_L_over_Rp']:.5f} |"
        )
    values = ", ".join(f"{k} = {v['value']:.4g} +- {v['stderr']:.2g}" for k, v in fit["parameters"].items())
    lines += [
        "",
        f"`aspirate fit examples/fit-creep.yaml` (warm): {fit['wall_s']:.0f} s for the whole process "
        f"(target: under 2 minutes); {values}.",
        "",
        "## Accuracy against cost: the elastic example over meshes",
        "",
        f"Error: the largest relative difference of L/Rp over the five pressures (50-500 Pa) from the reference: "
        f"triangles, {how}. "
        + (
            f"The quads' own extrapolation ({quad_how}) differs from it by {cross:.1e}."
            if cross is not None
            else f"No independent quad extrapolation ({quad_how})."
        ),
        "All sizes scale together (bulk = 10 x mouth). Warm JIT, fields off. The noise floor of the contact "
        "treatment is about 1e-3 (docs/verification.md).",
        "",
        "| family | mouth / Rp | cells | dofs | states | Newton its | wall (s) | error | Pareto |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    default = default_mesh()
    for r in study:
        if r["status"] != "completed" or len(r["L"]) != 5:
            lines.append(
                f"| {r['family']} | {r['mouth']:g} | {r['cells']} | {r['dofs']} | {r['states']} | "
                f"{r['newton']} | {r['wall_s']:.1f} | did not finish | |"
            )
            continue
        err = f"{r['error']:.1e}"
        mark = ", ".join(m for m, on in (("yes", r in pareto), ("default", (r["family"], r["mouth"]) == default)) if on)
        lines.append(
            f"| {r['family']} | {r['mouth']:g} | {r['cells']} | {r['dofs']} | {r['states']} | "
            f"{r['newton']} | {r['wall_s']:.1f} | {err} | {mark} |"
        )
    lines += [
        "",
        "![error against time](benchmarks.png)",
        "",
        "## Cost per Newton iteration against the degrees of freedom",
        "",
        "From PETSc's event log around each run of the mesh study: the Jacobian and residual assembly, the LU "
        "factorisation (MUMPS, symbolic once, numeric every iteration) and solve; 'other' is the rest of the "
        "solve time (Python per step, contact and seal updates, quantities, CSV).",
        "",
        "| family | dofs | ms / iteration | Jacobian | residual | LU factor | LU solve | other |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in study:
        total = r.get("solve_s") or 1.0
        lines.append(
            f"| {r['family']} | {r['dofs']} | {r['per_iteration_ms']:.1f} | "
            + " | ".join(
                f"{100 * r[k] / total:.0f}%" for k in ("jacobian_s", "residual_s", "factor_s", "lu_solve_s", "other_s")
            )
            + " |"
        )
    lines += elastic_budget(process, study, default)
    lines += [
        "",
        "## Time-step levels",
        "",
        "Each example with a shortened hold, over levels of its local time-error tolerance (the default is "
        "marked); error: the max over the sample times of the relative difference of L from the finest level.",
        "",
        "| example | tolerance | default | states | Newton its | wall (s) | max error of L(t) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in timing:
        err = (
            "reference"
            if r["error"] is None and r["status"] == "completed"
            else ("did not finish" if r["error"] is None else f"{r['error']:.1e}")
        )
        lines.append(
            f"| {r['example']} | {r['tolerance']:g} | {'yes' if r['default'] else ''} | {r['states']} | "
            f"{r['newton']} | {r['wall_s']:.1f} | {err} |"
        )
    lines.append("")
    (ROOT / "docs" / "benchmarks.md").write_text("\n".join(lines))


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="aspiration-bench-") as tmp:
        work = Path(tmp)
        process = process_times(work)
        fit = fit_time(work)
        import dolfinx_solver  # noqa: F401  (before petsc4py)

        from petsc4py import PETSc

        PETSc.Log.begin()
        study = accuracy_cost(work)
        timing = time_levels(work)
    write_report(process, study, timing, fit)
    print(f"wrote {ROOT / 'docs' / 'benchmarks.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

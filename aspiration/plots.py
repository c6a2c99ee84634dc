"""PNG plots of a results directory: L/Rp against time or pressure, with (S1)/(S2) overlays."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from aspiration.half_space import AVERAGE_CELL, sato_length_over_Rp, theret_length_over_Rp  # noqa: E402


class ResultsError(ValueError):
    """A results directory that cannot be plotted; str() is one line."""


def read_results(directory: Path) -> tuple[dict[str, np.ndarray], dict]:
    csv_path, summary_path = directory / "aspiration.csv", directory / "summary.json"
    if not csv_path.exists():
        raise ResultsError(f"{directory}: no aspiration.csv here (is it a results directory?)")
    rows = list(csv.DictReader(csv_path.open()))
    if not rows:
        raise ResultsError(f"{csv_path}: no converged state yet")
    columns = {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows]) for k in rows[0]}
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    return columns, summary


def plot_length(directory: Path, out: Path | None = None) -> Path:
    """length.png: the computed L/Rp, with Sato (S1) for protocols (the average cell of spec §1
    at the first hold's suction) or Theret (S2) for equilibria (at the scene's E)."""
    columns, summary = read_results(directory)
    inputs = summary.get("inputs", {})
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    if np.all(np.isnan(columns["time_s"])):
        p, L = columns["pressure_Pa"], columns["length_over_Rp"]
        ax.plot(p, L, "o-", ms=3, label="finite elements")
        E = inputs.get("material", {}).get("youngs_modulus_Pa")
        if E:
            ax.plot(p, theret_length_over_Rp(p - p[0], E), "--", label=f"half space (S2), E = {E:g} Pa")
        ax.set_xlabel("suction dp (Pa)")
    else:
        t, L = columns["time_s"], columns["length_over_Rp"]
        ax.plot(t, L, "-", label="finite elements")
        step, start, hold = _first_hold(inputs)
        if step is not None:  # (S1) describes the creep under the step, not what follows
            ts = np.linspace(start, start + hold, 400)
            ax.plot(ts, sato_length_over_Rp(ts - start, step, **AVERAGE_CELL), "--",
                    label=f"Sato (S1), average cell, dp = {step:g} Pa")
        ax.set_xlabel("time (s)")
    ax.set_ylabel("L / Rp")
    ax.grid(alpha=0.3)
    ax.legend()
    path = out or directory / "length.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _first_hold(inputs: dict) -> tuple[float | None, float, float]:
    """(suction, start time, duration) of the first hold under suction, from the protocol."""
    suction, clock = 0.0, 0.0
    for segment in inputs.get("loading", {}).get("protocol") or []:
        if "ramp_to_Pa" in segment:
            suction, clock = segment["ramp_to_Pa"], clock + segment["over_s"]
        elif suction > 0:
            return suction, clock, segment["hold_s"]
        else:
            clock += segment["hold_s"]
    return None, 0.0, 0.0

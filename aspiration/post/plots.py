"""PNG plots of a results directory: L/Rp against time or pressure, with (S1)/(S2) overlays
(length.png), and the deformed cell at a few states (shapes.png, from fields.xdmf)."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from aspiration.io.outline import pipette_outline
from aspiration.io.results import (
    EDGE_MIDPOINTS,
    SUBTRIANGLES,
    FieldsFile,
    ResultsError,
    _DataItem,
    read_fields,
    read_results,
)
from aspiration.model.config import ENERGY_KEYS, Pipette, parse_scene
from aspiration.model.half_space import (
    WALL_FACTOR,
    sato_history_length_over_Rp,
    standard_linear_solid,
    theret_length_over_Rp,
)

log = logging.getLogger("aspiration")


def plot_length(directory: Path, out: Path | None = None, results: tuple[dict, dict] | None = None) -> Path:
    """length.png: L/Rp against the suction (equilibria) or time (protocols), the requested
    states as markers on the thin line of the continuation, with the half-space formulas for this
    run's own material (docs/model.md §1): (S2) at its E; (S1) for a viscoelastic cell through
    the whole protocol; for a biphasic cell (S2) drained and undrained, on a time axis that is
    logarithmic past a tenth of the drainage time. `results`: read_results(directory) if the
    caller has it already."""
    columns, summary = results or read_results(directory)
    scene = parse_scene(summary["inputs"], "inputs") if summary else None
    fig, ax = plt.subplots(figsize=(7.0, 4.6), constrained_layout=True)
    protocol = _is_protocol(columns)
    x = columns["time_s"] if protocol else columns["pressure_Pa"]
    _length_curve(ax, x, columns, "C0", 4.5, "finite elements", "requested states")
    if scene is not None:
        for n, (xs, Ls, style, label) in enumerate(_half_space_curves(scene), 1):
            ax.plot(xs, Ls, style, lw=1.2, color=f"C{n}", label=label)
        if scene.material.model == "biphasic":
            linear = 0.1 * scene.material.drainage_time_s(scene.pipette.inner_radius_um)
            ax.set_xscale("symlog", linthresh=linear)
            ax.set_xlabel(f"time (s), logarithmic past {linear:.2g} s (the drainage time is {10 * linear:.2g} s)")
        ax.set_title(_run_title(scene, summary), fontsize=9)
    if not scene or scene.material.model != "biphasic":
        ax.set_xlabel("time (s)" if protocol else "suction Δp (Pa)")
    ax.set_ylabel("L / Rp")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=2)  # below: the curves stay clear
    path = out or directory / "length.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _is_protocol(columns: dict) -> bool:
    """The run followed a time protocol (its CSV has times), not equilibria."""
    return not np.all(np.isnan(columns["time_s"]))


def _length_curve(ax, x, columns: dict, colour: str, ms: float, line_label, marker_label) -> None:
    """L/Rp against x: every state on a thin line, the requested ones as markers."""
    L, requested = columns["length_over_Rp"], columns["requested"] == 1
    ax.plot(x, L, "-", lw=0.8, color=colour, label=line_label)
    ax.plot(x[requested], L[requested], "o", ms=ms, color=colour, label=marker_label)


def _half_space_curves(scene) -> list[tuple[np.ndarray, np.ndarray, str, str]]:
    """(x, L/Rp, line style, label) of the half-space formulas for this run's material, L from
    the tare as in the run."""
    m, loading, phi = scene.material, scene.loading, f"Φ = {WALL_FACTOR:g}"
    tare = loading.tare_pressure_Pa
    if loading.protocol is None:
        p = np.linspace(tare, max(loading.pressures_Pa), 200)
        return [
            (
                p,
                theret_length_over_Rp(p - tare, m.youngs_modulus_Pa),
                "--",
                f"half space (S2), {phi}, E = {m.youngs_modulus_Pa:g} Pa",
            )
        ]
    times, suctions = loading.suction_history()
    t = np.unique(np.concatenate([np.linspace(0.0, times[-1], 600), np.geomspace(1e-4, times[-1], 300), times]))
    dp = np.interp(t, times, suctions) - tare  # a step's time shows the value after it
    if m.model == "biphasic":
        solid = m.shear_modulus_Pa * (1 + (m.beta or 0.0))  # the skeleton's instantaneous shear modulus
        return [
            (
                t,
                theret_length_over_Rp(dp, 3 * solid),
                ":",
                f"half space (S2), {phi}, undrained: incompressible, E = 3 G = {3 * solid:.4g} Pa",
            ),
            (
                t,
                theret_length_over_Rp(dp, m.youngs_modulus_Pa),
                "--",
                f"half space (S2), {phi}, drained: E = {m.youngs_modulus_Pa:g} Pa of the skeleton",
            ),
        ]
    sls = standard_linear_solid(m.youngs_modulus_Pa, m.beta, m.relaxation_time_s)
    return [
        (
            t,
            sato_history_length_over_Rp(t, times, suctions, **sls),
            "--",
            f"half space (S1), {phi}, this cell: k1 = {sls['k1_Pa']:.4g} Pa, k2 = {sls['k2_Pa']:.4g} Pa, "
            f"τ = {sls['tau_s']:.3g} s",
        )
    ]


def _run_title(scene, summary: dict) -> str:
    """The run's parameters, and how it ended if it did not complete."""
    m, c = scene.material, scene
    energy = ", ".join([m.energy, *(f"{key} = {getattr(m, key):g}" for key in ENERGY_KEYS[m.energy])])
    parts = [f"{m.model} ({energy}): E = {m.youngs_modulus_Pa:g} Pa, ν = {m.poissons_ratio:g}"]
    if getattr(m, "beta", None) is not None:
        parts.append(f"β = {m.beta:g}, λ = {m.relaxation_time_s:g} s")
    if m.model == "biphasic":
        parts.append(f"k = {m.permeability_m4_per_Ns:.3g} m⁴/(N·s)")
    geometry = (
        f"Dc = {c.cell.diameter_um:g} µm, Dp = {c.pipette.inner_diameter_um:g} µm, "
        f"tare {c.loading.tare_pressure_Pa:g} Pa"
    )
    title = ", ".join(parts) + "\n" + geometry
    status = summary.get("status", "completed")
    if status != "completed":
        final = summary.get("final") or {}
        where = f"t = {final['time_s']:g} s" if "time_s" in final else f"{final.get('pressure_Pa', 0):g} Pa"
        title += f"\nrun {status} at {where}: the curve ends there"
    return title


# --- cell-shape snapshots (shapes.png) ------------------------------------------------------

DEFAULT_FIELD = "cauchy_stress_Pa"  # a tensor is drawn as its von Mises equivalent stress
TENSOR_COMPONENTS = {"rr": 0, "rz": 1, "zr": 3, "zz": 4, "tt": 8}  # (r, z, theta) order, row-major
VECTOR_COMPONENTS = {"r": 0, "z": 1}
UNIT_SUFFIXES = {"_um_per_s": "µm/s", "_Pa": "Pa", "_um": "µm", "_s": "s"}  # of the names in fields.xdmf
ODD_UNDER_MIRROR = {"r", "rz", "zr"}  # change sign in the mirror image r -> -r


@dataclass(frozen=True)
class FieldChoice:
    """What colours the cell: an array of fields.xdmf, maybe one component of it."""

    name: str
    component: str | None  # None: a scalar as it is, a vector's magnitude, a tensor's von Mises
    size: int  # components stored per node

    @property
    def label(self) -> str:
        quantity, unit = self.name, ""
        for suffix, shown in UNIT_SUFFIXES.items():
            if self.name.endswith(suffix):
                quantity, unit = self.name[: -len(suffix)], f" ({shown})"
                break
        quantity = quantity.replace("_", " ").replace("cauchy", "Cauchy").replace("maxwell", "Maxwell")
        if self.from_tare:
            quantity += " from the tare"
        if self.component is not None:
            what = f"{quantity}, {self.component.replace('tt', 'θθ')}"
        elif self.size == 9:
            what = f"{quantity}, von Mises"
        elif self.size > 1:
            what = f"{quantity}, magnitude"
        else:
            what = quantity
        return what + unit

    @property
    def from_tare(self) -> bool:
        """Drawn as the change from the tare, where L is measured from (the displacement)."""
        return self.name == "displacement_um"

    @property
    def nonnegative(self) -> bool:
        """A von Mises stress, a magnitude, a contact pressure: its colour scale starts at 0."""
        return (self.component is None and self.size > 1) or self.on_surface

    @property
    def on_surface(self) -> bool:
        """Nonzero on the cell's surface only: drawn along the outline."""
        return self.name == "contact_pressure_Pa"

    def values(self, data: np.ndarray) -> np.ndarray:
        if self.component is not None:
            return data[:, (TENSOR_COMPONENTS if self.size == 9 else VECTOR_COMPONENTS)[self.component]]
        if self.size == 1:
            return data[:, 0]
        if self.size == 9:  # sqrt(3/2 s:s), s the deviator of the full 3x3 (r, z, theta) stress
            sigma = data.reshape(-1, 3, 3)
            s = sigma - np.trace(sigma, axis1=1, axis2=2)[:, None, None] * np.eye(3) / 3
            return np.sqrt(1.5 * np.einsum("nij,nij->n", s, s))
        return np.linalg.norm(data[:, :2], axis=1)  # the third component of a 2D vector is 0

    def mirrored(self, values: np.ndarray) -> np.ndarray:
        """The values of the mirror image r -> -r (radial parts change sign)."""
        return -values if self.component in ODD_UNDER_MIRROR else values


def choose_field(fields: FieldsFile, spec: str | None) -> FieldChoice:
    """`NAME` (a tensor as von Mises, a vector as magnitude) or `NAME.COMPONENT`: rr, rz, zz, tt
    of a tensor, r or z of a vector. One-line ResultsError naming the choices otherwise."""
    spec = spec or (DEFAULT_FIELD if DEFAULT_FIELD in fields.series else "displacement_um")
    sizes = {name: _size(snaps) for name, snaps in fields.series.items()}
    name, component = spec, None
    if spec not in sizes and "." in spec:
        name, component = spec.rsplit(".", 1)
    size = sizes.get(name)
    allowed = TENSOR_COMPONENTS if size == 9 else VECTOR_COMPONENTS if size in (2, 3) else {}
    if size is None or (component is not None and component not in allowed):
        raise ResultsError(f"--field {spec}: fields.xdmf has no such field; choose one of {_choices(sizes)}")
    return FieldChoice(name, component, size)


def _size(snapshots: dict[float, _DataItem]) -> int:
    shape = next(iter(snapshots.values())).shape
    return shape[1] if len(shape) > 1 else 1


def _choices(sizes: dict[str, int]) -> str:
    listed = {9: "[.rr|.rz|.zz|.tt]", 2: "[.r|.z]", 3: "[.r|.z]"}
    return ", ".join(name + listed.get(size, "") for name, size in sorted(sizes.items()))


def _fill_axis_nans(values: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Nodal values that are NaN (the stresses on the axis, where u_r/r is 0/0 at the nodes)
    replaced by the mean over the cells around them, for drawing only."""
    bad = ~np.isfinite(values)
    if not bad.any():
        return values
    values = values.copy()
    cell_values = values[cells]
    ok = np.isfinite(cell_values)
    count = ok.sum(axis=1)
    means = np.where(count > 0, np.where(ok, cell_values, 0.0).sum(axis=1) / np.maximum(count, 1), 0.0)
    total, weight = np.zeros(len(values)), np.zeros(len(values))
    np.add.at(total, cells, np.broadcast_to(means[:, None], cells.shape))
    np.add.at(weight, cells, np.broadcast_to((count > 0)[:, None].astype(float), cells.shape))
    fill = bad & (weight > 0)
    values[fill] = total[fill] / weight[fill]
    log.debug("shapes: %d NaN nodal values (on the axis) drawn as their neighbours' mean", int(bad.sum()))
    return values


def _matching_time(t: float, available: list[float]) -> float | None:
    best = min(available, key=lambda a: abs(a - t))
    return best if abs(best - t) <= 1e-6 * max(1.0, abs(t)) else None


def default_times(available: list[float], inputs: dict) -> list[float]:
    """The tare (0), then for protocols the end of the first ramp and of the hold after it, for
    equilibria the middle and the last requested pressure (XDMF time k is the k-th of them);
    a run that stopped early shows its last snapshot instead of the ones it did not reach."""
    loading = inputs.get("loading", {})
    wanted = [0.0]
    if loading.get("protocol"):
        clock, ramp_end = 0.0, None
        for segment in loading["protocol"]:
            clock += segment.get("over_s", segment.get("hold_s", 0.0))
            if ramp_end is None and "ramp_to_Pa" in segment:
                ramp_end = clock
                wanted.append(clock)
            elif ramp_end is not None and "hold_s" in segment:
                wanted.append(clock)
                break
    else:
        n = len(loading.get("pressures_Pa") or [])
        wanted += [float((n - 1) // 2 + 1), float(n)] if n else []
    chosen = [m for t in wanted if (m := _matching_time(t, available)) is not None]
    if len(chosen) < len(wanted) and available[-1] not in chosen:
        chosen.append(available[-1])
    return sorted(set(chosen))


@dataclass
class _Panel:
    points: np.ndarray  # (2N, 2) deformed r, z in um: the nodes, then their mirror images
    cells: np.ndarray  # (2C, 6 or 9) the P2 cells of both halves
    values: np.ndarray  # (2N,)
    title: str


def plot_shapes(
    directory: Path, field: str | None = None, times: list[float] | None = None, out: Path | None = None
) -> Path:
    """shapes.png: the deformed cell and the pipette wall in the r-z plane (mirrored about the
    axis) at a few states, side by side on the same axes, coloured by one field."""
    return draw_shapes(plan_shapes(directory, field, times), out or directory / "shapes.png")


@dataclass
class ShapesPlan:
    """What shapes.png shows, read and checked before anything is written."""

    fields: FieldsFile
    choice: FieldChoice
    times: list[float]
    columns: dict[str, np.ndarray]
    summary: dict
    clip: bool = False  # the colour scale stops below a few peaks (see _colour_scale)


def plan_shapes(
    directory: Path,
    field: str | None = None,
    times: list[float] | None = None,
    results: tuple[dict, dict] | None = None,
    clip: bool = False,
) -> ShapesPlan:
    """The field and the snapshots of shapes.png: ResultsError (NoFields without fields.xdmf)
    for a field or a time the results do not have. `results`: read_results(directory) if
    the caller has it already."""
    columns, summary = results or read_results(directory)
    fields = read_fields(directory, summary)
    choice = choose_field(fields, field)
    available = [t for t in fields.times if t in fields.series["displacement_um"] and t in fields.series[choice.name]]
    if not available:
        raise ResultsError(f"{fields.xdmf}: no snapshot holds both displacement_um and {choice.name}")
    if times:
        chosen = []
        for t in times:
            if (m := _matching_time(t, available)) is None:
                raise ResultsError(
                    f"--times {t:g}: fields.xdmf has no snapshot then (it has {', '.join(f'{a:g}' for a in available)})"
                )
            chosen.append(m)
    else:
        chosen = default_times(available, summary.get("inputs", {}))
    return ShapesPlan(fields, choice, chosen, columns, summary, clip)


def draw_shapes(plan: ShapesPlan, path: Path) -> Path:
    fields, choice, summary = plan.fields, plan.choice, plan.summary
    panels = shape_panels(plan)
    wall = _pipette_wall_um(summary)
    scale = _colour_scale(panels, fields.topology, choice, plan.clip)
    title = _run_title(parse_scene(summary["inputs"], "inputs"), summary) if summary else ""
    _draw(panels, fields.topology, wall, _limits(panels, wall, summary), scale, choice, title, path)
    return path


def shape_panels(plan: ShapesPlan) -> list[_Panel]:
    """One panel per snapshot: the deformed cell and its mirror image, with the values drawn
    (a field drawn from the tare has the tare's values subtracted)."""
    fields, choice, columns, summary = plan.fields, plan.choice, plan.columns, plan.summary
    n = len(fields.nodes_um)
    tare = fields.values(choice.name, fields.times[0]) if choice.from_tare else 0.0
    panels = []
    for t in plan.times:
        x = fields.nodes_um + fields.values("displacement_um", t)[:, :2]
        v = _fill_axis_nans(choice.values(fields.values(choice.name, t) - tare), fields.cells)
        panels.append(
            _Panel(
                np.vstack([x, x * (-1.0, 1.0)]),
                np.vstack([fields.cells, fields.cells + n]),
                np.concatenate([v, choice.mirrored(v)]),
                _state_title(t, columns, summary),
            )
        )
    return panels


def _state_title(t: float, columns: dict[str, np.ndarray], summary: dict) -> str:
    """'tare' or the suction and L of the CSV row written with that snapshot: the row at that
    time, or for equilibria the t-th requested row (t + 0.5: the last row of a run cut short)."""
    requested = np.flatnonzero(columns["requested"] == 1)
    protocol = bool(summary.get("inputs", {}).get("loading", {}).get("protocol"))
    if protocol:
        row = int(np.argmin(np.abs(columns["time_s"] - t)))
    elif t != round(t):
        row = len(columns["requested"]) - 1
    else:
        row = requested[round(t)] if 0 <= round(t) < len(requested) else None
    when = f"t = {t:g} s" if protocol else ""
    if row is None:
        return when or f"state {t:g}"
    p, L = columns["pressure_Pa"][row], columns["length_um"][row]
    what = f"tare, suction {p:g} Pa" if t == 0 else f"suction {p:g} Pa, L = {L:.2f} µm"
    return f"{when}: {what}" if when else what


def _pipette_wall_um(summary: dict) -> np.ndarray:
    """The wall section at r > 0 as a closed polygon (r, z) in um (aspiration.io.outline's shape),
    cut at a height far above any plot."""
    return np.array(pipette_outline(Pipette.model_validate(summary["inputs"]["pipette"]), 100.0))


def _limits(panels: list[_Panel], wall: np.ndarray, summary: dict) -> tuple[float, float, float, float]:
    """(r_min, r_max, z_min, z_max) in um, the same for every panel: the whole cell at every
    state shown, the wall, and some of the bore above the highest tip."""
    rp = float(summary["scales"]["Rp_um"])
    points = np.vstack([p.points for p in panels])
    half = 1.05 * max(np.abs(points[:, 0]).max(), wall[:, 0].max())
    span = points[:, 1].max() - points[:, 1].min()
    return -half, half, points[:, 1].min() - 0.04 * span, max(points[:, 1].max() + 0.6 * rp, 1.2 * rp)


AREA_QUANTILE = 0.995  # --clip: the colour scale ends here (by cell area) when a few peaks lie far above it


@dataclass(frozen=True)
class ColourScale:
    low: float
    high: float
    extend: str  # the colour bar's arrows: "neither" unless clipped
    cmap: str
    data_low: float  # the range of the values drawn, clipped or not
    data_high: float

    @property
    def label(self) -> str:
        text = f"range {self.data_low:.4g} to {self.data_high:.4g}"
        return text + (
            f"; colours clipped to {self.low:.4g} to {self.high:.4g} (--clip)" if self.extend != "neither" else ""
        )


def _colour_scale(panels: list[_Panel], topology: str, choice: FieldChoice, clip: bool = False) -> ColourScale:
    """Shared by all panels: a diverging map about 0 for a field of both signs, else a
    sequential one, over the whole range of the values. With clip: the contact corner
    concentrates stress in a spot of a few nodes far above the rest of the cell, and the scale
    then stops at the magnitude exceeded on only 0.5% of the drawn area (the colour bar shows
    an arrow and its label says so)."""
    values, weights = [], []
    for panel in panels:
        sub = panel.cells[:, np.array(SUBTRIANGLES[topology])].reshape(-1, 3)
        a, b, c = (panel.points[sub[:, k]] for k in range(3))
        area = 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
        weight = np.zeros(len(panel.values))
        np.add.at(weight, sub, np.repeat(area[:, None] / 3, 3, axis=1))
        values.append(panel.values)
        weights.append(weight)
    values, weights = np.concatenate(values), np.concatenate(weights)
    finite = np.isfinite(values)
    values, weights = values[finite], weights[finite]
    if not len(values):
        return ColourScale(0.0, 1.0, "neither", "viridis", math.nan, math.nan)
    lo, hi = data_lo, data_hi = float(values.min()), float(values.max())
    if clip and not choice.on_surface and weights.sum() > 0:  # a surface field has no area: its peaks are the picture
        order = np.argsort(np.abs(values))
        cumulative = np.cumsum(weights[order]) / weights.sum()
        cap = float(np.abs(values[order][min(np.searchsorted(cumulative, AREA_QUANTILE), len(order) - 1)]))
        if cap < 0.67 * max(-lo, hi):
            lo, hi = max(lo, -cap), min(hi, cap)
    extend = {(True, True): "both", (True, False): "min", (False, True): "max"}.get(
        (lo > values.min(), hi < values.max()), "neither"
    )
    if lo < 0 < hi and min(-lo, hi) > 0.05 * max(-lo, hi):
        bound = max(-lo, hi)
        return ColourScale(-bound, bound, extend, "coolwarm", data_lo, data_hi)
    if choice.nonnegative:
        lo = 0.0
    return ColourScale(lo, hi if hi > lo else lo + max(abs(lo), 1.0) * 1e-3, extend, "viridis", data_lo, data_hi)


def _draw(
    panels: list[_Panel],
    topology: str,
    wall: np.ndarray,
    limits,
    scale: ColourScale,
    choice: FieldChoice,
    title: str,
    path: Path,
) -> None:
    """The cells are pictures rendered offscreen by pyvista from the quadratic cells themselves
    (VTK subdivides them, so the curved boundary and the P2 field show as they are); where VTK
    cannot render (no EGL or OSMesa library), matplotlib draws the cells' straight sub-triangles
    instead. matplotlib lays out the panels, the axes in um, the wall, the outline and the colour
    bar in either case: VTK's own 2D axes (cube axes) label only some subplots, at unround ticks."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    r0, r1, z0, z1 = limits
    clim, cmap = (scale.low, scale.high), scale.cmap
    panel_in = 3.4
    size = (panel_in * len(panels) + 1.2, panel_in * (z1 - z0) / (r1 - r0) + 1.0)
    fig, axes = plt.subplots(
        1, len(panels), figsize=size, sharex=True, sharey=True, constrained_layout=True, squeeze=False
    )
    try:
        images = _pyvista_images(
            panels, topology, limits, clim, None if choice.on_surface else cmap, width_px=int(2 * 150 * panel_in)
        )
    except Exception as exc:
        log.warning(
            "shapes.png: pyvista could not render offscreen (%s: %s); drawing with matplotlib", type(exc).__name__, exc
        )
        images = None
    for i, (ax, panel) in enumerate(zip(axes[0], panels)):
        if images is not None:
            ax.imshow(images[i], extent=(r0, r1, z0, z1), origin="upper", interpolation="antialiased", zorder=1)
        else:
            _tripcolor(ax, panel, topology, choice, clim, cmap)
        _outline_and_wall(ax, panel, topology, wall, choice, clim, cmap)
        ax.set(xlim=(r0, r1), ylim=(z0, z1), aspect="equal", xlabel="r (µm)")
        ax.set_title(panel.title, fontsize=9)
    axes[0, 0].set_ylabel("z (µm)")
    fig.colorbar(
        ScalarMappable(Normalize(*clim), cmap),
        ax=axes[0].tolist(),
        label=f"{choice.label}\n{scale.label}",
        shrink=0.85,
        extend=scale.extend,
    )
    if title:
        fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=150)
    plt.close(fig)


def _tripcolor(ax, panel: _Panel, topology: str, choice: FieldChoice, clim, cmap) -> None:
    """matplotlib's picture of the cells, from their straight sub-triangles."""
    import matplotlib.tri as mtri
    from matplotlib.colors import ListedColormap

    sub = panel.cells[:, np.array(SUBTRIANGLES[topology])].reshape(-1, 3)
    mesh = mtri.Triangulation(panel.points[:, 0], panel.points[:, 1], sub)
    if choice.on_surface:
        ax.tripcolor(mesh, facecolors=np.zeros(len(sub)), cmap=ListedColormap([CELL_GREY]), zorder=1)
    else:
        values = np.nan_to_num(panel.values, nan=clim[0])
        ax.tripcolor(mesh, values, shading="gouraud", cmap=cmap, vmin=clim[0], vmax=clim[1], rasterized=True, zorder=1)


def _outline_and_wall(ax, panel: _Panel, topology: str, wall: np.ndarray, choice: FieldChoice, clim, cmap) -> None:
    """The cell's outline (coloured by a surface field, drawn above the wall where the contact
    is), both halves of the pipette wall and the axis."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize
    from matplotlib.patches import Polygon

    segments, values = _outline(panel, topology)
    if choice.on_surface:
        outline = LineCollection(
            segments, array=values, cmap=cmap, norm=Normalize(*clim), lw=3.5, capstyle="round", zorder=4
        )
    else:
        outline = LineCollection(segments, colors="black", lw=0.8, zorder=2)
    ax.add_collection(outline)
    for side in (1.0, -1.0):
        polygon = np.column_stack([side * wall[:, 0], wall[:, 1]])
        ax.add_patch(Polygon(polygon, closed=True, zorder=3, facecolor="#b4b4b4", edgecolor="black", lw=1.0))
    ax.axvline(0.0, color="0.35", lw=0.6, ls=(0, (6, 4)), zorder=2)


def _outline(panel: _Panel, topology: str, pieces: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """The cell's surface, axis left out, as straight segments along each quadratic edge (its
    P2 interpolation sampled `pieces` times) with the value at each segment's middle: (S, 2, 2)
    and (S,)."""
    triples = panel.cells[:, np.array(EDGE_MIDPOINTS[topology])][..., [1, 0, 2]].reshape(-1, 3)  # (a, mid, b)
    ends = np.sort(triples[:, [0, 2]], axis=1)
    _, first, count = np.unique(ends, axis=0, return_index=True, return_counts=True)
    edges = triples[first[count == 1]]
    r = np.abs(panel.points[:, 0])
    edges = edges[~((r[edges[:, 0]] < 1e-9 * r.max()) & (r[edges[:, 2]] < 1e-9 * r.max()))]
    s = np.linspace(0.0, 1.0, pieces + 1)
    points = np.einsum("sk,ekd->esd", _edge_basis(s), panel.points[edges])  # (E, pieces + 1, 2)
    values = np.einsum("sk,ek->es", _edge_basis((s[:-1] + s[1:]) / 2), panel.values[edges])
    segments = np.stack([points[:, :-1], points[:, 1:]], axis=2)  # (E, pieces, 2, 2)
    return segments.reshape(-1, 2, 2), values.ravel()


def _edge_basis(s: np.ndarray) -> np.ndarray:
    """The quadratic Lagrange basis of an edge (end a, middle, end b) at s in [0, 1]."""
    return np.column_stack([(1 - s) * (1 - 2 * s), 4 * s * (1 - s), s * (2 * s - 1)])


CELL_GREY = "#e4e4e4"
VTK_CELL_TYPES = {"Triangle_6": 22, "Quadrilateral_9": 28}  # VTK_QUADRATIC_TRIANGLE, VTK_BIQUADRATIC_QUAD


def _pyvista_images(
    panels: list[_Panel], topology: str, limits, clim, cmap: str | None, width_px: int
) -> list[np.ndarray]:
    """One RGBA picture per panel of exactly the window `limits` (transparent around the cell);
    cmap None: the cell in plain grey."""
    from vtkmodules.vtkCommonCore import vtkLogger

    # Without a display, VTK first tries X and says so on stderr, then renders through EGL.
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
    import pyvista as pv

    r0, r1, z0, z1 = limits
    height_px = round(width_px * (z1 - z0) / (r1 - r0))
    plotter = pv.Plotter(off_screen=True, window_size=(width_px, height_px))
    images = []
    try:
        for panel in panels:
            plotter.clear_actors()
            cells = np.column_stack([np.full(len(panel.cells), panel.cells.shape[1]), panel.cells]).ravel()
            grid = pv.UnstructuredGrid(
                cells,
                np.full(len(panel.cells), VTK_CELL_TYPES[topology], np.uint8),
                np.column_stack([panel.points, np.zeros(len(panel.points))]),
            )
            grid.point_data["value"] = panel.values
            surface = grid.extract_surface(nonlinear_subdivision=3, algorithm="dataset_surface")
            if cmap is None:
                plotter.add_mesh(surface, color=CELL_GREY, lighting=False)
            else:
                plotter.add_mesh(
                    surface,
                    scalars="value",
                    cmap=cmap,
                    clim=clim,
                    show_scalar_bar=False,
                    interpolate_before_map=True,
                    lighting=False,
                    nan_color="lightgrey",
                )
            camera = plotter.camera
            camera.parallel_projection = True
            centre = (0.5 * (r0 + r1), 0.5 * (z0 + z1))
            camera.focal_point, camera.position, camera.up = (*centre, 0.0), (*centre, 10.0 * (r1 - r0)), (0, 1, 0)
            camera.parallel_scale = 0.5 * (z1 - z0)  # half the picture's height, in um
            plotter.renderer.ResetCameraClippingRange()
            images.append(np.asarray(plotter.screenshot(transparent_background=True, return_img=True)))
    finally:
        plotter.close()
    return images


# --- a sweep's curves (sweep.png) -----------------------------------------------------------


def plot_sweep(scenes: list[tuple[str, Path]], path: Path) -> Path:
    """sweep.png: L/Rp of every scene (label, results directory) on one set of axes, against
    dp/E (the total suction over the scene's E) for equilibria or against time for protocols;
    the requested states as markers on the thin line of the continuation. Scenes that wrote no
    state yet, or no summary yet (still running), are left out."""
    fig, ax = plt.subplots(figsize=(7.0, 4.6), constrained_layout=True)
    kinds = set()
    for n, (label, directory) in enumerate(scenes):
        try:
            columns, summary = read_results(directory)
        except ResultsError:
            continue
        if "inputs" not in summary:  # its summary.json comes when the run ends
            continue
        protocol = _is_protocol(columns)
        kinds.add(protocol)
        E = summary["inputs"]["material"]["youngs_modulus_Pa"]
        x = columns["time_s"] if protocol else columns["pressure_Pa"] / E
        status = summary.get("status", "completed")
        _length_curve(ax, x, columns, f"C{n % 10}", 4, None, label + ("" if status == "completed" else f" ({status})"))
    ax.set_xlabel(
        {True: "time (s)", False: "suction Δp / E"}.get(next(iter(kinds)), "")
        if len(kinds) == 1
        else "time (s) or suction Δp / E"
    )
    ax.set_ylabel("L / Rp")
    ax.set_title(f"{len(scenes)} scenes: L/Rp {'against time' if kinds == {True} else 'against Δp/E'}", fontsize=9)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncols=2 if len(scenes) > 8 else 1)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path

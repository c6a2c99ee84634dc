"""The measured curve: reading, validating and locating the CSV of a fit."""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aspiration.model.config import Scene, read_text

log = logging.getLogger("aspiration")


COLUMNS = {"creep": ("time_s", "length_um"), "equilibria": ("pressure_Pa", "length_um")}
MAX_DATA_BYTES = 64 << 20  # a measured curve is kilobytes; past this it is not one


class DataError(ValueError):
    """A data file that cannot be fitted; str() is one line."""


class FitFailed(RuntimeError):
    """The fit could not be carried out; str() is one line."""


# -- data -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Measured:
    kind: str  # "creep" or "equilibria"
    x: np.ndarray  # time_s or pressure_Pa
    length_um: np.ndarray
    source: str

    @property
    def x_name(self) -> str:
        return COLUMNS[self.kind][0]


def read_data(path: Path) -> Measured:
    """The CSV as numbers, with one line naming the row and the fix for anything unusable.
    Lines starting with '#' are comments."""
    text = read_text(
        path,
        MAX_DATA_BYTES,
        DataError,
        missing="no such file (fit.data: a relative path is relative to the config file's folder)",
    )
    lines = [
        (n, line) for n, line in enumerate(text.splitlines(), 1) if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise DataError(
            f"{path}: empty file: give a header time_s,length_um (creep) or pressure_Pa,length_um "
            "(equilibria), then one row per point"
        )
    names = [c.strip() for c in next(csv.reader([lines[0][1]]))]
    kind = _kind(names, path)
    if len(lines) == 1:
        raise DataError(f"{path}: no rows below the header '{lines[0][1].strip()}': give one row per point")
    wanted = [names.index(c) for c in COLUMNS[kind]]
    table = np.array([_row(path, n, line, names, wanted) for n, line in lines[1:]])
    data = Measured(kind, table[:, 0], table[:, 1], str(path))
    _check_rows(data, [n for n, _ in lines[1:]])
    return data


def _kind(names: list[str], path: Path) -> str:
    found = [kind for kind, columns in COLUMNS.items() if all(c in names for c in columns)]
    if len(found) == 1:
        return found[0]
    if found:
        raise DataError(
            f"{path}: has both time_s and pressure_Pa columns: keep time_s (creep) or pressure_Pa (equilibria)"
        )
    raise DataError(
        f"{path}: missing columns: need time_s,length_um (creep) or pressure_Pa,length_um "
        f"(equilibria); the header has {','.join(names)}"
    )


def _row(path: Path, number: int, line: str, names: list[str], wanted: list[int]) -> list[float]:
    fields = next(csv.reader([line]))
    if len(fields) != len(names):
        raise DataError(f"{path} line {number}: {len(fields)} values for {len(names)} columns ({','.join(names)})")
    values = []
    for i in wanted:
        raw = fields[i].strip()
        try:
            value = float(raw)
        except ValueError:
            raise DataError(f"{path} line {number}: {names[i]} = {raw!r} is not a number") from None
        if not math.isfinite(value):
            raise DataError(f"{path} line {number}: {names[i]} = {raw} must be a finite number")
        values.append(value)
    return values


def _check_rows(data: Measured, numbers: list[int]) -> None:
    where = lambda i: f"{data.source} line {numbers[i]}"  # noqa: E731
    for i, L in enumerate(data.length_um):
        if L < 0:
            raise DataError(
                f"{where(i)}: length_um = {L:g} is negative: L is measured from the tare state "
                "(drop the row or shift the lengths)"
            )
    if data.kind == "equilibria":
        for i, p in enumerate(data.x):
            if p <= 0:
                raise DataError(f"{where(i)}: pressure_Pa = {p:g} must be > 0 (suction below the bath)")
        return
    for i, t in enumerate(data.x):
        if t < 0:
            raise DataError(f"{where(i)}: time_s = {t:g} is negative: time 0 is the start of the suction ramp")
        if i and t <= data.x[i - 1]:
            raise DataError(
                f"{where(i)}: time_s = {t:g} does not increase (the row before has {data.x[i - 1]:g}): "
                "give the rows in time order, each time once"
            )


def check_data(data: Measured, scene: Scene) -> None:
    """What a valid CSV must also agree with in the scene."""
    model, fitted = scene.material.model, scene.fit.parameters.fitted
    if data.kind == "creep" and model != "viscoelastic":
        raise DataError(
            f"fit.data: {data.source} is a creep curve (time_s) but material.model = '{model}' has no "
            "time dependence: use model: viscoelastic with loading.protocol"
        )
    if data.kind == "equilibria" and model != "elastic":
        raise DataError(
            f"fit.data: {data.source} holds equilibria (pressure_Pa) but material.model = '{model}': "
            "use model: elastic, or a time_s,length_um creep curve"
        )
    if len(data.x) <= len(fitted):
        raise DataError(
            f"fit.data: {data.source} has {len(data.x)} rows for {len(fitted)} parameters: "
            "give more rows than parameters (the scatter needs at least one left over)"
        )
    if data.kind == "creep" and data.x[-1] > scene.loading.duration_s * (1 + 1e-12):
        raise DataError(
            f"fit.data: time_s = {data.x[-1]:g} in {data.source} is after the end of loading.protocol "
            f"({scene.loading.duration_s:g} s): lengthen the hold"
        )
    tare = scene.loading.tare_pressure_Pa
    if data.kind == "equilibria" and data.x.min() < tare:
        raise DataError(
            f"fit.data: pressure_Pa = {data.x.min():g} in {data.source} is below loading.tare_pressure_Pa "
            f"= {tare:g}: L is measured from the tare state"
        )


def data_path(config: Path, scene: Scene) -> Path:
    """fit.data, relative to the folder of the config file (the two travel together)."""
    path = Path(scene.fit.data).expanduser()
    return path if path.is_absolute() else config.parent / path

"""Is a stop the mesh's or the model's? A stopped equilibrium run is repeated on finer meshes,
and a run whose contact outgrew its fine mouth band on a wider band.

A continuation that stops has either met a limit of the model (the small cell drawn in, (S4)'s
volumetric energy letting the lip crush the surface) or a limit of its mesh (the elements under
the lip). Only refinement tells them apart (docs/robustness.md): a stop that moves with the mesh
is numerical, one that stays put under two refinements is the model's. So `aspirate run` repeats
a stopped run with every element size divided by sqrt 2, up to `solver.refine_on_stop`
times, and keeps the first run that completes.

The fine mesh covers the mouth band (`mesh.mouth_band_over_Rp` of the surface beyond the point
that first touched the lip); beyond it the elements grow to the bulk's. A cell aspirated far
enough brings material from beyond the band onto the lip, and a stop there is the coarse mesh's
by construction. So where the material on the glass at any state of the run
(`State.contact_reach`) came from within `BAND_EDGE_OVER_RP` of the band's end, the run is
repeated first on the same sizes with the band widened past it, and only runs whose contact
stayed inside their band are compared. A run that completed so is repeated the same way: its L
carries the coarse mesh's error from where the contact reached the band's end (up to 2.1% at
700 Pa on the envelope of docs/robustness.md), and the wider band's run is the result. Where every
level stops, the highest suctions reached are compared (`converges`): if they agree, the stop is
reported as the model's, else as the mesh's. Each earlier attempt's files are kept under
attempts/ in the output. The API's `solve` does not repeat anything: it solves the scene on the
mesh it describes. A fit (aspiration.studies.fit) widens its band by the same rule, judged on
the states its data need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from aspiration.model.config import Scene
from aspiration.model.wall import cell_placement
from aspiration.solver.quantities import BAND_EDGE_OVER_RP, outgrew

# Differences of the stop's suction between levels that are this small (relative) are within what
# the load path alone moves a stop by on one mesh (E 260 Pa, nu 0.3, Dc/Dp 2: 273.5-278 Pa)
PATH_NOISE = 0.01
# and no difference above this: a first refinement that moves the stop by more is not yet in the
# range where the differences shrink geometrically (E 260 Pa, nu 0.5, Dc/Dp 2 on the 1 Rp band:
# 482, 545, 541 Pa, which a wider band moved to 600 Pa)
STOP_AGREEMENT = 0.05
# BAND_EDGE_OVER_RP: E 260 Pa, nu 0.5, Dc/Dp 2 stopped with contact from 1.24 Rp of a 1 Rp band
# and from 1.94 Rp of a 2 Rp one
BAND_AHEAD_OVER_RP = 1.0  # a widened band reaches this far past that material, rounded up to 0.5 Rp
MAX_WIDENINGS = 2
# nu >= 0.499 (kappa about 500 G and more): where the P2/P1 pair gives way under the lip's squeeze
# and the volume least squares made the incompressible small cell's stop converge (docs/robustness.md)
STIFF_IN_VOLUME_NU = 0.499
INCOMPRESSIBLE_REMEDY = (
    "; for a cell this close to incompressible, mesh.volume_least_squares_over_G: 10 with "
    "solver.refine_on_stop: 3 holds the volume element by element, and made such a stop converge "
    "(docs/robustness.md)"
)


def refined(scene: Scene, level: int, band_over_Rp: float | None = None) -> Scene:
    """The scene with every element size (mouth, tongue, surface layer, bulk) divided by
    sqrt(2)^level, and its mouth band widened to band_over_Rp (the contact-candidate surface
    then reaches BAND_AHEAD_OVER_RP beyond it). The bulk too: at L/Rp > 3 the material under the
    lip comes from beyond the mouth band, where the sizes grade to the bulk's (refining the band
    alone moved a stop of E 260 Pa, nu 0.3, Dc/Dp 3 from 643 to 688 Pa; refining everything
    completed it)."""
    mesh, factor = scene.mesh, 0.5 ** (level / 2)  # level 2 halves every size exactly
    update = {
        key: getattr(mesh, key) * factor
        for key in ("mouth_size_over_Rp", "tongue_size_over_Rp", "surface_size_over_Rp", "bulk_size_over_Rp")
        if getattr(mesh, key) is not None and level > 0
    }
    if band_over_Rp is not None and band_over_Rp > mesh.mouth_band_over_Rp:
        update["mouth_band_over_Rp"] = band_over_Rp
        update["contact_margin_over_Rp"] = max(mesh.contact_margin_over_Rp, band_over_Rp + BAND_AHEAD_OVER_RP)
    return scene.model_copy(update={"mesh": mesh.model_copy(update=update)}) if update else scene


@dataclass(frozen=True)
class Attempt:
    """One run of the check: its mesh level and mouth band, outcome, the highest suction reached
    (0 if it reached no state: the seating failed), and the farthest the material on the glass
    came from over the run (State.contact_reach: past the peak too, whose fall length control
    judges)."""

    level: int
    mouth_size_over_Rp: float
    band_over_Rp: float
    status: str
    reached_Pa: float
    length_over_Rp: float
    contact_reach_over_Rp: float

    @property
    def outgrew_band(self) -> bool:
        """The coarse mesh beyond the band came onto the lip: a stop there says nothing about the
        model, and a completed run's L carries the coarse mesh's error from there on."""
        return self.reached_Pa > 0 and outgrew(self.contact_reach_over_Rp, self.band_over_Rp)

    def label(self, first_band: float) -> str:
        """For the verdict: the band only where the check widened it from first_band."""
        reached = f"{self.reached_Pa:.1f} Pa" if self.reached_Pa > 0 else "no state"
        band = f" (band {self.band_over_Rp:g} Rp)" if self.band_over_Rp != first_band else ""
        return f"{reached} at mouth {self.mouth_size_over_Rp:.3g} Rp{band}"

    def directory(self, first_band: float) -> str:
        """Where its files are kept under attempts/: mouth-<size>Rp, -band-<band>Rp if widened."""
        band = f"-band-{self.band_over_Rp:g}Rp" if self.band_over_Rp != first_band else ""
        return f"mouth-{self.mouth_size_over_Rp:.3g}Rp{band}"


@dataclass
class MeshCheck:
    """The attempts of one run, up to `levels` refinements after the first, each level repeated
    with a wider band where its contact outgrew the band (at most MAX_WIDENINGS in all)."""

    levels: int
    attempts: list[Attempt] = field(default_factory=list)
    largest_band: float = math.inf  # the cell's surface allows no wider band (Rp)
    level: int = 0  # of the attempt under way
    done: bool = False
    remedy: str = ""  # what to try where the stop moves with the mesh

    @classmethod
    def of(cls, scene: Scene) -> MeshCheck | None:
        """Equilibrium runs only: a time protocol's stop has no single suction to compare."""
        if scene.solver.refine_on_stop == 0 or scene.loading.protocol is not None:
            return None
        return cls(scene.solver.refine_on_stop, largest_band=cell_placement(scene).largest_band, remedy=_remedy(scene))

    def record(self, attempt: Attempt) -> str:
        """Keep an attempt that stopped, that outgrew its band, or that completed after either.
        Once the check is over (a run completed inside its band, the widenings or the levels ran
        out) returns the verdict, else ""."""
        if attempt.status == "completed" and not attempt.outgrew_band and not self.attempts:
            self.done = True
            return ""  # nothing stopped and the band held the contact: nothing to check
        self.attempts.append(attempt)
        widenings = sum(a.outgrew_band for a in self.attempts)
        if attempt.outgrew_band:
            self.done = widenings > MAX_WIDENINGS or attempt.band_over_Rp >= self.largest_band
        else:
            self.done = attempt.status == "completed" or attempt.level >= self.levels
        return verdict(self.attempts, self.remedy) if self.done and len(self.attempts) > 1 else ""

    def next_scene(self, scene: Scene) -> Scene:
        """The next attempt: the same sizes with a wider band where the last one's contact
        outgrew its band, else the next level of sizes on the last band."""
        last = self.attempts[-1]
        if not last.outgrew_band:
            self.level = last.level + 1
            return refined(scene, self.level, last.band_over_Rp)
        return refined(scene, last.level, wider_band(last.contact_reach_over_Rp, last.band_over_Rp, self.largest_band))


def wider_band(contact_reach_over_Rp: float, band_over_Rp: float, largest_band: float) -> float:
    """The band for a repeat: BAND_AHEAD_OVER_RP past the reach, rounded up to 0.5 Rp, at least
    0.5 Rp wider than before, and no wider than the cell's surface allows."""
    ahead = max(math.ceil(2 * (contact_reach_over_Rp + BAND_AHEAD_OVER_RP)) / 2, band_over_Rp + 0.5)
    return min(ahead, largest_band)


def _remedy(scene: Scene) -> str:
    """The volume least squares, for a cell this stiff in volume that runs without it (the check
    sees equilibrium runs only: elastic cells, whose p is the u-p solid's)."""
    stiff = scene.material.poissons_ratio >= STIFF_IN_VOLUME_NU
    return INCOMPRESSIBLE_REMEDY if stiff and scene.mesh.volume_least_squares_over_G == 0 else ""


def verdict(attempts: list[Attempt], remedy: str = "") -> str:
    """One clause for the run's message: what refining the mesh showed about the first stop (with
    the remedy where it moves with the mesh)."""
    first = attempts[0].band_over_Rp
    stops = ", ".join(a.label(first) for a in attempts)
    last = attempts[-1]
    if attempts[0].status == "completed" and last.status == "completed":
        return _widened(attempts[0], last, stops)
    if last.status == "completed":
        return f"the mesh's stop: on a wider or finer mesh the run went on ({stops}, completed)"
    if all(a.reached_Pa <= 0 for a in attempts):
        return f"the same on every mesh tried ({stops})"
    if last.outgrew_band:
        return (
            f"not shown to be the model's ({stops}): the material on the glass came from "
            f"{last.contact_reach_over_Rp:.2f} Rp beyond the touch point, the end of the fine mouth band, "
            f"widened to {last.band_over_Rp:g} Rp"
        )
    compared = [a for a in attempts if not a.outgrew_band]
    if any(a.reached_Pa <= 0 for a in compared):
        return f"not shown to be the model's ({stops}): the seating failed on a finer mesh"
    if len(compared) < 3:
        return (
            f"the stop is there on {len(compared)} meshes that cover the contact ({stops}): "
            "two refinements are needed to tell whose it is"
        )
    if converges([a.reached_Pa for a in compared]):
        return f"the stop converges with the mesh ({stops}), so it is the model's, not the mesh's"
    return f"the stop moves with the mesh ({stops}): it is the mesh's, not shown to be the model's{remedy}"


def _widened(first: Attempt, last: Attempt, stops: str) -> str:
    """A run that completed with the coarse mesh on the lip, repeated on a wider band."""
    still = f", where it still reaches the end of the {last.band_over_Rp:g} Rp band" if last.outgrew_band else ""
    return (
        f"repeated on a wider mouth band: on the {first.band_over_Rp:g} Rp band the material on the glass came "
        f"from {first.contact_reach_over_Rp:.2f} Rp beyond the touch point, within {BAND_EDGE_OVER_RP:g} Rp of "
        f"its end ({stops}, completed{still}; L/Rp at the end {first.length_over_Rp:.4f} on the first mesh, "
        f"{last.length_over_Rp:.4f} on the last)"
    )


def converges(reached: list[float]) -> bool:
    """Stops on three or more levels agree: the differences between levels are all within
    PATH_NOISE; or none is above STOP_AGREEMENT, they at least halve from level to level and the
    last is within PATH_NOISE, so that what further refinement could still add (the geometric
    tail of the differences, at most the last one) is within PATH_NOISE too. (A limit point on a
    coarse mesh sits on a sawtooth as tall as a mouth element's snap: E 260 Pa, nu 0.5, Dc/Dp 2
    peaks at 617.6, 601.1 and 596 Pa.)"""
    if len(reached) < 3 or min(reached) <= 0:  # a seating that failed reached no state to compare
        return False
    steps = [abs(b - a) / reached[-1] for a, b in zip(reached, reached[1:])]
    halving = all(later <= 0.5 * earlier for earlier, later in zip(steps, steps[1:]))
    return max(steps) <= PATH_NOISE or (max(steps) <= STOP_AGREEMENT and halving and steps[-1] <= PATH_NOISE)

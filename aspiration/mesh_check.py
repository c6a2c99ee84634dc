"""Is a stop the mesh's or the model's? A stopped equilibrium run is repeated on finer meshes.

A continuation that stops has either met a limit of the model (the small cell drawn in, (S4)'s
volumetric energy letting the lip crush the surface) or a limit of its mesh (the elements under
the lip). Only refinement tells them apart (docs/robustness.md): a stop that moves with the mesh
is numerical, one that stays put under two refinements is the model's. So `aspirate run` repeats
a stopped run with every element size divided by sqrt 2, up to `solver.refine_on_stop`
times, and keeps the first run that completes. Where every level stops, the highest suctions
reached are compared (`converges`): if they agree, the stop is reported as the model's, else as
the mesh's. Each stopped attempt's files are kept under attempts/ in the output. The API's
`solve` does not repeat anything: it solves the scene on the mesh it describes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from aspiration.model.config import Scene

# Differences of the stop's suction between levels that are this small (relative) are within what
# the load path alone moves a stop by on one mesh (E 260 Pa, nu 0.3, Dc/Dp 2: 273.5-278 Pa)
PATH_NOISE = 0.01
STOP_AGREEMENT = 0.02  # no difference above this; above PATH_NOISE they must shrink with the mesh


def refined(scene: Scene, level: int) -> Scene:
    """The scene with every element size (mouth, tongue, surface layer, bulk) divided by
    sqrt(2)^level. The bulk too: at L/Rp > 3 the material under the lip comes from beyond the
    mouth band, where the sizes grade to the bulk's (refining the band alone moved a stop of
    E 260 Pa, nu 0.3, Dc/Dp 3 from 643 to 688 Pa; refining everything completed it)."""
    if level == 0:
        return scene
    mesh, factor = scene.mesh, 0.5 ** (level / 2)  # level 2 halves every size exactly
    sizes = {
        key: getattr(mesh, key) * factor
        for key in ("mouth_size_over_Rp", "tongue_size_over_Rp", "surface_size_over_Rp", "bulk_size_over_Rp")
        if getattr(mesh, key) is not None
    }
    return scene.model_copy(update={"mesh": mesh.model_copy(update=sizes)})


@dataclass(frozen=True)
class Attempt:
    """One run of the check: its mesh level, mouth size, outcome and the highest suction reached
    (0 if it reached no state: the seating failed)."""

    level: int
    mouth_size_over_Rp: float
    status: str
    reached_Pa: float
    length_over_Rp: float


@dataclass
class MeshCheck:
    """The attempts of one run, up to `levels` refinements after the first."""

    levels: int
    attempts: list[Attempt] = field(default_factory=list)

    @classmethod
    def of(cls, scene: Scene) -> MeshCheck | None:
        """Equilibrium runs only: a time protocol's stop has no single suction to compare."""
        if scene.solver.refine_on_stop == 0 or scene.loading.protocol is not None:
            return None
        return cls(scene.solver.refine_on_stop)

    def record(self, attempt: Attempt) -> str:
        """Keep an attempt that stopped, or that completed after a stop. Once the check is over (a
        level completed, or the last one stopped) returns the verdict, else ""."""
        if attempt.status == "completed" and not self.attempts:
            return ""  # nothing stopped: nothing to check
        self.attempts.append(attempt)
        over = attempt.status == "completed" or len(self.attempts) > self.levels
        return verdict(self.attempts) if over and len(self.attempts) > 1 else ""


def verdict(attempts: list[Attempt]) -> str:
    """One clause for the run's message: what refining the mesh showed about the first stop."""
    stops = ", ".join(
        f"{f'{a.reached_Pa:.1f} Pa' if a.reached_Pa > 0 else 'no state'} at mouth {a.mouth_size_over_Rp:.3g} Rp"
        for a in attempts
    )
    last = attempts[-1]
    if last.status == "completed":
        return f"the mesh's stop: on finer meshes the run went on ({stops}, completed)"
    if all(a.reached_Pa <= 0 for a in attempts):
        return f"the same on every mesh tried ({stops})"
    if len(attempts) < 3:
        return f"the stop is there on {len(attempts)} meshes ({stops}): two refinements are needed to tell whose it is"
    if converges([a.reached_Pa for a in attempts]):
        return f"the stop converges with the mesh ({stops}), so it is the model's, not the mesh's"
    return f"the stop moves with the mesh ({stops}): it is the mesh's, not shown to be the model's"


def converges(reached: list[float]) -> bool:
    """Stops on three or more levels agree: no difference between levels above STOP_AGREEMENT, and
    either all within PATH_NOISE or shrinking with the mesh. (A first refinement that moves the
    stop by 13% and a second by 1% is not convergence: the E 260 Pa, nu 0.5, Dc/Dp 2 cell does
    that, and a wider mouth band moves its stop by another 12%.)"""
    if len(reached) < 3 or min(reached) <= 0:  # a seating that failed reached no state to compare
        return False
    steps = [abs(b - a) / reached[-1] for a, b in zip(reached, reached[1:])]
    shrinking = all(later < earlier for earlier, later in zip(steps, steps[1:]))
    return max(steps) <= STOP_AGREEMENT and (max(steps) <= PATH_NOISE or shrinking)

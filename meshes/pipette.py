"""The pipette wall as plane geometry (units of Rp): its rounded edges, outline and distance.

The wall occupies 1 <= r <= Ro, z >= 0 (docs/model.md §2). Both edges of its end are rounded:
the mouth edge (r = 1, z = 0) and the outer edge (r = Ro, z = 0). Each rounding is the quarter
superellipse |p|^n + |q|^n = s^n between the two faces it joins, p and q being the distances
from its centre toward those faces, centred s from each face. With n = 2 it is a circular fillet of
radius s. With n > 2 the curvature falls continuously to zero where the rounding meets the faces
(as n - 2 powers of the distance), so the glass has no curvature jump: a jump makes the contact
pressure jump where the material slides over it, and Newton stalls on the node that crosses it
(docs/robustness.md). A rounding is specified by the radius rf of the circular fillet it stands
for; its size s is chosen so that the two share their apex (the point nearest the sharp corner),
and then they differ by at most 0.02 rf for n = 3.

This module knows nothing of forms: forms.contact writes the same gap in UFL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def superellipse_size(fillet_radius: float, exponent: float) -> float:
    """The superellipse size s whose apex is the apex of a circular fillet of radius rf:
    s (1 - 2^(-1/n)) = rf (1 - 2^(-1/2))."""
    return fillet_radius * (1 - 2**-0.5) / (1 - 2 ** (-1.0 / exponent))


@dataclass(frozen=True)
class RoundedEdge:
    """One rounded edge between the face r = face_r (the bore or the outside) and the end face
    z = 0: its size s, its exponent, and on which side of its centre the radial face lies."""

    face_r: float
    size: float
    toward_r: float  # -1: the radial face is at smaller r (the bore); +1: at larger r (the outside)
    exponent: float

    @property
    def centre(self) -> tuple[float, float]:
        return (self.face_r - self.toward_r * self.size, self.size)

    def points(self, segments: int) -> np.ndarray:
        """(segments + 1, 2) points from the radial face (where it meets the face r = const) to the
        end face (z = 0), exactly on both ends."""
        t = np.linspace(0.0, 0.5 * np.pi, segments + 1)
        p = self.size * np.cos(t) ** (2.0 / self.exponent)
        q = self.size * np.sin(t) ** (2.0 / self.exponent)
        cr, cz = self.centre
        pts = np.column_stack([cr + self.toward_r * p, cz - q])
        pts[0] = (self.face_r, cz)  # exactly on the faces they join
        pts[-1] = (cr, 0.0)
        return pts


@dataclass(frozen=True)
class PipetteWall:
    """Wall of inner radius 1 and outer radius Ro; rf and ro the fillet radii of its mouth and
    outer edges (circular-fillet equivalents), n the superellipse exponent."""

    outer_radius: float
    mouth_fillet: float
    outer_fillet: float
    exponent: float = 3.0

    @property
    def mouth(self) -> RoundedEdge:
        return RoundedEdge(1.0, superellipse_size(self.mouth_fillet, self.exponent), -1.0, self.exponent)

    @property
    def outer(self) -> RoundedEdge:
        return RoundedEdge(self.outer_radius, superellipse_size(self.outer_fillet, self.exponent), +1.0, self.exponent)

    def outline(self, height: float, segments: int = 48) -> np.ndarray:
        """The wall section as a polyline: down the bore from z = height, around the mouth edge,
        along the end face, around the outer edge and up the outside to z = height."""
        mouth, outer = self.mouth.points(segments), self.outer.points(segments)[::-1]
        joined = np.vstack([mouth, outer[1:]]) if np.allclose(mouth[-1], outer[0]) else np.vstack([mouth, outer])
        return np.vstack([(1.0, height), joined, (self.outer_radius, height)])

    def distance(self, points: np.ndarray, segments: int = 4000) -> np.ndarray:
        """Unsigned distance from (N, 2) points to the wall's outline near the mouth (reference
        geometry for tests and placement; forms.contact has the signed gap in UFL)."""
        outline = self.outline(height=4.0, segments=segments)
        return _polyline_distance(np.asarray(points, dtype=float), outline)

    def ray_hit(self, origin: tuple[float, float], angle: float) -> tuple[float, float]:
        """Where the ray from origin (inside the wall's corner region) at angle (radians, from +r)
        first meets the outline: the seal's point on the glass."""
        outline = self.outline(height=8.0)
        d = np.array([math.cos(angle), math.sin(angle)])
        a, b = outline[:-1] - origin, outline[1:] - origin
        e = b - a
        denom = d[0] * e[:, 1] - d[1] * e[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]) / denom  # distance along the ray
            u = (a[:, 0] * d[1] - a[:, 1] * d[0]) / denom  # position along the segment
        hits = np.where((denom != 0) & (u >= 0) & (u <= 1) & (t >= 0), t, np.inf)
        k = int(np.argmin(hits))
        return float(origin[0] + hits[k] * d[0]), float(origin[1] + hits[k] * d[1])

    def touch(self, cell_radius: float) -> tuple[float, tuple[float, float]]:
        """Centre height z_c of a sphere of radius Rc on the axis resting on the mouth edge, and the
        point where it touches: the distance from (0, z_c) to the wall is Rc."""
        if cell_radius <= 1.0:
            raise ValueError(f"cell radius {cell_radius} must exceed the pipette radius 1")
        rounding = self.mouth.points(20000)

        def clearance(zc: float) -> float:
            return float(np.hypot(rounding[:, 0], rounding[:, 1] - zc).min()) - cell_radius

        lo, hi = -(cell_radius + 2.0), self.mouth.centre[1]
        mid = 0.5 * (lo + hi)
        while lo < mid < hi:  # bisection to adjacent floats: the clearance falls as the centre rises
            lo, hi = (mid, hi) if clearance(mid) > 0 else (lo, mid)
            mid = 0.5 * (lo + hi)
        zc = 0.5 * (lo + hi)
        nearest = rounding[np.argmin(np.hypot(rounding[:, 0], rounding[:, 1] - zc))]
        scale = cell_radius / math.hypot(nearest[0], nearest[1] - zc)
        return zc, (float(nearest[0] * scale), float(zc + (nearest[1] - zc) * scale))


def _polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.clip(np.einsum("pkd,kd->pk", points[:, None, :] - a[None], ab) / np.einsum("kd,kd->k", ab, ab), 0, 1)
    nearest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)

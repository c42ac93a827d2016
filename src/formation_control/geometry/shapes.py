"""Shape sets: circles, rectangles, convex polygons and walls as rounded convex
polygons in one struct of arrays (:class:`Shapes`), and the rectangle footprints of
robots (:func:`rect_vertices`). See :mod:`formation_control.geometry`."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]

KINDS = ("circle", "rectangle", "polygon", "wall")

# |sin| of the turning angle below which three consecutive polygon vertices are collinear.
_COLLINEAR_SIN = 1e-12


# ----------------------------------------------------------------------------- shape sets


@dataclass(frozen=True, eq=False)
class Shapes:
    """A set of K rounded convex polygons (struct of arrays).

    Attributes
    ----------
    vertices : (K, V, 2) vertices of each core polygon, counter-clockwise, padded to the
        common count V by repeating the last vertex.
    radius : (K,) radius of the disc added to each core polygon (Minkowski sum), >= 0.
    kind : length-K tuple, per shape one of ``"circle" | "rectangle" | "polygon" | "wall"``.

    The arrays are copied to float64 and made read-only on construction.  Equality is
    identity (``eq=False``): compare the arrays explicitly if needed.
    """

    vertices: Array
    radius: Array
    kind: tuple[str, ...]

    def __post_init__(self) -> None:
        verts = np.array(self.vertices, dtype=np.float64)
        rad = np.array(self.radius, dtype=np.float64).reshape(-1)
        kind = tuple(str(k) for k in self.kind)
        if verts.ndim != 3 or verts.shape[2] != 2 or verts.shape[1] < 1:
            raise ValueError(f"vertices must have shape (K, V>=1, 2), got {verts.shape}")
        if rad.shape != (verts.shape[0],):
            raise ValueError(f"radius must have shape ({verts.shape[0]},), got {rad.shape}")
        if len(kind) != verts.shape[0]:
            raise ValueError(f"kind must have {verts.shape[0]} entries, got {len(kind)}")
        bad = [k for k in kind if k not in KINDS]
        if bad:
            raise ValueError(f"unknown shape kind {bad[0]!r}; expected one of {KINDS}")
        if not (np.all(np.isfinite(verts)) and np.all(np.isfinite(rad))):
            raise ValueError("shape vertices and radii must be finite")
        if np.any(rad < 0):
            raise ValueError("shape radii must be >= 0")
        verts.flags.writeable = False
        rad.flags.writeable = False
        object.__setattr__(self, "vertices", verts)
        object.__setattr__(self, "radius", rad)
        object.__setattr__(self, "kind", kind)

    def __len__(self) -> int:
        return int(self.vertices.shape[0])

    def __getitem__(self, index: int | slice | ArrayLike) -> Shapes:
        """Subset of the shapes (always a ``Shapes``, also for an integer index)."""
        key = index if isinstance(index, int | slice) else np.asarray(index)
        idx = np.atleast_1d(np.arange(len(self))[key])
        return Shapes(self.vertices[idx], self.radius[idx], tuple(self.kind[i] for i in idx))

    @cached_property
    def centroid(self) -> Array:
        """(K, 2) mean of the distinct vertices of each core polygon (the padding and any
        other repeated consecutive vertex is counted once)."""
        return _distinct_mean(self.vertices)

    def bounds(self) -> Array:
        """(K, 4) axis-aligned bounding boxes ``xmin, ymin, xmax, ymax``, radius included."""
        r = self.radius[:, None]
        lo = self.vertices.min(axis=1) - r
        hi = self.vertices.max(axis=1) + r
        return np.concatenate([lo, hi], axis=1)


ShapesLike = Shapes | tuple[ArrayLike, ArrayLike]
"""A ``Shapes`` or a ``(vertices (K, V, 2), radius (K,) or scalar)`` pair."""


def _pad_vertices(verts: Array, count: int) -> Array:
    """(K, V, 2) -> (K, count, 2) by repeating the last vertex (count >= V)."""
    extra = count - verts.shape[1]
    if extra <= 0:
        return verts
    tail = np.repeat(verts[:, -1:, :], extra, axis=1)
    return np.concatenate([verts, tail], axis=1)


def _distinct_mean(verts: Array) -> Array:
    """(K, V, 2) -> (K, 2) mean of the vertices that differ from their cyclic predecessor
    (all vertices equal: that single point)."""
    prev = np.roll(verts, 1, axis=1)
    keep = np.any(verts != prev, axis=2)  # (K, V)
    keep[:, 0] |= ~np.any(keep, axis=1)  # a single repeated point
    w = keep.astype(np.float64)
    return np.einsum("kv,kvi->ki", w, verts) / w.sum(axis=1)[:, None]


def _point(p: ArrayLike, name: str) -> Array:
    arr = np.asarray(p, dtype=np.float64)
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a 2-vector, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _nonneg(x: float, name: str) -> float:
    val = float(x)
    if not np.isfinite(val) or val < 0:
        raise ValueError(f"{name} must be finite and >= 0, got {val}")
    return val


def circle(center: ArrayLike, radius: float) -> Shapes:
    """One circle: a single vertex at ``center`` (2,) rounded by ``radius`` >= 0 (m)."""
    c = _point(center, "circle center")
    r = _nonneg(radius, "circle radius")
    return Shapes(c[None, None, :], np.array([r]), ("circle",))


def rectangle(center: ArrayLike, length: float, width: float, angle: float = 0.0) -> Shapes:
    """One rotated rectangle.

    Parameters
    ----------
    center : (2,) centre, m.
    length : extent along the rectangle's own x axis (rotated by ``angle``), m, >= 0.
    width : extent along the rectangle's own y axis, m, >= 0.  Zero length and/or width
        give a degenerate (segment or point) rectangle, which is handled exactly.
    angle : rotation of the rectangle's x axis from the world +x axis, rad (CCW).

    Returns
    -------
    Shapes with one shape of kind ``"rectangle"``, 4 CCW vertices, radius 0.
    """
    c = _point(center, "rectangle center")
    ln = _nonneg(length, "rectangle length")
    wd = _nonneg(width, "rectangle width")
    if not np.isfinite(angle):
        raise ValueError(f"rectangle angle must be finite, got {angle}")
    verts = rect_vertices(c[None, :], np.array([float(angle)]), ln, wd)
    return Shapes(verts, np.zeros(1), ("rectangle",))


def polygon(vertices: ArrayLike) -> Shapes:
    """One convex polygon.

    Parameters
    ----------
    vertices : (N, 2) corners in order (clockwise or counter-clockwise), N >= 3, without
        repeating the first vertex at the end.  Collinear consecutive vertices are allowed.

    Returns
    -------
    Shapes with one shape of kind ``"polygon"``, vertices in CCW order (reversed if given
    clockwise), radius 0.

    Raises
    ------
    ValueError
        With a one-line message naming the problem: wrong array shape, fewer than 3
        vertices, non-finite values, repeated consecutive vertices, zero area, a reflex
        vertex ("polygon is not convex at vertex i"), a fold-back, or a polygon that winds
        around more than once (self-intersecting star).
    """
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2:
        raise ValueError(f"polygon vertices must have shape (N, 2), got {v.shape}")
    n = v.shape[0]
    if n < 3:
        raise ValueError(f"polygon needs at least 3 vertices, got {n}")
    if not np.all(np.isfinite(v)):
        raise ValueError("polygon vertices must be finite")
    edges = np.roll(v, -1, axis=0) - v  # edge i: vertex i -> vertex i+1
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    if np.any(lengths == 0):
        i = int(np.argmax(lengths == 0))
        raise ValueError(f"polygon has a repeated vertex at index {(i + 1) % n}")
    x, y = v[:, 0], v[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    scale = float(np.max(np.abs(v - v.mean(axis=0))))
    if abs(area2) <= 1e-12 * scale * scale:
        raise ValueError("polygon has zero area (all vertices are collinear)")
    orient = 1.0 if area2 > 0 else -1.0
    e_in = np.roll(edges, 1, axis=0)  # edge arriving at vertex i
    cross = e_in[:, 0] * edges[:, 1] - e_in[:, 1] * edges[:, 0]
    dot = np.einsum("ij,ij->i", e_in, edges)
    sin_turn = orient * cross / (np.roll(lengths, 1) * lengths)
    reflex = sin_turn < -_COLLINEAR_SIN
    if np.any(reflex):
        raise ValueError(f"polygon is not convex at vertex {int(np.argmax(reflex))}")
    fold = (np.abs(sin_turn) <= _COLLINEAR_SIN) & (dot < 0)
    if np.any(fold):
        raise ValueError(f"polygon folds back on itself at vertex {int(np.argmax(fold))}")
    winding = float(np.sum(np.arctan2(orient * cross, dot)))
    if abs(winding - 2 * np.pi) > 1e-6:
        raise ValueError(
            f"polygon is not simple (it winds {winding / (2 * np.pi):.0f} times around)"
        )
    if orient < 0:
        v = v[::-1]
    return Shapes(v[None, :, :], np.zeros(1), ("polygon",))


def wall(a: ArrayLike, b: ArrayLike, thickness: float) -> Shapes:
    """One wall: the segment ``a`` (2,) -> ``b`` (2,) rounded by ``thickness / 2`` (a
    capsule; the ends are semicircles).  ``a == b`` is allowed (a disc)."""
    pa = _point(a, "wall end a")
    pb = _point(b, "wall end b")
    t = _nonneg(thickness, "wall thickness")
    return Shapes(np.stack([pa, pb])[None, :, :], np.array([0.5 * t]), ("wall",))


def empty_shapes() -> Shapes:
    """An empty set: vertices (0, 1, 2), radius (0,), kind ()."""
    return Shapes(np.zeros((0, 1, 2)), np.zeros(0), ())


def concat(*shapes: Shapes) -> Shapes:
    """Concatenate shape sets (in argument order), padding to the largest vertex count.

    ``concat()`` with no argument returns ``empty_shapes()`` (V = 1).
    """
    if not shapes:
        return empty_shapes()
    count = max(s.vertices.shape[1] for s in shapes)
    verts = np.concatenate([_pad_vertices(s.vertices, count) for s in shapes], axis=0)
    radius = np.concatenate([s.radius for s in shapes])
    kind = tuple(k for s in shapes for k in s.kind)
    return Shapes(verts, radius, kind)


def rect_vertices(
    center: ArrayLike, theta: ArrayLike, length: ArrayLike, width: ArrayLike
) -> Array:
    """Corners of rotated rectangles (e.g. robot footprints).

    Parameters
    ----------
    center : (N, 2) rectangle centres, m.
    theta : (N,) heading of each rectangle's x axis, rad (CCW from +x).
    length : extent along the heading, m (scalar or (N,)).
    width : extent across the heading, m (scalar or (N,)).

    Returns
    -------
    (N, 4, 2) corners in CCW order: rear-right, front-right, front-left, rear-left.
    Any common leading batch shape works in place of N.
    """
    c = np.asarray(center, dtype=np.float64)
    th = np.asarray(theta, dtype=np.float64)
    hl = 0.5 * np.asarray(length, dtype=np.float64)[..., None]
    hw = 0.5 * np.asarray(width, dtype=np.float64)[..., None]
    sx = np.array([-1.0, 1.0, 1.0, -1.0])
    sy = np.array([-1.0, -1.0, 1.0, 1.0])
    lx = sx * hl  # (..., 4)
    ly = sy * hw
    cos = np.cos(th)[..., None]
    sin = np.sin(th)[..., None]
    x = c[..., 0:1] + cos * lx - sin * ly
    y = c[..., 1:2] + sin * lx + cos * ly
    return np.stack([x, y], axis=-1)


# ------------------------------------------------------------------------------ distances

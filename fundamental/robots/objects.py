"""Primitive objects for grasp synthesis: sphere, cylinder, box, each with a pose in the palm frame.

Each gives the signed distance of a point (negative inside), the outward normal at the surface
point nearest to it, the signed distance of a capsule (a link: a segment with a radius), and
its shape and placement for coal's distance queries (``collision_shape``, ``collision_placement``).
Planar grasps use the sphere as a circle and the box as a rectangle in the plane z = 0.

Objects are immutable: their fields are checked once, at construction, so they are frozen
dataclasses whose arrays (the pose, a box's sizes) are read-only; ``dataclasses.replace`` makes a
changed object, checked again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import checks
from ..checks import arguments
from ..errors import ParameterError


def _pose(pose) -> np.ndarray:
    return _frozen(np.eye(4) if pose is None else checks.placement(pose, "pose"))


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only copy of a checked array (an object's array cannot change after its checks)."""
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _set(obj, name: str, value):
    """Set a field of a frozen object in its own __post_init__, after its check."""
    object.__setattr__(obj, name, value)


def _capsule(a, b, radius):
    """The ends and the radius of a capsule, checked."""
    return (checks.point(a, "capsule end a"), checks.point(b, "capsule end b"),
            checks.real_scalar(radius, "radius", low=0.0, high=checks.MAX_LENGTH))


@dataclass(frozen=True)
class Primitive:
    """An object: its pose g_ao (palm frame) and shape; subclasses give ``local_distance``.
    Immutable (frozen, its arrays read-only): what was checked at construction stays true."""
    pose: object = None

    def __post_init__(self):
        _set(self, "pose", _pose(self.pose))

    @property
    def centre(self) -> np.ndarray:
        """The object frame's origin (palm frame)."""
        return self.pose[:3, 3]

    def distance(self, p) -> float:
        """The signed distance of point p (palm frame): negative inside."""
        return float(self.local_distance(self._local(checks.point(p, "point"))))

    def normal(self, p) -> np.ndarray:
        """The outward unit normal of the surface nearest to p (palm frame), by central differences
        of the distance (exact for the sphere and the cylinder's side, the face normal on a box), with
        a step relative to the object's size and the point's distance from its frame (an absolute
        one spans a 10 nm box: another unit changes no normal)."""
        x = self._local(checks.point(p, "point"))
        h = 1e-7 * max(float(np.abs(self.size).max()), float(np.abs(x).max()))
        grad = np.array([(self.local_distance(x + h * e) - self.local_distance(x - h * e)) / (2 * h) for e in np.eye(3)])
        n = self.pose[:3, :3] @ grad
        length = np.linalg.norm(n)
        if not length > 1e-6:  # at a centre or an axis every direction is nearest: there is no normal
            raise ParameterError(f"point: {np.asarray(p).tolist()} is equidistant from the surface in every direction; "
                                 f"the normal is undefined there")
        return n / length

    def surface_point(self, p) -> np.ndarray:
        """The point of the surface nearest to p."""
        p = checks.point(p, "point")
        return p - self.distance(p) * self.normal(p)

    def capsule_distance(self, a, b, radius: float) -> tuple[float, float]:
        """(signed distance, t) of the capsule from a to b of ``radius``: the smallest distance of a
        point a + t (b - a), t in [0, 1], minus the radius (sampled, then refined by a bounded
        scalar minimization)."""
        from scipy.optimize import minimize_scalar

        a, b, radius = _capsule(a, b, radius)
        f = lambda t: self.local_distance(self._local(a + t * (b - a)))  # noqa: E731
        ts = np.linspace(0.0, 1.0, 17)
        k = int(np.argmin([f(t) for t in ts]))
        lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, len(ts) - 1)]
        best = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        t = float(best.x) if best.fun < f(ts[k]) else float(ts[k])
        return f(t) - radius, t

    def _local(self, p) -> np.ndarray:
        return self.pose[:3, :3].T @ (p - self.pose[:3, 3])

    def collision_placement(self):
        """The pose as coal's ``Transform3s`` (the shape's frame is the object frame)."""
        import coal

        return coal.Transform3s(np.array(self.pose[:3, :3]), np.array(self.pose[:3, 3]))


@arguments()
@dataclass(frozen=True)
class Sphere(Primitive):
    """A sphere of ``radius`` (a circle in the plane)."""
    radius: float = 1.0

    def __post_init__(self):
        super().__post_init__()
        _set(self, "radius", checks.length(self.radius, "radius"))

    @property
    def size(self):
        """Its largest dimension."""
        return np.array([self.radius])

    def local_distance(self, x) -> float:
        """The signed distance in the object frame."""
        return math.hypot(*x) - self.radius  # hypot: no square underflows (a 1e-300 sphere) or overflows

    def collision_shape(self):
        """The same sphere as a coal shape."""
        import coal

        return coal.Sphere(self.radius)

    def capsule_distance(self, a, b, radius: float) -> tuple[float, float]:
        """In closed form: the centre's distance to the segment, less both radii."""
        a, b, radius = _capsule(a, b, radius)
        ab = b - a
        t = float(np.clip((self.centre - a) @ ab / max(ab @ ab, 1e-300), 0.0, 1.0))
        return float(np.linalg.norm(a + t * ab - self.centre) - self.radius - radius), t


@arguments()
@dataclass(frozen=True)
class Cylinder(Primitive):
    """A cylinder of ``radius`` and ``height`` about the object frame's z axis, centred."""
    radius: float = 1.0
    height: float = 1.0

    def __post_init__(self):
        super().__post_init__()
        _set(self, "radius", checks.length(self.radius, "radius"))
        _set(self, "height", checks.length(self.height, "height"))

    @property
    def size(self):
        """Its dimensions."""
        return np.array([self.radius, self.height])

    def collision_shape(self):
        """The same cylinder as a coal shape (coal's is about z and centred too)."""
        import coal

        return coal.Cylinder(self.radius, self.height)

    def local_distance(self, x) -> float:
        """The signed distance in the object frame (the exact one of a capped cylinder)."""
        d = np.array([np.hypot(x[0], x[1]) - self.radius, abs(x[2]) - self.height / 2])
        return float(min(max(d[0], d[1]), 0.0) + math.hypot(*np.maximum(d, 0.0)))


@arguments()
@dataclass(frozen=True)
class Box(Primitive):
    """A box of full side lengths ``size`` (3 values) along the object frame's axes, centred."""
    size: object = (1.0, 1.0, 1.0)

    def __post_init__(self):
        super().__post_init__()
        s = checks.real_array(self.size, "size", shape=(3,))
        if not np.all(s > 0) or s.max() > checks.MAX_LENGTH:
            raise ParameterError(f"size: three side lengths in (0, {checks.MAX_LENGTH:g}], got {s.tolist()}")
        _set(self, "size", _frozen(s))

    def collision_shape(self):
        """The same box as a coal shape (coal takes the full side lengths)."""
        import coal

        return coal.Box(*(float(x) for x in self.size))

    def local_distance(self, x) -> float:
        """The signed distance in the object frame (exact, also inside)."""
        d = np.abs(x) - self.size / 2
        return float(min(d.max(), 0.0) + math.hypot(*np.maximum(d, 0.0)))

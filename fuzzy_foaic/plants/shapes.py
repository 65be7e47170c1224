"""Workpiece shapes: a plane, a convex cylinder, a sphere, a freeform (bicubic) patch.

Each shape lives in its own LOCAL frame: the origin is on the surface at the start of
the strokes, local ``x`` points into the surface there (the arms' pressing direction,
world +x before any tilt), local ``y`` along the strokes (world +y), local ``z`` across
them. A surface point has surface coordinates ``(s, v)`` [m]:

* ``plane``: ``x = 0``; ``(s, v) = (y, z)``.
* ``cylinder`` (radius ``R``, axis along local ``z`` through ``(R, 0, 0)``, convex towards
  the tool): ``s`` the arc length around the axis, ``v`` along it;
  ``p = (R (1 - cos(s/R)), R sin(s/R), v)``, inward normal ``(cos(s/R), -sin(s/R), 0)``.
* ``sphere`` (radius ``R``, centre ``(R, 0, 0)``): ``s`` and ``v`` arc lengths of longitude
  ``phi = s/R`` and latitude ``theta = v/R``: ``p = c + R (-cos theta cos phi, cos theta sin phi,
  sin theta)``, inward normal ``(c - p) / R``.
* ``freeform``: a height field ``x = h(y, z)`` (depth into the surface), the interpolating
  bicubic spline (``scipy.interpolate.RectBivariateSpline``, ``s = 0``) of a small grid of
  heights, shifted so that ``h(0, 0) = 0``; ``(s, v) = (y, z)`` (the strokes are straight
  in the parameter plane); inward normal ``(1, -h_y, -h_z) / |.|``. The solid is
  ``x >= h``; MuJoCo collides a mesh by its convex hull, so ``h`` must be convex (the
  patch bulges towards the tool), which :class:`FreeformShape` checks.

:class:`Workpiece` places a shape in the world (origin ``o``, rotation ``R``: world =
``o + R local``). The TRUE workpiece (the MuJoCo geom) and the controller's NOMINAL one
differ by the pose error: the true one is tilted by ``tilt_error_deg`` about the local
``z`` axis through the start point and lies ``-location_error_m`` deeper along the
start normal.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from bisect import bisect_right

import numpy as np

SHAPES = ("plane", "cylinder", "sphere", "freeform")


class Shape(ABC):
    """A surface in its local frame (module docstring); all lengths in m."""

    name = ""

    @abstractmethod
    def point(self, s: float, v: float) -> np.ndarray:
        """Surface point (3,) at surface coordinates ``(s, v)``."""

    @abstractmethod
    def normal(self, s: float, v: float) -> np.ndarray:
        """Unit normal (3,) at ``(s, v)``, pointing into the surface."""

    @abstractmethod
    def depth(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """``(d, n)``: how deep ``p`` is inside the surface (< 0 outside) along the inward
        normal ``n`` (3,) at the surface point nearest to ``p``."""


class PlaneShape(Shape):
    name = "plane"

    def point(self, s, v):
        return np.array([0.0, s, v])

    def normal(self, s, v):
        return np.array([1.0, 0.0, 0.0])

    def depth(self, p):
        return float(p[0]), np.array([1.0, 0.0, 0.0])


class CylinderShape(Shape):
    name = "cylinder"

    def __init__(self, radius_m: float, length_m: float) -> None:
        self.radius = float(radius_m)
        self.length = float(length_m)
        self.centre = np.array([self.radius, 0.0, 0.0])

    def point(self, s, v):
        r, phi = self.radius, s / self.radius
        return np.array([r * (1.0 - math.cos(phi)), r * math.sin(phi), v])

    def normal(self, s, v):
        phi = s / self.radius
        return np.array([math.cos(phi), -math.sin(phi), 0.0])

    def depth(self, p):
        dx, dy = self.radius - float(p[0]), -float(p[1])
        rho = math.hypot(dx, dy)
        return self.radius - rho, np.array([dx / rho, dy / rho, 0.0])


class SphereShape(Shape):
    name = "sphere"

    def __init__(self, radius_m: float) -> None:
        self.radius = float(radius_m)
        self.centre = np.array([self.radius, 0.0, 0.0])

    def point(self, s, v):
        return self.centre - self.radius * self.normal(s, v)

    def normal(self, s, v):
        phi, theta = s / self.radius, v / self.radius
        return np.array([math.cos(theta) * math.cos(phi), -math.cos(theta) * math.sin(phi), -math.sin(theta)])

    def depth(self, p):
        d = self.centre - np.asarray(p, dtype=float)
        rho = float(np.linalg.norm(d))
        return self.radius - rho, d / rho


class FreeformShape(Shape):
    """The bicubic interpolating spline of ``heights`` (rows along ``y``, columns along ``z``)
    on a regular grid over ``y_range`` x ``z_range`` [m], shifted to pass through the origin.

    Outside the patch the spline is evaluated as FITPACK (``bispeu``/``pardeu``, behind
    scipy's ``RectBivariateSpline.__call__``) does it: each coordinate is clamped to its
    knot range, so ``h`` and its first derivatives take their values at the nearest edge
    point of the patch (``h`` is not extrapolated).

    The per-period queries (:meth:`evaluate`, :meth:`height`, :meth:`gradient`, :meth:`point`,
    :meth:`normal`, :meth:`depth`) do not call scipy: one scipy call costs 3-5 us, a period
    needs ~15 of them. They evaluate the spline in plain Python floats by FITPACK's own
    arithmetic (``fpbspl``'s Cox-de Boor recursion, ``pardeu``'s derivative coefficients,
    ``fpbisp``'s summation order), so the results equal scipy's to the last bit (checked
    against scipy by the tests). Construction, the convexity check and :meth:`mesh` use scipy.

    Raises ``ValueError`` when the spline is not convex (its Hessian not positive
    semi-definite on a fine grid): MuJoCo would collide its convex hull, not the patch.
    """

    name = "freeform"

    CONVEXITY_TOLERANCE = 1e-6
    """Smallest Hessian eigenvalue allowed [1/m] (a flat patch has 0)."""

    def __init__(self, heights, y_range: tuple[float, float], z_range: tuple[float, float]) -> None:
        from scipy.interpolate import RectBivariateSpline

        h = np.asarray(heights, dtype=float)
        self.y_nodes = np.linspace(y_range[0], y_range[1], h.shape[0])
        self.z_nodes = np.linspace(z_range[0], z_range[1], h.shape[1])
        self.y_range, self.z_range = tuple(y_range), tuple(z_range)
        self._spline = RectBivariateSpline(self.y_nodes, self.z_nodes, h, kx=3, ky=3, s=0)
        self._h0 = float(self._spline(0.0, 0.0, grid=False))
        self._check_convex()
        self._build_evaluator()

    def _check_convex(self) -> None:
        ys = np.linspace(*self.y_range, 61)
        zs = np.linspace(*self.z_range, 61)
        hyy = self._spline(ys, zs, dx=2)
        hzz = self._spline(ys, zs, dy=2)
        hyz = self._spline(ys, zs, dx=1, dy=1)
        # smallest eigenvalue of [[hyy, hyz], [hyz, hzz]]
        lam = 0.5 * (hyy + hzz) - np.sqrt(0.25 * (hyy - hzz) ** 2 + hyz**2)
        worst = float(lam.min())
        if worst < -self.CONVEXITY_TOLERANCE:
            raise ValueError(
                f"freeform_heights_m: the patch is not convex (smallest curvature {worst:.3g} 1/m); allowed: a "
                "patch bulging towards the tool everywhere (MuJoCo collides a mesh by its convex hull)"
            )

    @staticmethod
    def _span_knots(t: list[float], s: int) -> tuple[float, ...]:
        """The knots ``t[s-2 .. s+3]`` around the span ``[t[s], t[s+1])`` and the six knot
        differences ``fpbspl`` divides by there (bit-identical to its own subtractions)."""
        return (
            t[s - 2], t[s - 1], t[s], t[s + 1], t[s + 2], t[s + 3],
            t[s + 1] - t[s], t[s + 1] - t[s - 1], t[s + 2] - t[s], t[s + 1] - t[s - 2], t[s + 2] - t[s - 1],
            t[s + 3] - t[s],
        )  # fmt: skip

    def _build_evaluator(self) -> None:
        """The tables of :meth:`_fast`: the knot range and the interior knots in ``y`` and in ``z``;
        per knot span in each direction, its knots; per pair of spans, the 4 x 4 block of B-spline
        coefficients of ``h`` and the 3 x 4 / 4 x 3 blocks of those of ``h_y`` / ``h_z``
        (``pardeu``'s ``k (c[i+1] - c[i]) / (t[i+k+1] - t[i+1])``, in its operation order, whose
        quadratic B-splines on the knots ``t[1:-1]`` are the degree-2 stage of the cubic ones)."""
        ty, tz, c = (np.asarray(a, dtype=float) for a in self._spline.tck[:3])
        ny, nz = len(ty) - 4, len(tz) - 4  # coefficients per direction
        if np.any(np.diff(ty[3 : ny + 1]) <= 0.0) or np.any(np.diff(tz[3 : nz + 1]) <= 0.0):
            raise ValueError("freeform: the spline's knot spans must not be empty")
        ty, tz, c = ty.tolist(), tz.tolist(), c.reshape(ny, nz).tolist()
        cy = [[(c[i + 1][j] - c[i][j]) * 3.0 / (ty[i + 4] - ty[i + 1]) for j in range(nz)] for i in range(ny - 1)]
        cz = [[(c[i][j + 1] - c[i][j]) * 3.0 / (tz[j + 4] - tz[j + 1]) for j in range(nz - 1)] for i in range(ny)]
        # span k (from 0) is [t[k+3], t[k+4]); bisect_right(interior knots, x) is its k for any x
        blocks = [
            [
                (
                    tuple(c[sy + a][sz + b] for a in range(4) for b in range(4)),
                    tuple(cy[sy + a][sz + b] for a in range(3) for b in range(4)),
                    tuple(cz[sy + a][sz + b] for a in range(4) for b in range(3)),
                )
                for sz in range(nz - 3)
            ]
            for sy in range(ny - 3)
        ]
        self._tables = (
            ty[3], ty[ny], tz[3], tz[nz], ty[4:ny], tz[4:nz],
            [self._span_knots(ty, k + 3) for k in range(ny - 3)],
            [self._span_knots(tz, k + 3) for k in range(nz - 3)],
            blocks,
        )  # fmt: skip
        self._memo = (math.nan, math.nan, (math.nan, math.nan, math.nan))

    def _fast(self, y: float, z: float) -> tuple[float, float, float]:
        """``(h + h0, h_y, h_z)`` of the spline at ``(y, z)`` in one pass, as FITPACK computes them."""
        y_lo, y_hi, z_lo, z_hi, y_inner, z_inner, y_spans, z_spans, blocks = self._tables
        y, z = float(y), float(z)
        ky, kz = bisect_right(y_inner, y), bisect_right(z_inner, z)
        # fpbisp clamps the point to the knot range
        if y < y_lo:
            y = y_lo
        elif y > y_hi:
            y = y_hi
        if z < z_lo:
            z = z_lo
        elif z > z_hi:
            z = z_hi
        p1, p2, p3, u1, u2, u3, u4 = _cubic_basis(y_spans[ky], y)
        q1, q2, q3, w1, w2, w3, w4 = _cubic_basis(z_spans[kz], z)
        cv, cy, cz = blocks[ky][kz]
        # sums in fpbisp's order: over the y basis (outer), the z basis (inner), (c * By) * Bz
        c00, c01, c02, c03, c10, c11, c12, c13, c20, c21, c22, c23, c30, c31, c32, c33 = cv
        h = (
            c00 * u1 * w1 + c01 * u1 * w2 + c02 * u1 * w3 + c03 * u1 * w4
            + c10 * u2 * w1 + c11 * u2 * w2 + c12 * u2 * w3 + c13 * u2 * w4
            + c20 * u3 * w1 + c21 * u3 * w2 + c22 * u3 * w3 + c23 * u3 * w4
            + c30 * u4 * w1 + c31 * u4 * w2 + c32 * u4 * w3 + c33 * u4 * w4
        )  # fmt: skip
        c00, c01, c02, c03, c10, c11, c12, c13, c20, c21, c22, c23 = cy
        hy = (
            c00 * p1 * w1 + c01 * p1 * w2 + c02 * p1 * w3 + c03 * p1 * w4
            + c10 * p2 * w1 + c11 * p2 * w2 + c12 * p2 * w3 + c13 * p2 * w4
            + c20 * p3 * w1 + c21 * p3 * w2 + c22 * p3 * w3 + c23 * p3 * w4
        )  # fmt: skip
        c00, c01, c02, c10, c11, c12, c20, c21, c22, c30, c31, c32 = cz
        hz = (
            c00 * u1 * q1 + c01 * u1 * q2 + c02 * u1 * q3
            + c10 * u2 * q1 + c11 * u2 * q2 + c12 * u2 * q3
            + c20 * u3 * q1 + c21 * u3 * q2 + c22 * u3 * q3
            + c30 * u4 * q1 + c31 * u4 * q2 + c32 * u4 * q3
        )  # fmt: skip
        return h, hy, hz

    def _at(self, y: float, z: float) -> tuple[float, float, float]:
        """:meth:`_fast` remembering its last point: a period asks :meth:`point` and then
        :meth:`normal` at the same ``(s, v)``. (One tuple, replaced whole: safe across threads.)"""
        y, z = float(y), float(z)
        my, mz, value = self._memo
        if y == my and z == mz:
            return value
        value = self._fast(y, z)
        self._memo = (y, z, value)
        return value

    def evaluate(self, y: float, z: float) -> tuple[float, float, float]:
        """``(h, h_y, h_z)`` at ``(y, z)``: the spline and its first derivatives, equal to scipy's
        (outside the patch, their values at the nearest edge point: class docstring)."""
        h, hy, hz = self._fast(y, z)
        return h - self._h0, hy, hz

    def height(self, y: float, z: float) -> float:
        """``h(y, z)`` [m]: the local x of the surface."""
        return self._at(y, z)[0] - self._h0

    def gradient(self, y: float, z: float) -> tuple[float, float]:
        """``(h_y, h_z)``."""
        _, hy, hz = self._at(y, z)
        return hy, hz

    def point(self, s, v):
        return np.array([self.height(s, v), s, v])

    def normal(self, s, v):
        hy, hz = self.gradient(s, v)
        k = 1.0 / math.sqrt(1.0 + hy * hy + hz * hz)
        return np.array([k, -hy * k, -hz * k])

    CLOSEST_POINT_ITERATIONS = 3
    """Gauss-Newton iterations for the surface point nearest to a point (from straight above it)."""

    def depth(self, p):
        px, py, pz = np.asarray(p, dtype=float).tolist()
        y, z = py, pz
        fast, h0 = self._fast, self._h0
        for _ in range(self.CLOSEST_POINT_ITERATIONS):
            # minimise |p - S(y, z)|^2, S = (h, y, z): S_y = (h_y, 1, 0), S_z = (h_z, 0, 1)
            h, hy, hz = fast(y, z)
            h -= h0
            rx, ry, rz = px - h, py - y, pz - z
            a11, a12, a22 = hy * hy + 1.0, hy * hz, hz * hz + 1.0
            g1, g2 = hy * rx + ry, hz * rx + rz
            det = a11 * a22 - a12 * a12
            y += (a22 * g1 - a12 * g2) / det
            z += (a11 * g2 - a12 * g1) / det
        h, hy, hz = fast(y, z)
        h -= h0
        k = 1.0 / math.sqrt(1.0 + hy * hy + hz * hz)
        n = np.array([k, -hy * k, -hz * k])
        return ((px - h) - hy * (py - y) - hz * (pz - z)) * k, n

    def mesh(self, ny: int = 81, nz: int = 81, thickness_m: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
        """``(vertices (N, 3), faces (M, 3))``: the patch sampled on ``ny`` x ``nz`` points,
        closed into a solid by a flat back face ``thickness_m`` behind its deepest point."""
        ys = np.linspace(*self.y_range, ny)
        zs = np.linspace(*self.z_range, nz)
        hs = self._spline(ys, zs) - self._h0
        yy, zz = np.meshgrid(ys, zs, indexing="ij")
        top = np.column_stack([hs.ravel(), yy.ravel(), zz.ravel()])
        back_x = float(hs.max()) + thickness_m
        corners = [(back_x, ys[0], zs[0]), (back_x, ys[-1], zs[0]), (back_x, ys[-1], zs[-1]), (back_x, ys[0], zs[-1])]
        verts = np.vstack([top, np.array(corners)])
        faces = []
        idx = np.arange(ny * nz).reshape(ny, nz)
        for i in range(ny - 1):
            for j in range(nz - 1):
                a, b, c, d = idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]
                faces += [(a, c, b), (a, d, c)]
        return verts, np.array(faces, dtype=int)


def _cubic_basis(span: tuple, x: float) -> tuple[float, ...]:
    """Cox-de Boor (FITPACK's ``fpbspl``) unrolled for degree 3 at ``x`` in one knot span: the three
    degree-2 basis values (for the derivative) and the four cubic ones, in FITPACK's arithmetic order.
    ``span`` holds the span's knots ``t_{-2} .. t_3`` and the knot differences the recursion divides by."""
    tm2, tm1, t0, t1, t2, t3, d10, d1m1, d20, d1m2, d2m1, d30 = span
    f = 1.0 / d10
    a1, a2 = f * (t1 - x), f * (x - t0)
    f = a1 / d1m1
    p1, p2 = f * (t1 - x), f * (x - tm1)
    f = a2 / d20
    p2, p3 = p2 + f * (t2 - x), f * (x - t0)
    f = p1 / d1m2
    u1, u2 = f * (t1 - x), f * (x - tm2)
    f = p2 / d2m1
    u2, u3 = u2 + f * (t2 - x), f * (x - tm1)
    f = p3 / d30
    u3, u4 = u3 + f * (t3 - x), f * (x - t0)
    return p1, p2, p3, u1, u2, u3, u4


def rotation_z(angle_rad: float) -> np.ndarray:
    """Rotation (3, 3) by ``angle_rad`` about z."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_shape(surface, path=None) -> Shape:
    """The shape of a scenario's ``[surface]`` table."""
    if surface.shape == "cylinder":
        return CylinderShape(surface.radius_m, surface.cylinder_length_m)
    if surface.shape == "sphere":
        return SphereShape(surface.radius_m)
    if surface.shape == "freeform":
        return FreeformShape(surface.freeform_heights_m, surface.freeform_y_range_m, surface.freeform_z_range_m)
    return PlaneShape()


class Workpiece:
    """A shape placed in the world: ``world = origin + rotation @ local``."""

    def __init__(self, shape: Shape, origin: np.ndarray, rotation: np.ndarray) -> None:
        self.shape = shape
        self.origin = np.asarray(origin, dtype=float)
        self.rotation = np.asarray(rotation, dtype=float)

    def point(self, s: float, v: float) -> np.ndarray:
        return self.origin + self.rotation @ self.shape.point(s, v)

    def normal(self, s: float, v: float) -> np.ndarray:
        return self.rotation @ self.shape.normal(s, v)

    def depth(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        d, n = self.shape.depth(self.rotation.T @ (np.asarray(p, dtype=float) - self.origin))
        return d, self.rotation @ n

    @classmethod
    def true_and_nominal(cls, shape: Shape, start: np.ndarray, surface) -> tuple[Workpiece, Workpiece]:
        """The true workpiece (start point ``start`` (3,) [m] on it, tilted by ``tilt_error_deg``
        about world z through it) and the nominal one the controller believes in (untilted,
        ``location_error_m`` along world +x: ``<= 0``, in front of the true one)."""
        start = np.asarray(start, dtype=float)
        true = cls(shape, start, rotation_z(math.radians(surface.tilt_error_deg)))
        nominal = cls(shape, start + np.array([surface.location_error_m, 0.0, 0.0]), np.eye(3))
        return true, nominal

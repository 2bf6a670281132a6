"""Object features: centroid, oriented box on the table plane, height, PCA axes, grasp angles.

All vectors are in the frame of the points given (the cloud's frame); the
table plane is ``normal . p + offset = 0`` with the normal pointing up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import QhullError

from optgrasp.errors import InvalidInput
from optgrasp.perception.columns import col_mean
from optgrasp.perception.hull import convex_hull


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane, (e1, e2, normal) right-handed.

    e1 is the frame's x axis projected on the plane (y when x is nearly normal to it).
    """
    n = np.asarray(normal, dtype=float)
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ n) * n
    e1 /= np.linalg.norm(e1)
    return e1, _cross(n, e1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors (numpy's arithmetic, without its overhead)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


@dataclass(frozen=True)
class Rectangle:
    """A rectangle in plane coordinates: centre (2,), angle (rad) of its long side,
    length >= width."""

    centre: np.ndarray
    angle: float
    length: float
    width: float
    hull_area: float

    @property
    def area(self) -> float:
        return self.length * self.width


def min_area_rectangle(uv: np.ndarray, trim: float = 0.005,
                       hull_points: int | None = None) -> Rectangle:
    """Minimum-area bounding rectangle of 2-D points (rotating calipers on the convex hull).

    The orientation comes from the hull (of an even subsample of at most
    ``hull_points`` of them, if given); the sides are then placed at the
    ``trim`` and ``1 - trim`` quantiles of the points along each axis, so that a
    few stray pixels do not inflate the box.
    """
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2 or uv.shape[0] < 3:
        raise InvalidInput(f"min_area_rectangle needs (M >= 3, 2) points, got shape {uv.shape}")
    hp = uv if hull_points is None or uv.shape[0] <= hull_points else \
        uv[:: -(-uv.shape[0] // hull_points)]
    try:
        hull = convex_hull(hp)
        poly = hull.vertices
        hull_area = hull.area
    except QhullError:  # collinear points: a degenerate rectangle along their direction
        poly = hp
        hull_area = 0.0
    edges = np.roll(poly, -1, axis=0) - poly
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    c, s = np.cos(angles), np.sin(angles)
    a = poly @ np.stack([c, s])  # (V, A) coordinate along each candidate axis
    b = poly @ np.stack([-s, c])
    areas = np.ptp(a, axis=0) * np.ptp(b, axis=0)
    theta = float(angles[int(np.argmin(areas))])
    axis1 = np.array([math.cos(theta), math.sin(theta)])
    axis2 = np.array([-axis1[1], axis1[0]])
    (lo1, lo2), (hi1, hi2) = np.quantile(np.stack([uv @ axis1, uv @ axis2], axis=1),
                                         [trim, 1 - trim], axis=0)
    centre = axis1 * (lo1 + hi1) / 2 + axis2 * (lo2 + hi2) / 2
    l1, l2 = hi1 - lo1, hi2 - lo2
    if l2 > l1:
        theta += math.pi / 2
        l1, l2 = l2, l1
    theta = math.atan2(math.sin(theta), math.cos(theta))
    return Rectangle(centre=centre, angle=theta, length=float(l1), width=float(l2),
                     hull_area=hull_area)


def top_height(h: np.ndarray, bandwidth: float = 0.003) -> float:
    """Robust top of a set of heights (m): mean-shift from the 99th percentile to the top
    face's mode.

    Noise of a flat top face is symmetric about its true height, so the mode is
    unbiased; on an object with no flat top the estimate is at most
    ``bandwidth`` below the upper envelope.
    """
    h = np.asarray(h, dtype=float)
    if h.size == 0:
        raise InvalidInput("top_height needs at least one height")
    m = float(np.percentile(h, 99))
    for _ in range(30):
        window = h[np.abs(h - m) < bandwidth]
        if window.size == 0:
            break
        new = float(window.mean())
        if abs(new - m) < 1e-6:
            m = new
            break
        m = new
    return m


def pca_axes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The thesis' principal axes: covariance (divided by n), eigen-decomposition.

    Returns ``axes`` (3, 3) whose rows are unit eigenvectors scaled by the
    standard deviation along them, major first, and the eigenvalues (m^2).
    """
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 3:
        raise InvalidInput(f"pca_axes needs (n >= 3, 3) points, got shape {p.shape}")
    return _principal(p, col_mean(p))


def _principal(p: np.ndarray, mean: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pca_axes` of the points ``p`` (n, 3) with their ``mean``; the covariance in
    float64, column by column."""
    q = [p[:, j] - mean[j] for j in range(3)]
    cov = np.empty((3, 3))
    for i in range(3):
        for j in range(i, 3):
            cov[i, j] = cov[j, i] = float((q[i] * q[j]).sum()) / p.shape[0]
    w, v = np.linalg.eigh(cov)
    order = np.argsort(w)[::-1]
    w = np.clip(w[order], 0.0, None)
    return v[:, order].T * np.sqrt(w)[:, None], w


@dataclass(frozen=True)
class GraspAngles:
    """End-effector roll, pitch, yaw (rad) of the thesis' Algorithm 4; ``tall`` when the major
    axis is z."""

    roll: float
    pitch: float
    yaw: float
    tall: bool


def _atan_ratio(y: float, x: float) -> float:
    """atan(y / x) as the thesis writes it (range (-pi/2, pi/2]); pi/2 when x == 0."""
    return math.pi / 2 if x == 0 else math.atan(y / x)


def thesis_grasp_angles(axes: np.ndarray) -> GraspAngles:
    """The thesis' Algorithm 4 on three principal axes (rows, any order) in the robot frame.

    The axes are sorted by magnitude (major, middle, minor) and each labelled
    with the robot axis on which its projection is largest. A major axis
    labelled z means a tall object: roll 0, pitch -pi/2, yaw atan(minor.y / minor.x);
    otherwise roll atan(minor.y / minor.x), pitch 0, yaw 0.

    "minor" is the object's minor axis in the table plane: the smaller of the two
    axes left when the most vertical one (largest |z| per unit length) is set
    aside. For a tall object or one on its edge that is the 3-D minor axis; for
    one lying flat the 3-D minor axis is the vertical one (the camera sees its top
    face), whose x and y are noise, so the middle axis is used. The angle is then
    the thesis' measured orientation: the in-plane major axis against the robot's
    y axis, modulo pi.
    """
    a = np.asarray(axes, dtype=float)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise InvalidInput("axes must be a finite (3, 3) array of row vectors, "
                           f"got shape {a.shape}")
    norms = np.linalg.norm(a, axis=1)
    if np.any(norms == 0.0):
        raise InvalidInput(f"axes must be non-zero vectors, got lengths {norms.tolist()}")
    order = np.argsort(norms)[::-1]
    major = a[order[0]]
    vertical = int(np.argmax(np.abs(a[:, 2]) / norms))
    minor = a[[i for i in order if i != vertical][-1]]
    if int(np.argmax(np.abs(major))) == 2:
        return GraspAngles(0.0, -math.pi / 2, _atan_ratio(minor[1], minor[0]), True)
    return GraspAngles(_atan_ratio(minor[1], minor[0]), 0.0, 0.0, False)


_UP = np.array([0.0, 0.0, 1.0])


def thesis_axis_angle(axes: np.ndarray, normal: np.ndarray = _UP) -> float:
    """The thesis' measured orientation: angle (rad) of the in-plane major axis to the robot's
    y axis, in [0, pi).

    The largest axis once projected on the plane of ``normal`` is used.
    """
    a = np.asarray(axes, dtype=float)
    n = np.asarray(normal, dtype=float)
    flat = a - np.outer(a @ n, n)
    major = flat[int(np.argmax(np.linalg.norm(flat, axis=1)))]
    e1, e2 = plane_basis(n)
    y = np.array([0.0, 1.0, 0.0])
    y = y - (y @ n) * n
    ang = math.atan2(major @ e2, major @ e1) - math.atan2(y @ e2, y @ e1)
    return float(np.mod(ang, np.pi))


@dataclass(frozen=True)
class Features:
    """Geometric features of one object's points (cloud frame, metres)."""

    centroid: np.ndarray
    box_centre: np.ndarray
    height: float
    extents: np.ndarray
    frame: np.ndarray
    axes: np.ndarray
    eigenvalues: np.ndarray
    shape: str
    radius: float
    footprint: np.ndarray


def describe(points: np.ndarray, normal: np.ndarray, offset: float, *, cylinder_fill: float = 0.9,
             cylinder_aspect: float = 0.8, max_points: int = 5000, bottom: float = 0.0) -> Features:
    """Features of an object standing on the plane ``normal . p + offset = 0``.

    The box: the minimum-area rectangle of the points projected on the plane,
    from the plane up to the robust top height. Object frame: z = plane
    normal, x = the rectangle's long side, origin at the box centre. A
    footprint close to a disc (hull area over rectangle area below
    ``cylinder_fill``, width over length above ``cylinder_aspect``) gives the
    shape hint "cylinder", otherwise "box". Objects of more than
    ``max_points`` points are measured on an even subsample of them (the
    centroid and PCA use all). ``bottom`` (m above the plane) is where the
    box starts: the top of the object it stands on, 0 on the table; the
    height is then the object's own, from ``bottom`` to its top.
    """
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 3:
        raise InvalidInput(f"describe needs (n >= 3, 3) points, got shape {p.shape}")
    n = np.asarray(normal, dtype=float)
    e1, e2 = plane_basis(n)
    # the box comes from an even subsample of big objects: quantiles need no more points
    q = (p[:: -(-p.shape[0] // max_points)] if p.shape[0] > max_points else p).astype(float)
    h = q @ n + offset
    uv = np.stack([q @ e1, q @ e2], axis=1)
    rect = min_area_rectangle(uv, hull_points=2000)
    height = max(top_height(h) - bottom, 0.0)
    origin = -offset * n + bottom * n
    box_centre = origin + rect.centre[0] * e1 + rect.centre[1] * e2 + 0.5 * height * n
    x_axis = math.cos(rect.angle) * e1 + math.sin(rect.angle) * e2
    frame = np.eye(4)
    frame[:3, 0] = x_axis
    frame[:3, 1] = _cross(n, x_axis)
    frame[:3, 2] = n
    frame[:3, 3] = box_centre
    centroid = col_mean(p)
    axes, eig = _principal(p, centroid)
    fill = rect.hull_area / rect.area if rect.area > 0 else 1.0
    is_cyl = fill < cylinder_fill and rect.width > cylinder_aspect * rect.length
    half = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [rect.length / 2, rect.width / 2]
    corners2 = half @ np.array([[math.cos(rect.angle), math.sin(rect.angle)],
                                [-math.sin(rect.angle), math.cos(rect.angle)]]) + rect.centre
    footprint = origin + corners2[:, :1] * e1 + corners2[:, 1:] * e2
    return Features(
        centroid=centroid,
        box_centre=box_centre,
        height=height,
        extents=np.array([rect.length, rect.width, height]),
        frame=frame,
        axes=axes,
        eigenvalues=eig,
        shape="cylinder" if is_cyl else "box",
        radius=(rect.length + rect.width) / 4 if is_cyl else 0.0,
        footprint=footprint,
    )

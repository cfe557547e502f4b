"""validate against exact rational geometry: every gap of 1e-9 world sizes or more, any scale.

The reference works in Fractions on the very doubles the checker gets (centres, radii, the
rectangle's axes as ``Rectangle.axes`` computes them), so it is exact for those inputs. A
case is decisive when the segment misses the obstacle grown by ``delta = 1e-9 D`` (then it
must be valid) or meets it shrunk by ``delta`` (then it must collide); the generated gaps
are at least 1.5 delta away from touching, so nearly every case is decisive.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pgpp_geo.geometry.collision import CollisionChecker, validate_path
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import GAP_RESOLUTION

F = Fraction


def _segment_point_dist2(a, b, p) -> Fraction:
    """Exact squared distance from point p to segment a-b (Fractions)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    fx, fy = p[0] - a[0], p[1] - a[1]
    dd = dx * dx + dy * dy
    t = F(0) if dd == 0 else min(F(1), max(F(0), (fx * dx + fy * dy) / dd))
    cx, cy = a[0] + t * dx - p[0], a[1] + t * dy - p[1]
    return cx * cx + cy * cy


def _circle_meets(a, b, c: Circle, pad: Fraction) -> bool:
    r = F(c.radius) + pad
    if r <= 0:
        return False
    return _segment_point_dist2(a, b, tuple(F(v) for v in c.center)) <= r * r


def _rectangle_meets(a, b, r: Rectangle, pad: Fraction) -> bool:
    """Exact: does segment a-b meet {p : |axes @ (p - c)| <= half + pad} (slabs)?"""
    axes = [[F(float(v)) for v in row] for row in r.axes]
    c = [F(v) for v in r.center]
    half = [F(r.size[0]) / 2 + pad, F(r.size[1]) / 2 + pad]
    if half[0] < 0 or half[1] < 0:
        return False
    rel = [a[0] - c[0], a[1] - c[1]]
    d = [b[0] - a[0], b[1] - a[1]]
    t0, t1 = F(0), F(1)
    for k in range(2):
        p = axes[k][0] * rel[0] + axes[k][1] * rel[1]
        q = axes[k][0] * d[0] + axes[k][1] * d[1]
        if q == 0:
            if abs(p) > half[k]:
                return False
            continue
        ta, tb = (-half[k] - p) / q, (half[k] - p) / q
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
    return t0 <= t1


def _meets(a, b, o, pad: Fraction) -> bool:
    fa, fb = tuple(F(v) for v in a), tuple(F(v) for v in b)
    return (
        _circle_meets(fa, fb, o, pad) if isinstance(o, Circle) else _rectangle_meets(fa, fb, o, pad)
    )


@st.composite
def cases(draw: st.DrawFn):
    """A world of size D at any scale and offset, one obstacle, a segment at gap g from it."""
    size = 10.0 ** draw(st.floats(-7.9, 90))  # 1e-8 itself rounds below the range with offsets
    offset = draw(st.sampled_from([0.0, 1.0, -30.0, 1e3, -1e4])) * size
    x0, y0 = offset, -offset / 2
    cx, cy = x0 + size / 2, y0 + size / 2
    rel_gap = 10.0 ** draw(st.floats(math.log10(1.5 * GAP_RESOLUTION), -2))
    gap = rel_gap * size * draw(st.sampled_from([1.0, -1.0]))
    theta = draw(st.floats(0, 2 * math.pi))
    half_length = size * draw(st.floats(0.01, 0.2))
    if draw(st.booleans()):
        radius = size * draw(st.floats(0.01, 0.2))
        o: Circle | Rectangle = Circle((cx, cy), radius, id="o")
        # The tangent at angle theta, moved out by the gap.
        n = np.array([math.cos(theta), math.sin(theta)])
        p = np.array([cx, cy]) + (radius + gap) * n
        t = np.array([-n[1], n[0]])
    else:
        w, h = size * draw(st.floats(0.02, 0.3)), size * draw(st.floats(0.02, 0.3))
        angle = draw(st.floats(-180, 180))
        o = Rectangle((cx, cy), (w, h), angle, id="o")
        axes = o.axes
        if draw(st.booleans()):
            # Parallel to a side, at the gap beyond it (a fcl box-box degenerate case).
            side = draw(st.integers(0, 3))
            k, sign = side % 2, 1.0 if side < 2 else -1.0
            n = sign * axes[k]
            p = np.array([cx, cy]) + (o.size[k] / 2 + gap) * n
            t = axes[1 - k]
        else:
            # Past a corner, along the corner's diagonal normal (outward), at the gap.
            corner = o.corners[draw(st.integers(0, 3))]
            n = (corner - np.array([cx, cy])) / np.linalg.norm(corner - np.array([cx, cy]))
            p = corner + gap * n
            t = np.array([-n[1], n[0]])
    shift = draw(st.floats(-0.9, 0.9)) * half_length
    a = p + (shift - half_length) * t
    b = p + (shift + half_length) * t
    bounds = (x0, y0, x0 + size, y0 + size)
    world = World(bounds, (x0, y0), (x0 + size, y0 + size), (o,))
    return world, np.array([a, b]), size


@pytest.mark.slow  # exact-Fraction reference
@settings(max_examples=400, deadline=None)
@given(case=cases())
def test_validate_agrees_with_exact_geometry_down_to_1e9_of_the_world(case) -> None:
    world, path, size = case
    o = world.obstacles[0]
    delta = F(GAP_RESOLUTION * size)
    a, b = path
    checker = CollisionChecker(world)
    if not _meets(a, b, o, delta):
        assert checker.segment_free(a, b), "clears by >= 1e-9 D, called a collision"
        v = validate_path(world, path)
        assert v.valid and v.min_clearance > 0
    elif _meets(a, b, o, -delta):
        assert not checker.segment_free(a, b), "enters by >= 1e-9 D, called free"
        v = validate_path(world, path)
        assert not v.valid and v.min_clearance == 0.0
        assert v.hits[0].kind == "collision"


def test_a_gap_of_4e7_is_valid_with_its_clearance() -> None:
    """The issue's case: the fcl box's width (1e-6) used to call any gap under 5e-7 a hit."""
    world = World((0, 0, 10, 10), (1, 1), (9, 9), (Circle((5, 5), 1.0),))
    v = validate_path(world, np.array([[1.0, 6.0000004], [9.0, 6.0000004]]))
    assert v.valid
    assert abs(v.min_clearance - 4e-7) < 1e-12
    touching = validate_path(world, np.array([[1.0, 6.0], [9.0, 6.0]]))
    assert not touching.valid and touching.min_clearance == 0.0


def test_the_same_gap_at_every_scale() -> None:
    """A gap of 4e-8 world sizes is valid at scales 1e-8 to 1e90; touching never is."""
    for exponent in range(-8, 91, 7):
        s = 10.0**exponent
        world = World((0, 0, 10 * s, 10 * s), (s, s), (9 * s, 9 * s), (Circle((5 * s, 5 * s), s),))
        y = 6 * s + 4e-7 * s
        v = validate_path(world, np.array([[s, y], [9 * s, y]]))
        assert v.valid, exponent
        assert math.isclose(v.min_clearance, 4e-7 * s, rel_tol=1e-6), exponent
        inside = validate_path(world, np.array([[s, 6 * s - 4e-7 * s], [9 * s, 6 * s - 4e-7 * s]]))
        assert not inside.valid, exponent

"""The ground polyline (qcmotion.bodies.terrain): heights, slopes, parsing, rough terrain."""

import math

import numpy as np
import pytest

from qcmotion.bodies.terrain import CourseFrame, Terrain
from qcmotion.core.system import InputError


def test_heights_are_continuous_through_the_origin_with_the_given_slopes():
    t = Terrain.parse("-1:0.1,0.5:-0.2,2:0.05")
    assert t.height(0.0) == 0.0
    for x in t.xs[1:]:
        assert t.height(x - 1e-12) == pytest.approx(t.height(x), abs=1e-10)
    for x0, s in ((-3.0, 0.1), (1.0, -0.2), (3.0, 0.05)):
        dh = (t.height(x0 + 1e-3) - t.height(x0 - 1e-3)) / 2e-3
        assert dh == pytest.approx(-math.tan(s), rel=1e-9)  # > 0 slope = downhill
        assert t.slope_at(x0) == s


@pytest.mark.parametrize("text,field", [("0:0,0:0.1", "x[1]"), ("0:0,1:1.5708", "slope[1]"),
                                        ("0:0,,1:0", "item 2"), ("a:b", "item 1"),
                                        ("0:0,1", "item 2"), ("", "string")])
def test_bad_strings_name_the_field(text, field):
    with pytest.raises(InputError, match=field.replace("[", r"\[").replace("]", r"\]")):
        Terrain.parse(text)


def test_rough_terrain_is_seeded():
    a, b = Terrain.rough(3, 4.0, 0.25, 0.03), Terrain.rough(3, 4.0, 0.25, 0.03)
    c = Terrain.rough(4, 4.0, 0.25, 0.03)
    assert a == b and a != c
    assert a.slope_at(0.5) == 0.0 and a.slope_at(10.0) == 0.0  # flat before and after
    inner = np.array(a.slopes[1:-1])
    assert len(inner) == 16 and 0.01 < inner.std() < 0.06


def test_course_frame_to_world_rotates_downhill_down_right():
    f = CourseFrame(1.0, -0.5, 0.1, 2)
    x, y = f.to_world(1.0, 0.0)
    assert (float(x), float(y)) == pytest.approx((1.0 + math.cos(0.1), -0.5 - math.sin(0.1)))

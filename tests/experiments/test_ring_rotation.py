import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.experiments.p1._ring_rotation import lead_deg, rotation_deg, step_rotations

_yy, _xx = np.mgrid[0:40, 0:40] + 0.5


def _ring_image(angles_deg, radius=14.0, width=1.5):
    out = np.zeros((40, 40))
    for a in angles_deg:
        cy = 20 + radius * np.sin(np.radians(a))
        cx = 20 + radius * np.cos(np.radians(a))
        out += np.exp(-((_yy - cy) ** 2 + (_xx - cx) ** 2) / (2 * width**2))
    return out


@settings(max_examples=25, deadline=None)
@given(turn=st.floats(-170, 170), offset=st.floats(0, 360))
def test_rotation_of_blobs_on_the_ring_is_recovered(turn, offset):
    base = [offset, offset + 95, offset + 200, offset + 250]
    a, b = _ring_image(base), _ring_image([x + turn for x in base])
    assert rotation_deg(a, b) == pytest.approx(turn, abs=0.5)
    assert rotation_deg(b, a) == pytest.approx(-turn, abs=0.5)


def test_step_rotations_and_lead():
    base = [10, 120, 230]
    world = np.stack([[_ring_image([x + 10 * t for x in base]) for t in range(4)]])
    fast = np.stack([[_ring_image([x + 12 * t for x in base]) for t in range(4)]])
    np.testing.assert_allclose(step_rotations(world), 10.0, atol=0.5)
    np.testing.assert_allclose(lead_deg(fast, world), [0, 2, 4, 6], atol=0.5)

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.sensing.blob import largest_blob_center


def _image(h=60, w=80):
    img = np.full((h, w, 3), 120, np.uint8)
    img[..., 2] = 140
    return img


def test_no_blob_gives_minus_one():
    np.testing.assert_array_equal(largest_blob_center(_image()), [-1, -1])


def test_largest_of_two_blobs():
    img = _image()
    img[10:14, 10:14] = (30, 200, 30)  # 16 px
    img[30:40, 50:60] = (40, 180, 40)  # 100 px
    np.testing.assert_allclose(largest_blob_center(img), [55 / 80, 35 / 60])


def test_white_and_red_are_not_green():
    img = _image()
    img[5:20, 5:20] = (240, 240, 240)
    img[30:40, 30:40] = (220, 40, 40)
    np.testing.assert_array_equal(largest_blob_center(img), [-1, -1])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 50), st.integers(0, 70), st.integers(2, 10), st.integers(2, 10))
def test_rectangle_centre(r0, c0, h, w):
    img = _image()
    img[r0 : r0 + h, c0 : c0 + w] = (20, 210, 50)
    rows = min(r0 + h, 60) - r0
    cols = min(c0 + w, 80) - c0
    v = largest_blob_center(img)
    np.testing.assert_allclose(v, [(c0 + cols / 2) / 80, (r0 + rows / 2) / 60], atol=1e-9)

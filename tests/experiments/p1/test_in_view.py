"""The in-view counts of ``p1.chains``: which obstacles a predictor of the image can know."""

import numpy as np
import pytest

from anticipation.experiments.p1._ego_motion import FlatWorldEgoMotion
from anticipation.experiments.p1._in_view import lost_in_view, turn_radius_in_view
from anticipation.sensing.obstacles import matched_true


def _image(*boxes):
    img = np.zeros((40, 40), np.float32)
    for r, c in boxes:
        img[r : r + 2, c : c + 2] = 1.0
    return img


def test_matched_true_marks_the_true_blobs_with_a_partner():
    truth = _image((5, 5), (20, 20), (35, 30))
    cents, found = matched_true(_image((6, 5), (35, 31)), truth)
    assert len(cents) == 3
    np.testing.assert_array_equal(found, [True, False, True])
    assert not matched_true(np.zeros((40, 40)), truth)[1].any()


def test_lost_in_view_counts_only_the_blobs_on_the_mask():
    truth = _image((5, 5), (20, 20), (35, 30))[None]
    pred = _image((35, 30))[None]  # only the third blob survives
    assert lost_in_view(pred, truth, np.ones((40, 40), bool)) == ((2, 3), (2, 3))
    mask = np.zeros((40, 40), bool)
    mask[15:, :] = True  # the first blob "entered the view": not counted in view
    assert lost_in_view(pred, truth, mask) == ((2, 3), (1, 2))


def test_turn_radius_is_the_largest_inner_circle_less_the_margin():
    assert turn_radius_in_view((19.5, 19.5)) == pytest.approx(19.0)
    assert turn_radius_in_view((20.25, 19.5)) == pytest.approx(18.25)


@pytest.fixture(scope="module")
def ego():
    return FlatWorldEgoMotion()


def test_content_enters_where_the_movement_brings_new_floor(ego):
    assert ego.source_in_view(0.0, 0.0).all()
    ahead = ego.source_in_view(60.0, 60.0)  # driving forward: new floor enters at the top
    assert not ahead[0].any() and ahead[-1].all()
    back = ego.source_in_view(-60.0, -60.0)
    assert back[0].all() and not back[-1].any()
    spin = ego.source_in_view(25.0, -25.0)  # turning on the spot: only through the corners
    rr, cc = np.meshgrid(np.arange(40) - 20.25, np.arange(40) - 19.5, indexing="ij")
    assert spin[np.hypot(rr, cc) < 18].all()
    assert not spin[0, 0] and not spin[-1, -1]


def test_vanished_in_turn_view_leaves_out_the_corners():
    from anticipation.experiments.p1._in_view import vanished_in_turn_view

    inner, corner = _image((20, 10), (20, 28)), _image((0, 0))
    truth = np.stack([inner + corner] * 3)[None]  # (1, 3, 40, 40)
    assert vanished_in_turn_view(truth, truth) == 0.0
    only_corner = np.stack([inner + corner, corner, corner])[None]
    assert vanished_in_turn_view(only_corner, truth) == 1.0
    only_inner = np.stack([inner] * 3)[None]
    assert vanished_in_turn_view(only_inner, truth) == 0.0  # the corner blob is not counted


def test_back_counts_split_the_start_obstacles_by_radius():
    from anticipation.experiments.p1._in_view import back_counts

    start = (_image((20, 10), (20, 28)) + _image((0, 0)))[None]
    last = _image((20, 10))[None]
    got = back_counts(last, start)
    assert (got["start"], got["back"], got["start_in_view"], got["back_in_view"]) == (3, 1, 2, 1)
    assert got["radius_px"] == pytest.approx(18.25, abs=0.01)

"""Obstacle blobs and the obstacle-level scores of rollouts (``sensing/obstacles.py``).

Every score is checked on hand-made images whose answer follows from the definitions: blobs
of known size and place, predictions that fade, merge, drift or emerge out of nothing.
"""

import numpy as np
import pytest

from anticipation.sensing.obstacles import (
    GATE_PX,
    blob_table,
    blobs,
    count_emerged,
    faded_where,
    lost_share,
    match_blobs,
    obstacle_curve,
    vanished_by_size,
    vanished_kinds,
    vanished_rate,
)


def _square(img, r, c, n=3, value=1.0):
    img[..., r : r + n, c : c + n] = value
    return img


def test_blob_matching_on_hand_made_images():
    img = np.zeros((40, 40))
    img[5:8, 5:8] = 1.0
    img[20:23, 30:33] = 1.0
    true = blobs(img)
    np.testing.assert_allclose(sorted(true.tolist()), [[6, 6], [21, 31]])
    merged = img.copy()
    merged[5:23, 5:33] = 1.0  # one big blob covering both
    m = match_blobs(blobs(merged), true)
    assert m["vanished"] >= 1
    shifted = np.roll(img, 1, axis=1)
    m = match_blobs(blobs(shifted), true)
    assert m["vanished"] == 0 and m["spurious"] == 0
    assert m["centroid_err_sum"] == pytest.approx(2.0)


def test_vanished_by_size_on_hand_made_images():
    truth = np.zeros((1, 2, 40, 40))
    truth[0, 1, 5:7, 5:7] = 1.0  # a 4 px (far) blob
    truth[0, 1, 20:25, 20:25] = 1.0  # a 25 px (near) blob
    pred = truth.copy()
    pred[0, 1, 5:7, 5:7] = 0.3  # the far one faded
    out = vanished_by_size(pred, truth)
    assert out["2-7 px"] == {"true_blobs": 1, "vanished_fraction": 1.0}
    assert out[">= 16 px"] == {"true_blobs": 1, "vanished_fraction": 0.0}
    assert out["8-15 px"]["true_blobs"] == 0


def test_vanished_kinds_tells_fading_from_merging():
    truth = np.zeros((1, 2, 40, 40))
    truth[0, 1, 5:8, 5:8] = 1.0  # blob A
    truth[0, 1, 5:8, 11:14] = 1.0  # blob B, 6 px to the right of A
    truth[0, 1, 30:33, 30:33] = 1.0  # blob C
    pred = truth.copy()
    pred[0, 1, 5:8, 8:11] = 1.0  # a bridge: A and B become one blob centred between them
    pred[0, 1, 30:33, 30:33] = 0.3  # C faded
    out = vanished_kinds(pred, truth)
    assert out["true_blobs"] == 3
    # the merged blob's centroid (6, 9) is within the gate of one of A, B: the other is lost
    assert out["merged_or_moved"] == pytest.approx(1 / 3)
    assert out["faded"] == pytest.approx(1 / 3)
    assert vanished_kinds(truth, truth) == {"true_blobs": 3, "faded": 0.0, "merged_or_moved": 0.0}


def test_faded_where_tells_the_forward_step_from_the_denoiser():
    truth = np.zeros((1, 2, 40, 40))
    truth[0, 1, 5:8, 5:8] = 1.0  # A: the forward model already lost it
    truth[0, 1, 20:23, 20:23] = 1.0  # B: predicted, then erased by the denoiser
    truth[0, 1, 30:33, 5:8] = 1.0  # C: kept
    pre = truth.copy()
    pre[0, 1, 5:8, 5:8] = 0.3
    post = pre.copy()
    post[0, 1, 20:23, 20:23] = 0.0
    out = faded_where(pre, post, truth)
    assert out == {
        "true_blobs": 3,
        "faded_in_forward_step": pytest.approx(1 / 3),
        "erased_by_denoiser": pytest.approx(1 / 3),
    }
    assert faded_where(truth, truth, truth)["erased_by_denoiser"] == 0.0


def test_blob_table_drops_single_pixels_and_reports_areas():
    img = np.zeros((40, 40))
    _square(img, 10, 10, 4)  # 16 px
    img[30, 30] = 1.0  # one pixel: below MIN_BLOB_PX
    img[2, 2:4] = 0.49  # below the threshold
    cents, areas = blob_table(img)
    np.testing.assert_allclose(cents, [[11.5, 11.5]])
    np.testing.assert_array_equal(areas, [16])
    assert blobs(np.zeros((40, 40))).shape == (0, 2)
    # 8-connected: two squares touching at a corner are one blob
    diag = np.zeros((40, 40))
    _square(diag, 5, 5, 2)
    _square(diag, 7, 7, 2)
    assert len(blobs(diag)) == 1


def test_matching_respects_the_gate():
    true = np.array([[10.0, 10.0]])
    near = np.array([[10.0, 10.0 + GATE_PX]])  # on the gate: matched
    far = np.array([[10.0, 10.0 + GATE_PX + 0.1]])
    assert match_blobs(near, true)["matched"] == 1
    m = match_blobs(far, true)
    assert (m["matched"], m["vanished"], m["spurious"]) == (0, 1, 1)
    assert match_blobs(np.zeros((0, 2)), true)["vanished"] == 1


def test_lost_share_and_obstacle_curve_count_per_step():
    truth = np.zeros((1, 3, 40, 40))
    _square(truth, 5, 5)
    _square(truth, 25, 25)
    pred = truth.copy()
    pred[0, 2, 25:28, 25:28] = 0.0  # step 2: one of two obstacles lost
    _square(pred[0, 1], 30, 5)  # step 1: one spurious blob
    assert lost_share(pred[0], truth[0]) == (1, 6)
    curve = obstacle_curve(pred, truth)
    assert curve["count_true"] == [2.0, 2.0, 2.0]
    assert curve["vanished_fraction"] == [0.0, 0.0, 0.5]
    assert curve["spurious_per_true"] == [0.0, 0.5, 0.0]
    assert curve["centroid_err_px"] == [0.0, 0.0, 0.0]
    # step 0 is the start image: only steps 1..T count in the totals
    assert (curve["vanished_total"], curve["true_total"]) == (1.0, 4.0)
    assert vanished_rate(curve) == pytest.approx(0.25)
    assert vanished_rate({"vanished_total": 0.0, "true_total": 0.0}) == 0.0


def test_count_emerged_counts_only_blobs_new_in_the_mental_image_and_absent_in_the_world():
    truth = np.zeros((1, 3, 40, 40), dtype=np.float32)
    truth[:, :, 5:8, 5:8] = 1.0  # a true obstacle, present throughout
    pred = truth.copy()
    pred[0, 1, 5:8, 7:10] = 1.0  # step 1: the obstacle drifts by 2 px (not new)
    pred[0, 1, 5:8, 5:7] = 0.0
    pred[0, 2, 30:33, 30:33] = 1.0  # step 2: a blob where nothing is, and nothing was before
    out = count_emerged(pred, truth, centre=(31.0, 31.0))
    np.testing.assert_array_equal(out["emerged"], [[0, 1]])
    np.testing.assert_array_equal(out["emerged_near"], [[0, 1]])
    np.testing.assert_array_equal(out["spurious"], [[0, 1]])
    np.testing.assert_array_equal(out["blobs"], [[1, 2]])
    assert out["events"] == [(0, 2, 31.0, 31.0)]
    far = count_emerged(pred, truth, centre=(0.0, 39.0))  # > 20 px from the new blob
    np.testing.assert_array_equal(far["emerged_near"], [[0, 0]])
    assert count_emerged(pred, truth, (0.0, 39.0), near_px=50.0)["emerged_near"].sum() == 1
    # a prediction beside a long true brick: its centroid is > 5 px from the brick's centroid
    # but within 5 px of the brick's pixels, so it has not emerged out of noise
    brick = np.zeros((1, 2, 40, 40), dtype=np.float32)
    brick[:, :, 10:12, 10:30] = 1.0  # centroid (10.5, 19.5)
    beside = brick.copy()
    beside[0, 1, 14:17, 10:13] = 1.0  # centroid (15, 11): 9.6 px from it, 3 px below its pixels
    assert count_emerged(beside, brick, (0, 0))["emerged"].sum() == 0
    # a blob that persists from step 2 to 3 emerged once only
    longer = np.concatenate([pred, pred[:, 2:]], axis=1)
    assert count_emerged(longer, np.concatenate([truth, truth[:, 2:]], axis=1), (0, 0))[
        "emerged"
    ].sum() == pytest.approx(1)

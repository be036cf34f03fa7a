from __future__ import annotations

import json

import numpy as np
import pytest

from anticipation.calibration import (
    P1_THRESHOLDS_PX,
    distance_table,
    p1_velocity_set,
    step_motion,
    threshold_meanings,
    write_calibration,
)
from anticipation.sensing.retina import Retina
from anticipation.world.omnicam import OmniCamera


@pytest.fixture(scope="module")
def cam_ret():
    cam = OmniCamera(noise_std=0.0)
    return cam, Retina(cam)


@pytest.fixture(scope="module")
def table(cam_ret):
    cam, ret = cam_ret
    return distance_table(cam, ret, distances_cm=np.arange(0.0, 100.1, 5.0))


def test_velocity_set_is_p1s():
    cmds = p1_velocity_set()
    assert len(cmds) == 38 and len(set(cmds)) == 38
    assert (0, 0) not in cmds
    assert (-60, 60) not in cmds and (60, -20) not in cmds  # fast turns excluded (P1 §3.1)
    assert (-40, 40) in cmds and (60, 60) in cmds and (0, 60) in cmds


def test_distance_calibration_is_monotone(table):
    geo = np.array([r.geometric_px for r in table])
    ren = np.array([r.retina_px for r in table])
    assert (np.diff(geo) > 0).all()
    assert (np.diff(ren) >= 0).all()  # noiseless camera: never decreasing
    assert ren[-1] > ren[0] + 10


def test_distance_calibration_values(table):
    by_cm = {r.distance_cm: r for r in table}
    # the feasibility figures: ~6.5 px at 20 cm, ~18.5 px at 85 cm, >= 20 px beyond 1 m
    assert by_cm[20.0].geometric_px == pytest.approx(6.5, abs=0.5)
    assert by_cm[85.0].geometric_px == pytest.approx(18.5, abs=0.5)
    assert by_cm[100.0].retina_px >= 20.0
    # a brick touching the front is partly hidden by the body but still reads below 6 px
    assert not by_cm[0.0].bottom_visible and by_cm[0.0].retina_px < 6.0
    assert by_cm[20.0].bottom_visible


def test_threshold_meanings_increase(table):
    means = threshold_meanings(table)
    first = [means[f"{t:g}"]["first_above_cm"] for t in P1_THRESHOLDS_PX]
    geo = [means[f"{t:g}"]["geometric_cm"] for t in P1_THRESHOLDS_PX]
    assert all(v is not None for v in first + geo)
    assert first == sorted(first) and geo == sorted(geo)
    assert 10.0 <= first[0] <= 25.0 and 70.0 <= first[-1] <= 110.0


def test_step_motion(cam_ret):
    cam, ret = cam_ret
    rows = {(r.vl, r.vr): r for r in step_motion(cam, ret)}
    assert len(rows) == 38
    for (vl, vr), r in rows.items():
        assert 0.0 < r.median_px <= r.p90_px <= r.max_px
        if vl == vr:  # straight moves
            assert r.max_px < 5.0
        if vl * vr > 0:  # gentle curves
            assert r.max_px < 5.0
    spin = rows[(-40.0, 40.0)]
    assert spin.p90_px > 5.0 and spin.max_px > 5.0
    assert spin.outer_median_px > 2 * rows[(20.0, 20.0)].max_px
    # mirror symmetry of the commands: (vl, vr) and (vr, vl) move the image equally
    assert rows[(20.0, 40.0)].median_px == pytest.approx(rows[(40.0, 20.0)].median_px, rel=0.05)


def test_write_calibration(tmp_path, cam_ret):
    cam, ret = cam_ret
    j, p = write_calibration(tmp_path, cam, ret)
    data = json.loads(j.read_text())
    assert set(data) == {"camera", "retina", "distance_table", "thresholds", "step_motion"}
    assert data["camera"]["gamma_px"] == pytest.approx(cam.gamma)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

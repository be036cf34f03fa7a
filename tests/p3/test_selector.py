import numpy as np
import pytest

from anticipation.errors import ConfigError
from anticipation.simulate.selector import (
    FeatureSource,
    PredictiveActionSelector,
    extrapolate,
    pattern_selector,
)

REF = np.array([0.5, 0.5, 0.5, 0.56])
# per-step change of (v_x, v_y, p_yaw, p_pitch) of idle, left, right, down, up
RATES = np.array(
    [
        [0.0, 0.0, 0.0, 0.0],
        [0.02, 0.0, 0.005, 0.0],
        [-0.02, 0.0, -0.005, 0.0],
        [0.0, -0.025, 0.0, 0.012],
        [0.0, 0.025, 0.0, -0.012],
    ]
)


class StubPredictor:
    """Recalls straight-line basic sequences from the common first sample REF."""

    n_sequences_ = 5
    first_samples_ = np.repeat(REF[None], 5, axis=0)

    def __init__(self):
        self.calls = []

    def generate(self, contexts, n_steps, x0=None):
        contexts = np.asarray(contexts)
        self.calls.append((contexts.tolist(), n_steps))
        t = np.arange(n_steps + 1)[None, :, None]
        return REF + t * RATES[contexts][:, None, :]


@pytest.mark.parametrize(
    ("v_f", "a_s", "expected"),
    [
        ((0.5, 0.5), -1.0, 0),  # centred: idle
        ((0.3, 0.5), -1.0, 1),  # cup left of centre: turn left (cup moves right in the image)
        ((0.7, 0.52), -1.0, 2),
        ((0.5, 0.7), -1.0, 3),  # cup low in the image: look down
        ((0.5, 0.3), -1.0, 4),
        ((0.3, 0.5), 1.0, 2),  # evasion: turn away
        ((0.5, 0.7), 1.0, 4),
    ],
)
def test_choice_on_stub_predictor(v_f, a_s, expected):
    sel = PredictiveActionSelector(StubPredictor(), a_s=a_s)
    out = sel.select(np.array([0.4, 0.6]), np.array(v_f))
    assert out.c_opt == expected
    # V(c) = || v_g + a_s dv_s(c, M1=4) + a_f v_f || by hand
    dv = 4 * RATES[:, :2]
    expected_v = np.linalg.norm(np.array([0.5, 0.5]) + a_s * dv - np.array(v_f), axis=1)
    np.testing.assert_allclose(out.values, expected_v)
    # p_out = p_in + (p(M2 = 3) - p_ref)
    np.testing.assert_allclose(out.p_out, np.array([0.4, 0.6]) + 3 * RATES[expected, 2:])


def test_recall_lengths_and_switching_a_s():
    stub = StubPredictor()
    sel = PredictiveActionSelector(stub)
    sel.select(np.array([0.5, 0.5]), np.array([0.3, 0.5]))
    assert stub.calls == [([0, 1, 2, 3, 4], 4), ([1], 3)]
    sel.a_s = 1.0  # settable while running
    assert sel.select(np.array([0.5, 0.5]), np.array([0.3, 0.5])).c_opt == 2
    # recalled sequences depend only on (c, M): the second cycle recalls only the new one
    assert stub.calls == [([0, 1, 2, 3, 4], 4), ([1], 3), ([2], 3)]


def test_pattern_selector():
    s = np.arange(4.0)
    np.testing.assert_array_equal(pattern_selector(s, "v"), [0, 1])
    np.testing.assert_array_equal(pattern_selector(s, "p"), [2, 3])
    with pytest.raises(ConfigError, match="'m' is 'x'"):
        pattern_selector(s, "x")


class LinearFeature:
    def predict_ahead(self, observations, n_ahead, mask=None):
        obs = np.asarray(observations)
        vel = obs[:, -1] - obs[:, -2]
        k = np.arange(1, n_ahead + 1)[None, :, None]
        return obs[:, -1][:, None] + k * vel[:, None]


def test_feature_source_predicts_when_lost_and_stops_in_baseline():
    lost = np.array([-1.0, -1.0])
    src = FeatureSource(LinearFeature(), window=4)
    for x in (0.40, 0.42, 0.44):
        v, pred = src.update(np.array([x, 0.5]))
        assert not pred
        src.executed(np.zeros(2))
    v1, p1 = src.update(lost)
    src.executed(np.zeros(2))
    v2, _ = src.update(lost)
    assert p1
    np.testing.assert_allclose(v1, [0.46, 0.5])
    np.testing.assert_allclose(v2, [0.48, 0.5])
    base = FeatureSource(LinearFeature(), mode="stop")
    base.update(np.array([0.4, 0.5]))
    base.update(np.array([0.42, 0.5]))
    assert base.update(lost) == (None, True)


def test_feature_source_compensates_self_motion():
    # the cup stands still in the world; the head turns so that the cup moves +0.02 per cycle in
    # the image, as the self-motion predictor says: in the rest frame nothing moves
    lost = np.array([-1.0, -1.0])
    src = FeatureSource(LinearFeature(), window=4)
    for x in (0.40, 0.42, 0.44):
        src.update(np.array([x, 0.5]))
        src.executed(np.array([0.02, 0.0]))
    v1, _ = src.update(lost)
    np.testing.assert_allclose(v1, [0.46, 0.5])
    src.executed(np.zeros(2))  # the head stops: the prediction must stop as well
    v2, _ = src.update(lost)
    np.testing.assert_allclose(v2, [0.46, 0.5])
    literal = FeatureSource(LinearFeature(), window=4, compensate=False)
    for x in (0.40, 0.42, 0.44):
        literal.update(np.array([x, 0.5]))
        literal.executed(np.array([0.02, 0.0]))
    literal.update(lost)
    literal.executed(np.zeros(2))
    np.testing.assert_allclose(literal.update(lost)[0], [0.48, 0.5])


def test_rule_baselines_hold_or_extrapolate_the_rest_frame_window():
    lost = np.array([-1.0, -1.0])
    for mode, expected in (
        ("hold", [[0.44, 0.5], [0.44, 0.5]]),
        ("velocity", [[0.46, 0.5], [0.48, 0.5]]),
    ):
        src = FeatureSource(None, window=4, mode=mode)  # no learned predictor needed
        for x in (0.40, 0.42, 0.44):
            src.update(np.array([x, 0.5]))
            src.executed(np.zeros(2))
        got = [src.update(lost) for _ in range(2)]
        assert all(pred for _, pred in got)
        np.testing.assert_allclose([v for v, _ in got], expected)
    # compensated like P3's prediction: the head turned (+0.02 per cycle in the image) while the
    # cup stood still, so the held cup moves on in the image by what the head does while lost
    src = FeatureSource(None, window=4, mode="velocity")
    for x in (0.40, 0.42, 0.44):
        src.update(np.array([x, 0.5]))
        src.executed(np.array([0.02, 0.0]))
    np.testing.assert_allclose(src.update(lost)[0], [0.46, 0.5])
    src.executed(np.array([0.02, 0.0]))
    np.testing.assert_allclose(src.update(lost)[0], [0.48, 0.5])


def test_extrapolate_fits_a_line_and_stays_in_the_image():
    window = np.array([[0.1, 0.9], [0.3, 0.9], [0.4, 0.95], [0.6, 1.0]])
    out = extrapolate(window, 3, "velocity")
    slope = np.polyfit(np.arange(4), window[:, 0], 1)[0]
    np.testing.assert_allclose(out[:, 0], np.clip(0.6 + slope * np.arange(1, 4), 0, 1))
    assert np.all(out[:, 1] == 1.0)  # clipped at the image border
    np.testing.assert_array_equal(extrapolate(window, 2, "hold"), [[0.6, 1.0], [0.6, 1.0]])
    with pytest.raises(ConfigError, match="'mode' is 'jump'"):
        extrapolate(window, 2, "jump")
    with pytest.raises(ConfigError, match="allowed 'predict', 'stop', 'hold', 'velocity'"):
        FeatureSource(None, mode="search")

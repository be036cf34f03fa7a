import numpy as np
import pytest

from anticipation.errors import ConfigError
from anticipation.simulate.rotation import center_rule, judge_center, rotation_commands


def test_rotation_commands():
    cmds = rotation_commands()
    assert cmds.shape == (2, 5, 2)
    np.testing.assert_array_equal(cmds[0], np.tile([-40.0, 40.0], (5, 1)))
    np.testing.assert_array_equal(cmds[1], np.tile([40.0, -40.0], (5, 1)))


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        (np.full(11, 57.0), True),
        (57.0 + np.array([-1, 1] * 5 + [0]) * 0.9, True),  # variance 0.74 px²
        (57.0 + np.array([-1, 1] * 5 + [0]) * 1.1, False),  # variance 1.10 px²
        (np.linspace(50, 60, 11), False),
    ],
)
def test_center_rule_on_hand_made_values(values, expected):
    assert center_rule(values) is expected


def test_center_rule_batched_and_threshold():
    vals = np.stack([np.full(11, 3.0), np.arange(11.0)])
    np.testing.assert_array_equal(center_rule(vals), [True, False])
    assert center_rule(np.arange(11.0), threshold=11.0) is True  # var = 10


class Turn:
    """Toy model: a left turn (v_L < v_R) rolls the sector ring by +1, a right turn by -1."""

    def predict(self, s, c):
        shift = np.where(c[:, 0] < c[:, 1], 1, -1)
        return np.stack([np.roll(row, k) for row, k in zip(s, shift, strict=True)])


def test_judge_center_orders_right_observation_left():
    obs = np.arange(10.0) * 2
    j = judge_center(Turn(), obs, front_sector=0)
    # left turns bring sectors 9, 8, 7, 6, 5 to the front; right turns 1, 2, 3, 4, 5
    np.testing.assert_array_equal(j.frontal[0], [10, 8, 6, 4, 2, 0, 18, 16, 14, 12, 10])
    assert not j.is_center[0]
    sym = judge_center(Turn(), np.stack([np.full(10, 60.0), obs]), front_sector=3)
    np.testing.assert_array_equal(sym.is_center, [True, False])
    assert sym.predicted_left.shape == (2, 6, 10)


def test_judge_center_bad_sector():
    with pytest.raises(ConfigError, match="front_sector must be an int in \\[0, 9\\]"):
        judge_center(Turn(), np.zeros(10), front_sector=10)

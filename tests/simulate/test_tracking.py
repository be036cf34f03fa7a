"""The closed loop of P3 (simulate.tracking) on a scripted head: no world, no ground truth."""

import numpy as np
import pytest

from anticipation.errors import ConfigError
from anticipation.explore.head_recording import record_object_motion, record_self_motion
from anticipation.models.ctrnn import CTRNN
from anticipation.simulate.selector import V_GOAL
from anticipation.simulate.tracking import LOG_KEYS, P3Models, run_episode


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """Two briefly trained CTRNNs, saved and loaded back as a models directory."""
    root = tmp_path_factory.mktemp("p3models")
    sm = record_self_motion(n_samples=5, seed=0)
    obj = record_object_motion(n_sequences=3, length_range=(30, 30), seed=0)
    CTRNN(n_epochs=30, closed_loop=1.0, seed=0, progress=False).fit(sm.sequences).save(
        root / "self_motion"
    )
    CTRNN(n_epochs=5, closed_loop=0.0, seed=0, progress=False).fit(obj.sequences).save(
        root / "feature"
    )
    return P3Models.load(root)


class ScriptedHead:
    """A head robot that shows a green square where ``blob`` says (or nothing) and logs commands."""

    def __init__(self, blobs, joints=(0.5, 0.5), shape=(40, 60)):
        self.blobs, self.joints, self.shape = list(blobs), np.array(joints), shape
        self.commands = []

    def observe(self):
        img = np.zeros((*self.shape, 3), dtype=np.uint8)
        blob = self.blobs[min(len(self.commands), len(self.blobs) - 1)]
        if blob is not None:
            r, c = blob
            img[r : r + 4, c : c + 4] = (0, 200, 0)
        return img, self.joints.astype(np.float32)

    def command(self, joints):
        self.commands.append(np.array(joints, dtype=float))


def test_loop_logs_observations_and_sends_its_commands(models):
    head = ScriptedHead([(10, 40)] * 6)
    log = run_episode(models, head, 6)
    assert list(log)[: len(LOG_KEYS)] == list(LOG_KEYS) and "e_obs" in log
    assert log["v_obs"].shape == (6, 2) and log["joints"].shape == (6, 2)
    # the blob spans rows 10-13 and columns 40-43: centre (42/60, 12/40)
    np.testing.assert_allclose(log["v_obs"][0], [42 / 60, 12 / 40])
    np.testing.assert_allclose(log["e_obs"], np.linalg.norm(log["v_obs"] - V_GOAL, axis=1))
    assert not log["predicted"].any() and (log["c_opt"] >= 0).all()
    np.testing.assert_array_equal(np.array(head.commands), log["command"])
    assert ((log["command"] >= 0) & (log["command"] <= 1)).all()
    np.testing.assert_allclose(log["joints"], np.tile(head.joints.astype(np.float32), (6, 1)))


def test_stop_mode_holds_the_joints_while_nothing_is_seen(models):
    head = ScriptedHead([(10, 40), None, None, None])
    log = run_episode(models, head, 4, mode="stop")
    assert (log["c_opt"][1:] == -1).all() and log["c_opt"][0] >= 0
    np.testing.assert_array_equal(log["command"][1:], log["joints"][1:])
    assert np.isnan(log["e_obs"][1:]).all() and np.isnan(log["v_used"][1:]).all()


def test_predict_mode_uses_the_feature_predictor_when_lost(models):
    log = run_episode(models, ScriptedHead([(10, 40)] * 9 + [None] * 3), 12)
    assert log["predicted"][9:].all() and not log["predicted"][:9].any()
    assert np.isfinite(log["v_used"][9:]).all() and (log["c_opt"][9:] >= 0).all()


def test_schedule_sets_a_s_per_cycle(models):
    schedule = [-1.0, 1.0, 1.0, -1.0]
    log = run_episode(models, ScriptedHead([(10, 40)]), 4, a_s_schedule=schedule)
    assert log["a_s"].tolist() == schedule


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_steps": 0}, "run_episode: n_steps = 0; allowed: an int >= 1"),
        ({"n_steps": 2.5}, "run_episode: n_steps = 2.5; allowed: an int >= 1"),
        (
            {"n_steps": 3, "a_s_schedule": [1.0]},
            "run_episode: a_s_schedule has 1 values; allowed: at least n_steps = 3",
        ),
    ],
)
def test_bad_arguments_are_refused(models, kwargs, message):
    head = ScriptedHead([None])
    with pytest.raises(ConfigError) as err:
        run_episode(models, head, **kwargs)
    assert str(err.value) == message
    assert head.commands == []


def test_models_load_round_trip(models):
    again = P3Models.load(models.directory)
    assert again.directory == models.directory
    x = np.zeros((1, 8, 2)) + 0.5
    np.testing.assert_allclose(
        again.feature.predict_ahead(x, 2), models.feature.predict_ahead(x, 2)
    )

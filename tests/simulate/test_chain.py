import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError
from anticipation.models.sector_mlp import SectorForwardModel
from anticipation.simulate.chain import Chain


class Drift:
    """Toy forward model: every sector grows by v_L/10 and shrinks by v_R/20 px per link."""

    def predict(self, s, c):
        return s + c[:, :1] / 10 - c[:, 1:] / 20


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 6), st.integers(1, 5), st.integers(0, 2**31 - 1))
def test_rollout_matches_closed_form(batch, n, seed):
    rng = np.random.default_rng(seed)
    start = rng.uniform(30, 90, 10)
    cmds = rng.uniform(-60, 60, (batch, n, 2))
    out = Chain(Drift()).rollout(start, cmds)
    assert out.shape == (batch, n + 1, 10)
    step = cmds[..., 0] / 10 - cmds[..., 1] / 20
    expected = start + np.concatenate([np.zeros((batch, 1)), np.cumsum(step, 1)], 1)[..., None]
    np.testing.assert_allclose(out, expected, atol=1e-9)


def test_output_of_link_t_is_input_of_link_t_plus_1(rng):
    s = rng.uniform(40, 80, (100, 10))
    c = rng.choice([-40.0, 0.0, 40.0], (100, 2))
    model = SectorForwardModel(epochs=20).fit((s, c, s + 1))
    cmds = rng.uniform(-60, 60, (3, 4, 2))
    chain = Chain(model)
    out = chain.rollout(s[:3], cmds)
    x = s[:3]
    for t in range(4):
        x = model.predict(x, cmds[:, t])
        np.testing.assert_allclose(out[:, t + 1], x, rtol=1e-12)
    out_t = chain.rollout(torch.tensor(s[:3]), torch.tensor(cmds))
    assert isinstance(out_t, torch.Tensor)
    np.testing.assert_allclose(out_t.numpy(), out, rtol=1e-12)
    assert chain.n_links_run == 8
    np.testing.assert_allclose(chain.final(s[:3], cmds), out[:, -1])


def test_single_sequence_and_shared_start():
    out = Chain(Drift()).rollout(np.zeros(10), np.array([[10.0, 0.0], [20.0, 0.0]]))
    np.testing.assert_allclose(out[0, :, 0], [0.0, 1.0, 3.0])


@pytest.mark.parametrize(
    ("start", "cmds", "message"),
    [
        (np.zeros(10), np.zeros((2, 3)), "commands must have shape \\(n, 2\\) or \\(B, n, 2\\)"),
        (np.zeros((3, 10)), np.zeros((2, 4, 2)), "sensors must have shape \\(D,\\) or \\(B, D\\)"),
    ],
)
def test_shape_errors(start, cmds, message):
    with pytest.raises(ConfigError, match=message):
        Chain(Drift()).rollout(start, cmds)

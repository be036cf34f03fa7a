import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from _p1_synthetic import make_dataset
from anticipation.denoise.patches import PatchDenoiser
from anticipation.errors import ConfigError
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.simulate.rollout import Anticipator


class Shift:
    """A hand-made forward model: shift the image one pixel per 20 mm/s of v_L."""

    def predict(self, images, commands):
        out = []
        for img, c in zip(torch.as_tensor(images), torch.as_tensor(commands), strict=True):
            out.append(torch.roll(img, int(c[0]) // 20, dims=1))
        return torch.stack(out)


class Halve:
    def transform(self, images):
        return torch.as_tensor(images) * 0.5


def test_step_counts_every_image_predicted():
    sim = Anticipator(Shift())
    x = torch.zeros(4, 40, 40)
    sim.step(x, torch.zeros(4, 2))
    sim.step(x[:1], [20.0, 0.0])
    assert sim.n_steps == 5
    sim.reset_count()
    assert sim.n_steps == 0


@settings(max_examples=15, deadline=None)
@given(b=st.integers(1, 4), t=st.integers(0, 5), keep=st.booleans())
def test_rollout_shapes_and_equals_manual_steps(b, t, keep):
    rng = np.random.default_rng(b * 10 + t)
    x = torch.from_numpy(rng.random((b, 40, 40)).astype(np.float32))
    cmds = torch.from_numpy(rng.choice([-40.0, 0.0, 20.0], size=(b, t, 2)).astype(np.float32))
    sim = Anticipator(Shift(), Halve())
    frames = sim.rollout(x, cmds, keep=keep)
    assert frames.shape == ((b, t + 1, 40, 40) if keep else (b, 2, 40, 40))
    assert sim.n_steps == b * t
    cur = x
    manual = [x]
    for i in range(t):
        cur = (
            torch.stack(
                [
                    torch.roll(c, int(v) // 20, dims=1)
                    for c, v in zip(cur, cmds[:, i, 0], strict=True)
                ]
            )
            * 0.5
        )
        manual.append(cur)
    if keep:
        torch.testing.assert_close(frames, torch.stack(manual, dim=1))
    else:
        torch.testing.assert_close(frames[:, -1], manual[-1])
    torch.testing.assert_close(frames[:, 0], x)


def test_one_start_image_many_futures():
    x = torch.rand(40, 40)
    cmds = torch.tensor([[[20.0, 0.0]] * 3, [[-20.0, 0.0]] * 3])
    frames = Anticipator(Shift()).rollout(x, cmds)
    assert frames.shape == (2, 4, 40, 40)
    torch.testing.assert_close(frames[0, 3], torch.roll(x, 3, dims=1))
    torch.testing.assert_close(frames[1, 3], torch.roll(x, -3, dims=1))


def test_bad_commands_refused():
    sim = Anticipator(Shift())
    with pytest.raises(ConfigError, match=r"commands must be \[B, 2\] with B = 2"):
        sim.step(torch.zeros(2, 40, 40), torch.zeros(3, 2))
    with pytest.raises(ConfigError, match="2 start images but commands for 3"):
        sim.rollout(torch.zeros(2, 40, 40), torch.zeros(3, 4, 2))


def test_with_learned_models():
    data = make_dataset(np.random.default_rng(0), n_sequences=8, steps=3)
    fwd = PixelForwardModel(epochs=2, radius=2, n_hidden=3, progress=False).fit(data)
    den = PatchDenoiser(units_per_patch=50, t_max_per_unit=20, n_iter=2, progress=False)
    den.fit(data.frames)
    sim = Anticipator(fwd, den)
    frames = sim.rollout(data.frames[0], [(25.0, -25.0)] * 3)
    assert frames.shape == (1, 4, 40, 40)
    step1 = den.transform(fwd.predict(data.frames[:1], [[25.0, -25.0]]))
    torch.testing.assert_close(frames[0, 1], step1[0])

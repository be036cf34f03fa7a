import numpy as np
import pytest
import torch

from _p1_synthetic import make_dataset
from anticipation.denoise.patches import PatchDenoiser
from anticipation.errors import ConfigError, ModelFileError
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.transport import TransportForwardModel
from anticipation.simulate import Anticipator, load_anticipator


@pytest.fixture(scope="module")
def data():
    return make_dataset(np.random.default_rng(3), n_sequences=6, steps=4)


@pytest.mark.parametrize("cls", [PixelForwardModel, TransportForwardModel])
def test_any_forward_kind_loads_into_the_same_chain(cls, data, tmp_path):
    model = cls(epochs=2, progress=False, seed=0).fit(data)
    model.save(tmp_path / "forward")
    den = PatchDenoiser(n_iter=2, t_max_per_unit=5.0, progress=False, seed=0).fit(data.frames[:8])
    den.save(tmp_path / "denoiser")
    img, cmd = data.frames[:2], data.commands[:2]
    raw = load_anticipator(tmp_path / "forward")
    assert raw.denoiser is None
    torch.testing.assert_close(raw.step(img, cmd), Anticipator(model).step(img, cmd))
    chain = load_anticipator(tmp_path / "forward", tmp_path / "denoiser", prediction_noise=0.01)
    want = Anticipator(model, den, prediction_noise=0.01).step(img, cmd)
    np.testing.assert_allclose(chain.step(img, cmd).numpy(), want.numpy(), atol=1e-6)


def test_missing_directories_and_bad_noise_are_refused(data, tmp_path):
    with pytest.raises(ModelFileError, match="nowhere"):
        load_anticipator(tmp_path / "nowhere")
    PixelForwardModel(epochs=1, progress=False, seed=0).fit(data).save(tmp_path / "forward")
    with pytest.raises(ConfigError, match="no denoiser"):
        load_anticipator(tmp_path / "forward", prediction_noise=0.1)


def test_novelty_gate_is_set_on_the_loaded_denoiser(data, tmp_path):
    TransportForwardModel(epochs=1, progress=False, seed=0).fit(data).save(tmp_path / "forward")
    den = PatchDenoiser(n_iter=2, t_max_per_unit=5.0, progress=False, seed=0).fit(data.frames[:8])
    den.save(tmp_path / "denoiser")
    chain = load_anticipator(tmp_path / "forward", tmp_path / "denoiser", novelty_quantile=0.99)
    assert chain.denoiser.novelty_quantile == 0.99
    img, cmd = data.frames[:2], data.commands[:2]
    want = Anticipator(TransportForwardModel.load(tmp_path / "forward"), den.set_novelty_gate(0.99))
    np.testing.assert_allclose(chain.step(img, cmd).numpy(), want.step(img, cmd).numpy(), atol=1e-6)
    assert (
        load_anticipator(tmp_path / "forward", tmp_path / "denoiser").denoiser.novelty_quantile
        is None
    )
    with pytest.raises(ConfigError, match="needs a denoiser"):
        load_anticipator(tmp_path / "forward", novelty_quantile=0.99)
    with pytest.raises(ConfigError, match="'novelty_quantile' parameter"):
        load_anticipator(tmp_path / "forward", tmp_path / "denoiser", novelty_quantile=0.5)

"""Model files are device-free; models train, load and predict on a requested device (issue 17).

On a machine without a GPU the CUDA comparisons are skipped with a message; the same code paths
(device passed in, tensors created on it) run on the CPU in the other tests.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from _p1_synthetic import make_dataset
from anticipation.denoise.patches import PatchDenoiser
from anticipation.models.ctrnn import CTRNN
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.registry import load_forward_model
from anticipation.models.sector_mlp import SectorForwardModel
from anticipation.models.transport import TransportForwardModel
from anticipation.simulate.rollout import Anticipator

needs_gpu = pytest.mark.skipif(
    not torch.cuda.is_available(),
    reason="no CUDA GPU: the CPU-vs-GPU comparison of issue 17 needs one (the device plumbing "
    "is tested on the CPU)",
)

CPU_GPU_RTOL = 1e-3
"""Stated tolerance of a short training on CPU vs GPU (float32 sums in another order)."""


@pytest.fixture(scope="module")
def data():
    return make_dataset(np.random.default_rng(11), n_sequences=8, steps=3)


def _bytes(path):
    return {p.name: p.read_bytes() for p in sorted(path.iterdir())}


def _pixel(data, device=None, epochs=3):
    return PixelForwardModel(epochs=epochs, progress=False, seed=5).fit(data, device=device)


def test_pixel_model_same_numbers_with_device_cpu_as_without(data, tmp_path):
    a = _pixel(data).save(tmp_path / "a")
    b = _pixel(data, "cpu").save(tmp_path / "b")
    assert _bytes(a) == _bytes(b)


@pytest.mark.parametrize("cls", [PixelForwardModel, TransportForwardModel])
def test_forward_model_files_round_trip_onto_the_cpu_byte_identical(cls, data, tmp_path):
    model = cls(epochs=2, progress=False, seed=1).fit(data, device="cpu")
    first = model.save(tmp_path / "first")
    loaded = cls.load(first, device="cpu")
    assert loaded.device == torch.device("cpu")
    again = loaded.save(tmp_path / "again")
    assert _bytes(first) == _bytes(again)
    via_registry = load_forward_model(first, device="cpu")
    for name in ("weights_in_", "logits_", "appearance_", "reaction_", "bias_out_"):
        if hasattr(model, name):
            assert torch.equal(getattr(loaded, name), getattr(model, name))
    x = data.frames[data.src[:5]]
    c = data.commands[:5]
    # the same weights; the GEMM kernel may round differently with the buffers' alignment
    torch.testing.assert_close(loaded.predict(x, c), model.predict(x, c), rtol=0, atol=1e-6)
    torch.testing.assert_close(via_registry.predict(x, c), loaded.predict(x, c), rtol=0, atol=0)
    assert model.to("cpu") is model


def test_predictions_come_back_on_the_device_of_the_input(data):
    model = _pixel(data, "cpu", epochs=1)
    out = model.predict(data.frames[:2], data.commands[:2])
    assert out.device == torch.device("cpu")
    out_t = model.predict(torch.from_numpy(data.frames[:2]), torch.from_numpy(data.commands[:2]))
    assert torch.equal(out, out_t)


def test_sector_and_ctrnn_files_round_trip_onto_the_cpu(rng, tmp_path):
    sensors = rng.uniform(40.0, 80.0, (80, 10))
    commands = rng.choice(np.arange(-60.0, 61.0, 20.0), (80, 2))
    sec = SectorForwardModel(epochs=10, seed=2).fit((sensors, commands, sensors + 1), device="cpu")
    p = sec.save(tmp_path / "sector")
    back = SectorForwardModel.load(p, device="cpu")
    assert _bytes(p) == _bytes(back.save(tmp_path / "sector2"))
    s = torch.as_tensor(sensors[:4])
    c = torch.as_tensor(commands[:4])
    assert torch.equal(back.predict(s, c), sec.predict(s, c))

    seqs = [np.linspace([0.5, 0.4], [0.5 + dx, 0.4], 5) for dx in (0.0, 0.2, -0.2)]
    net = CTRNN(n_context=3, n_epochs=5, seed=1, progress=False).fit(seqs, device="cpu")
    q = net.save(tmp_path / "ctrnn")
    net2 = CTRNN.load(q, device="cpu")
    assert _bytes(q) == _bytes(net2.save(tmp_path / "ctrnn2"))
    np.testing.assert_array_equal(net2.generate([0, 1], 4), net.generate([0, 1], 4))
    ref = CTRNN(n_context=3, n_epochs=5, seed=1, progress=False).fit(seqs)
    np.testing.assert_array_equal(ref.loss_curve_, net.loss_curve_)


@pytest.fixture(scope="module")
def denoiser(data):
    return PatchDenoiser(
        n_components=2, units_per_patch=40, t_max_per_unit=20, n_iter=3, progress=False
    ).fit(data.frames, device="cpu")


def test_denoiser_file_is_device_free_and_loads_onto_the_cpu(denoiser, data, tmp_path):
    p = denoiser.save(tmp_path / "den")
    back = PatchDenoiser.load(p, device="cpu")
    assert back.device == torch.device("cpu")
    assert _bytes(p) == _bytes(back.save(tmp_path / "den2"))
    x = data.frames[:4]
    assert torch.equal(back.transform(x), denoiser.transform(x))


def test_prediction_noise_passed_to_transform_leaves_the_estimator_alone(denoiser, data):
    x = data.frames[:6] * 0.9 + 0.05
    ref = PatchDenoiser(**denoiser.get_params())
    ref.mixtures_, ref.background_, ref.n_train_ = (
        denoiser.mixtures_,
        denoiser.background_,
        denoiser.n_train_,
    )
    ref.prediction_noise = 0.02
    ref._pack()
    given = denoiser.transform(x, prediction_noise=0.02)
    assert denoiser.prediction_noise == 0.0
    assert torch.equal(given, ref.transform(x))
    assert torch.equal(denoiser.transform(x), denoiser.transform(x, prediction_noise=0.0))
    from anticipation.errors import ConfigError

    with pytest.raises(ConfigError, match=r"transform: prediction_noise -0.1; allowed"):
        denoiser.transform(x, prediction_noise=-0.1)


def test_anticipator_passes_its_prediction_noise_to_the_denoiser(denoiser, data):
    model = _pixel(data, "cpu", epochs=1)
    x, c = data.frames[:3], data.commands[:3]
    with_s2 = Anticipator(model, denoiser, prediction_noise=0.02).step(x, c)
    expect = denoiser.transform(model.predict(x, c), prediction_noise=0.02)
    assert torch.equal(with_s2, expect)
    assert Anticipator(model, denoiser).device == torch.device("cpu")
    from anticipation.errors import ConfigError

    with pytest.raises(ConfigError, match="prediction_noise 2.0; allowed"):
        Anticipator(model, denoiser, prediction_noise=2.0)
    with pytest.raises(ConfigError, match="there is no denoiser"):
        Anticipator(model, None, prediction_noise=0.01)


# ----------------------------------------------------------------------------- with a GPU
@needs_gpu
def test_short_training_on_cuda_agrees_with_the_cpu(data, tmp_path):
    cpu = _pixel(data, "cpu", epochs=20)
    gpu = _pixel(data, "cuda", epochs=20)
    assert gpu.device.type == "cuda"
    np.testing.assert_allclose(gpu.history_.train_loss, cpu.history_.train_loss, rtol=CPU_GPU_RTOL)
    x, c = data.frames[data.src[:16]], data.commands[:16]
    torch.testing.assert_close(gpu.predict(x, c), cpu.predict(x, c), rtol=0, atol=5e-3)
    # saved from the GPU, read on the CPU: the same predictions as on the GPU
    back = PixelForwardModel.load(gpu.save(tmp_path / "g"), device="cpu")
    torch.testing.assert_close(back.predict(x, c), gpu.predict(x, c), rtol=0, atol=1e-5)


@needs_gpu
def test_the_file_bytes_do_not_depend_on_the_device_the_weights_are_on(data, tmp_path):
    model = _pixel(data, "cpu")
    a = model.save(tmp_path / "cpu")
    b = model.to("cuda").save(tmp_path / "cuda")
    assert _bytes(a) == _bytes(b)
    den = PixelForwardModel.load(a, device="cuda")
    assert den.device.type == "cuda"
    frames = torch.from_numpy(data.frames[:2]).cuda()
    assert den.predict(frames, torch.zeros(2, 2).cuda()).device.type == "cuda"


@needs_gpu
def test_denoiser_em_and_rollout_on_cuda_agree_with_the_cpu(data, denoiser):
    gpu = PatchDenoiser(**denoiser.get_params()).fit(data.frames, device="cuda")
    x = data.frames[:8]
    diff = (gpu.transform(x) - denoiser.transform(x)).abs().mean()
    assert float(diff) < 1e-3
    model = _pixel(data, "cpu", epochs=2)
    start = data.frames[0]
    cpu_roll = Anticipator(model, denoiser).rollout(start, [(20.0, -20.0)] * 3)
    gpu_roll = Anticipator(model.to("cuda"), gpu).rollout(start, [(20.0, -20.0)] * 3)
    assert gpu_roll.device == torch.device("cpu")
    assert float((gpu_roll - cpu_roll).abs().mean()) < 1e-2

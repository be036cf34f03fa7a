"""The fused CPU kernels (models/cpu_kernels.py) against the torch paths they replace."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from test_transport import _random_model

from _p1_synthetic import make_dataset
from anticipation.denoise.novelty import novelty_thresholds
from anticipation.denoise.patches import PatchDenoiser
from anticipation.errors import ConfigError
from anticipation.models import cpu_kernels
from anticipation.models.pixel_mlp import N_PIXELS, PixelForwardModel
from anticipation.models.transport import TransportForwardModel

pytest.importorskip("numba")


def _forward(seed: int, active_fraction: float = 0.8) -> PixelForwardModel:
    """An Eq. 1 model with random weights, some pixels constant (as a fitted model has)."""
    rng = np.random.default_rng(seed)
    m = PixelForwardModel(
        seed=seed, n_hidden=int(rng.integers(3, 16)), radius=int(rng.choice([2, 5])), init_range=1.0
    )
    active = rng.random((40, 40)) < active_fraction
    m._set_structure(active)
    m.constant_ = np.where(active, 0.0, rng.random((40, 40))).astype(np.float32)
    m._constant_flat = torch.from_numpy(m.constant_.ravel().copy())
    m._init_weights(int(active.sum()), rng, torch.device("cpu"))
    return m


def _both(monkeypatch, fn):
    """``fn()`` through the torch paths and through the fused kernels."""
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "torch")
    ref = fn()
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "numba")
    return ref, fn()


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    batch=st.integers(1, cpu_kernels.FUSED_MAX_BATCH),
    scale=st.floats(0.1, 2.0),
)
def test_fused_forward_equals_the_torch_rows(seed, batch, scale):
    m = _forward(seed)
    rng = np.random.default_rng(seed + 1)
    images = torch.from_numpy((rng.random((batch, 40, 40)) * scale).astype(np.float32))
    commands = torch.from_numpy(rng.uniform(-60, 60, (batch, 2)).astype(np.float32))
    with pytest.MonkeyPatch.context() as mp:
        ref, fused = _both(mp, lambda: m.predict(images, commands))
    assert fused.shape == ref.shape == (batch, 40, 40) and fused.dtype == torch.float32
    torch.testing.assert_close(fused, ref, rtol=0, atol=2e-5)
    inactive = torch.from_numpy(~m.active_)
    assert torch.equal(fused[:, inactive], ref[:, inactive])  # the constants, untouched


def test_padding_keeps_every_sum_and_reads_the_zero_column():
    m = _forward(3)
    params = [t.numpy() for t in m._params()]
    index = m._index.numpy().reshape(m._pixels.numel(), m.n_inputs)
    (w_pad, *rest), i_pad = cpu_kernels.padded_pixel_mlp(params, index, zero_column=N_PIXELS)
    assert w_pad.shape[2] % cpu_kernels.SIMD_FLOATS == 0 and w_pad.shape[2] >= m.n_inputs
    assert np.array_equal(w_pad[:, :, : m.n_inputs], params[0])
    assert not w_pad[:, :, m.n_inputs :].any() and (i_pad[:, m.n_inputs :] == N_PIXELS).all()
    assert all(np.array_equal(a, b) for a, b in zip(rest, params[1:], strict=True))


def test_fused_forward_follows_new_weights():
    """The packed copies are rebuilt when training changes the weights in place."""
    m = _forward(5)
    x, c = torch.rand(1, 40, 40), torch.tensor([[20.0, -20.0]])
    before = m.predict(x, c)
    m.weights_in_.mul_(0.5)
    with pytest.MonkeyPatch.context() as mp:
        ref, fused = _both(mp, lambda: m.predict(x, c))
    torch.testing.assert_close(fused, ref, rtol=0, atol=2e-5)
    assert not torch.allclose(fused, before)


def test_numbers_per_thread_count(monkeypatch, images, den):
    """Bit for bit the same at one thread count; the serial and parallel builds to rounding."""
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "numba")
    m = _forward(7)
    x = torch.from_numpy(images[:3])
    c = torch.tensor([[25.0, -25.0], [40.0, 40.0], [-30.0, 10.0]])
    threads = torch.get_num_threads()
    out = {}
    try:
        for n in (1, 2, 1, 2):
            torch.set_num_threads(n)
            y = den.transform(m.predict(x, c))
            assert n not in out or torch.equal(out[n], y)
            out[n] = y
    finally:
        torch.set_num_threads(threads)
    torch.testing.assert_close(out[1], out[2], rtol=0, atol=2e-5)


@pytest.fixture(scope="module")
def images():
    return make_dataset(np.random.default_rng(11), n_sequences=16, steps=4).frames


@pytest.fixture(scope="module")
def den(images):
    return PatchDenoiser(
        n_components=3, units_per_patch=30, t_max_per_unit=40, n_iter=4, progress=False
    ).fit(images)


@pytest.mark.parametrize("noise", [0.0, 0.004])
@pytest.mark.parametrize("gate", [None, 0.99])
def test_fused_denoiser_equals_the_torch_chunk(monkeypatch, images, den, noise, gate):
    rng = np.random.default_rng(2)
    # predictions: noisy, partly negative, some blank tiles and tiles without a mixture
    x = images[:5] + 0.08 * rng.standard_normal((5, 40, 40))
    x[1, :12, :12] = 0.05
    x = torch.from_numpy(x.astype(np.float32))
    den.novelty_thresholds_ = novelty_thresholds(den, torch.from_numpy(images[:40]))
    den.set_novelty_gate(gate)
    try:
        ref, fused = _both(monkeypatch, lambda: den.transform(x, prediction_noise=noise))
    finally:
        den.set_novelty_gate(None)
    torch.testing.assert_close(fused, ref, rtol=0, atol=2e-5)


def test_fused_denoiser_with_mixed_sign_weights(monkeypatch, images):
    """The general line-6 form (w of both signs: no single norm) is the same in both paths."""
    den = PatchDenoiser(
        n_components=5, units_per_patch=10, t_max_per_unit=40, n_iter=3, progress=False
    ).fit(images[:40])
    noise = 0.1 * np.random.default_rng(3).standard_normal((8, 40, 40))
    x = torch.from_numpy((images[40:48] + noise).astype(np.float32))
    general = den._pack_for(0.0)
    assert general["w_sign"] == -1.0  # q < d: every w ≤ 0, one norm; force the general form
    general["w_sign"] = 0.0
    ref, fused = _both(monkeypatch, lambda: den.transform(x))
    torch.testing.assert_close(fused, ref, rtol=0, atol=2e-5)


def test_choice_of_path(monkeypatch):
    cpu = torch.device("cpu")
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "auto")
    assert cpu_kernels.use_fused(cpu, 1) and cpu_kernels.use_fused(cpu, 8)
    assert not cpu_kernels.use_fused(cpu, cpu_kernels.FUSED_MAX_BATCH + 1)
    assert not cpu_kernels.use_fused(cpu, 0)
    assert not cpu_kernels.use_fused(torch.device("meta"), 1)  # never off the CPU
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "torch")
    assert not cpu_kernels.use_fused(cpu, 1)
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "fast")
    with pytest.raises(ConfigError, match=r"ANTICIPATION_KERNELS.*'fast'.*auto, torch, numba"):
        cpu_kernels.use_fused(cpu, 1)


def test_numba_required_but_missing(monkeypatch):
    monkeypatch.setattr(cpu_kernels, "numba_available", lambda: False)
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "numba")
    with pytest.raises(ConfigError, match="Numba does not import"):
        cpu_kernels.use_fused(torch.device("cpu"), 1)
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "auto")
    assert not cpu_kernels.use_fused(torch.device("cpu"), 1)  # auto falls back to torch


def _transport(seed: int, appearance: bool, padding: str) -> TransportForwardModel:
    """test_transport's random fitted model, radius 3, with or without its appearance source."""
    m = _random_model(seed, radius=3, padding=padding)
    m.appearance, m.sharpness = appearance, 1.5
    return m


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    appearance=st.booleans(),
    padding=st.sampled_from(["zeros", "edge"]),
    commands=st.lists(
        st.sampled_from([(25.0, -25.0), (60.0, 60.0), (-40.0, 40.0), (10.0, 30.0)]),
        min_size=1,
        max_size=cpu_kernels.FUSED_MAX_BATCH,
    ),
)
def test_fused_transport_equals_the_torch_paths(seed, appearance, padding, commands):
    m = _transport(seed, appearance, padding)
    rng = np.random.default_rng(seed)
    x = torch.from_numpy(rng.random((len(commands), 40, 40)).astype(np.float32))
    c = torch.tensor(commands)
    with pytest.MonkeyPatch.context() as mp:
        ref, fused = _both(mp, lambda: m.predict(x, c))
    torch.testing.assert_close(fused, ref, rtol=0, atol=2e-5)


def test_fused_denoiser_follows_a_new_calibration(monkeypatch, images):
    """New gate thresholds (calibrate_novelty) reach the fused path as they reach torch's."""
    den = PatchDenoiser(
        n_components=3, units_per_patch=30, t_max_per_unit=40, n_iter=3, progress=False
    ).fit(images[:40])
    x = torch.from_numpy((images[40:44] + 0.2).astype(np.float32))
    den.set_novelty_gate(0.9)
    monkeypatch.setenv(cpu_kernels.KERNELS_ENV, "numba")
    before = den.transform(x)
    den.calibrate_novelty(np.clip(images[:40] + 0.3, 0, 1))
    ref, fused = _both(monkeypatch, lambda: den.transform(x))
    torch.testing.assert_close(fused, ref, rtol=0, atol=2e-5)
    assert not torch.equal(fused, before)  # the new thresholds changed which tiles stay

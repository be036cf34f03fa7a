"""The novelty gate of the patch denoiser (issue 15): unexplained tiles stay as predicted."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from _p1_synthetic import make_dataset
from anticipation.denoise.novelty import NEVER, NOVELTY_QUANTILES
from anticipation.denoise.patches import CENTRE, PatchDenoiser, extract_patches
from anticipation.errors import ConfigError


@pytest.fixture(scope="module")
def images():
    return make_dataset(np.random.default_rng(1), n_sequences=24, steps=4).frames


@pytest.fixture(scope="module")
def den(images):
    return PatchDenoiser(
        n_components=3, units_per_patch=40, t_max_per_unit=50, n_iter=5, progress=False
    ).fit(images)


def _stripes(images):
    """Training images with rows of thin vertical bars painted in: patches the arena never had."""
    out = np.array(images[:4], dtype=np.float32)
    out[:, 4:36, 6:34:2] = 1.0
    return out


def test_thresholds_are_the_training_quantiles_per_tile(den, images):
    thr = den.novelty_thresholds_
    assert thr.shape == (len(NOVELTY_QUANTILES), 100)
    live = thr[0] < NEVER
    assert live.sum() == sum(mx is not None for mx in den.mixtures_)
    assert (np.diff(thr[:, live], axis=0) >= 0).all()  # quantiles rise with the level
    dist, blank = den.best_unit_distance(images)
    k = int(np.argmax(den.n_train_))
    kept = dist[~blank[:, k], k].double()
    want = torch.quantile(kept, torch.tensor(NOVELTY_QUANTILES, dtype=torch.float64))
    np.testing.assert_allclose(thr[:, k], want.numpy(), rtol=1e-5)
    # at quantile 1 no training patch is novel
    assert bool((dist[~blank] <= torch.from_numpy(thr[-1]).expand_as(dist)[~blank] + 1e-4).all())


def test_gate_keeps_novel_tiles_and_denoises_the_rest(den, images):
    x = _stripes(images)
    plain = den.transform(x)
    den.novelty_quantile = 0.99
    try:
        gated = den.transform(x)
        dist, blank = den.best_unit_distance(x)
    finally:
        den.novelty_quantile = None
    novel = (dist > torch.from_numpy(den.novelty_thresholds_[3])) & ~blank  # 0.99 is row 3
    assert novel.any() and (~novel & ~blank).any()
    xp = extract_patches(torch.from_numpy(x))[:, :, torch.from_numpy(CENTRE)]
    gp = extract_patches(gated)[:, :, torch.from_numpy(CENTRE)]
    pp = extract_patches(plain)[:, :, torch.from_numpy(CENTRE)]
    torch.testing.assert_close(gp[novel], xp[novel], rtol=0, atol=0)
    torch.testing.assert_close(gp[~novel], pp[~novel], rtol=0, atol=0)
    # the bars survive only with the gate
    bars = x >= 0.5
    assert float((gated.numpy() >= 0.5)[bars].mean()) > float((plain.numpy() >= 0.5)[bars].mean())


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_gated_batch_equals_the_gated_loop(den, images, noise):
    x = _stripes(images)[:2]
    den.novelty_quantile = 0.95
    try:
        fast = den.transform(x, prediction_noise=noise)
        for b in range(2):
            torch.testing.assert_close(
                fast[b], den.transform_loop(x[b], prediction_noise=noise), rtol=0, atol=1e-4
            )
    finally:
        den.novelty_quantile = None


@settings(max_examples=15, deadline=None)
@given(q=st.sampled_from(NOVELTY_QUANTILES), seed=st.integers(0, 2**16))
def test_gate_output_is_input_or_plain_denoising_per_tile(den, images, q, seed):
    rng = np.random.default_rng(seed)
    x = np.clip(images[:2] + 0.3 * rng.standard_normal((2, 40, 40)), 0, 1).astype(np.float32)
    plain = extract_patches(den.transform(x))[:, :, torch.from_numpy(CENTRE)]
    den.novelty_quantile = q
    try:
        gated = extract_patches(den.transform(x))[:, :, torch.from_numpy(CENTRE)]
    finally:
        den.novelty_quantile = None
    inp = extract_patches(torch.from_numpy(x))[:, :, torch.from_numpy(CENTRE)]
    same_plain = (gated == plain).all(-1)
    same_input = (gated == inp).all(-1)
    assert bool((same_plain | same_input).all())


def test_save_load_keeps_thresholds_and_old_files_need_calibration(den, images, tmp_path):
    path = den.save(tmp_path / "den")
    back = PatchDenoiser.load(path)
    np.testing.assert_array_equal(back.novelty_thresholds_, den.novelty_thresholds_)
    del back.novelty_thresholds_  # a model file written before the gate
    back.novelty_quantile = 0.99
    with pytest.raises(ConfigError, match="calibrate_novelty"):
        back.transform(images[:1])
    back.calibrate_novelty(images)
    np.testing.assert_allclose(back.novelty_thresholds_, den.novelty_thresholds_, rtol=1e-6)
    back.transform(images[:1])


def test_quantile_outside_the_grid_is_refused(den, images):
    den.novelty_quantile = 0.97
    try:
        with pytest.raises(ConfigError, match="'novelty_quantile' parameter"):
            den.transform(images[:1])
    finally:
        den.novelty_quantile = None

import json

import numpy as np
import pytest
import torch

from _p1_synthetic import make_dataset
from anticipation.denoise.patches import (
    CENTRE,
    PatchDenoiser,
    compose_tiles,
    extract_patches,
    patch_prediction_noise,
)
from anticipation.errors import ConfigError, ModelFileError


@pytest.fixture(scope="module")
def images():
    return make_dataset(np.random.default_rng(1), n_sequences=24, steps=4).frames


def _fit(images, q, **kw):
    return PatchDenoiser(
        n_components=q, units_per_patch=40, t_max_per_unit=50, n_iter=5, progress=False, **kw
    ).fit(images)


@pytest.fixture(scope="module")
def den5(images):
    return _fit(images, 5)


@pytest.fixture(scope="module")
def small_fits(images):
    return {q: _fit(images[:60], q) for q in (0, 2, 64)}


def test_patches_round_trip(rng):
    x = torch.from_numpy(rng.random((3, 40, 40)).astype(np.float32))
    p = extract_patches(x)
    assert p.shape == (3, 100, 64)
    torch.testing.assert_close(compose_tiles(p[:, :, torch.from_numpy(CENTRE)]), x)
    # the border of tile 0 lies outside the image: zeros
    assert float(p[:, 0].reshape(3, 8, 8)[:, :2].abs().max()) == 0.0
    torch.testing.assert_close(p[:, 11].reshape(3, 8, 8), x[:, 2:10, 2:10])


def test_units_follow_n_over_100_plus_1(images, den5):
    per_tile, _ = den5.training_patches(images)
    for k, mx in enumerate(den5.mixtures_):
        n = per_tile[k].shape[0]
        assert den5.n_train_[k] == n
        if n == 0:
            assert mx is None
        else:
            assert mx.n_units == min(n // 40 + 1, n)
            assert (per_tile[k].max(axis=1) >= 0.2).all()


@pytest.mark.parametrize("q", [0, 2, 64])
def test_batched_denoising_equals_algorithm_1_loop(images, small_fits, q):
    den = small_fits[q]
    noisy = images[:3] + 0.05 * np.random.default_rng(0).standard_normal((3, 40, 40))
    fast = den.transform(noisy.astype(np.float32))
    for b in range(3):
        torch.testing.assert_close(fast[b], den.transform_loop(noisy[b]), rtol=0, atol=1e-4)


def test_prediction_noise_changes_the_choice_and_matches_the_loop(images, den5):
    noisy = (images[:3] + 0.1 * np.random.default_rng(4).standard_normal((3, 40, 40))).astype(
        np.float32
    )
    literal = den5.transform(noisy)
    den5.prediction_noise = 0.02  # re-packed on the next transform
    try:
        aware = den5.transform(noisy)
        for b in range(3):
            torch.testing.assert_close(aware[b], den5.transform_loop(noisy[b]), rtol=0, atol=1e-4)
    finally:
        den5.prediction_noise = 0.0
    assert float((aware - literal).abs().max()) > 0.05
    torch.testing.assert_close(den5.transform(noisy), literal, rtol=0, atol=0)
    den5.prediction_noise = -0.01  # checked when it is next used
    try:
        with pytest.raises(ConfigError, match="'prediction_noise' parameter"):
            den5.transform(noisy)
    finally:
        den5.prediction_noise = 0.0


def test_patch_prediction_noise_measures_the_error_of_non_blank_patches(rng):
    actual = np.zeros((50, 40, 40), dtype=np.float32)
    actual[:, 10:20, 10:20] = 1.0  # one dark square: the only non-blank patches
    predicted = actual.copy()
    predicted[:, 8:22, 8:22] += 0.1 * rng.standard_normal((50, 14, 14)).astype(np.float32)
    s2 = patch_prediction_noise(predicted, actual)
    pp, ap = extract_patches(torch.from_numpy(predicted)), extract_patches(torch.from_numpy(actual))
    live = pp.amax(dim=2) >= 0.2
    assert s2 == pytest.approx(float(((pp - ap) ** 2).mean(dim=2)[live].mean()), rel=1e-6)
    assert 0.1**2 * 0.3 < s2 < 0.1**2  # the noise covers part of each live patch
    with pytest.raises(ConfigError, match="near-blank"):
        patch_prediction_noise(np.zeros((2, 40, 40)), np.zeros((2, 40, 40)))
    with pytest.raises(ConfigError, match="differ in number"):
        patch_prediction_noise(predicted[:3], actual[:2])


def test_q0_returns_unit_centres(images, small_fits):
    den = small_fits[0]
    noisy = images[5] + 0.05 * np.random.default_rng(2).standard_normal((40, 40))
    out = extract_patches(den.transform(noisy.astype(np.float32)))[0][:, torch.from_numpy(CENTRE)]
    p = extract_patches(torch.from_numpy(noisy.astype(np.float32))[None])[0]
    for k, mx in enumerate(den.mixtures_):
        if mx is None or float(p[k].max()) < 0.2:
            continue
        centres = torch.from_numpy(mx.means_[:, CENTRE]).float()
        assert float((centres - out[k]).abs().amax(dim=1).min()) < 1e-5


def test_full_q_is_identity_on_non_blank_patches(images, small_fits):
    den = small_fits[64]
    x = images[7:9]
    out = den.transform(x)
    p = extract_patches(torch.from_numpy(x)).amax(dim=2) >= 0.2
    keep = compose_tiles(p[:, :, None].expand(2, 100, 16).float()).bool()
    torch.testing.assert_close(out[keep], torch.from_numpy(x)[keep], atol=1e-4, rtol=0)


def test_near_blank_patches_become_background(den5):
    x = np.full((1, 40, 40), 0.1, dtype=np.float32)
    out = den5.transform(x)[0]
    torch.testing.assert_close(out, compose_tiles(torch.from_numpy(den5.background_)[None])[0])
    assert float(out.abs().max()) < 0.05  # background of this world is white


def test_denoising_removes_noise(images, den5):
    rng = np.random.default_rng(3)
    clean = images[-20:]
    noisy = (clean + 0.1 * rng.standard_normal(clean.shape)).astype(np.float32)
    out = den5.transform(noisy).numpy()
    assert ((out - clean) ** 2).mean() < 0.5 * ((noisy - clean) ** 2).mean()


def test_save_load_round_trip_and_refusals(den5, images, tmp_path):
    path = den5.save(tmp_path / "den")
    back = PatchDenoiser.load(path)
    torch.testing.assert_close(
        back.transform(images[:4]), den5.transform(images[:4]), rtol=0, atol=0
    )
    man = json.loads((path / "manifest.json").read_text())
    man["hyperparameters"]["n_components"] = 3
    (path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ModelFileError, match="not of shape"):
        PatchDenoiser.load(path)
    path = den5.save(tmp_path / "den2")
    (path / "weights.safetensors").write_bytes(b"not a safetensors file")
    with pytest.raises(ModelFileError):
        PatchDenoiser.load(path)


def test_validation():
    with pytest.raises(
        ConfigError,
        match=r"The 'n_components' parameter of PatchDenoiser must "
        r"be an int in \[0, 64\]",
    ):
        PatchDenoiser(n_components=65).fit(np.zeros((2, 40, 40)))
    with pytest.raises(ConfigError, match=r"'prediction_noise' parameter"):
        PatchDenoiser(prediction_noise=-0.1).fit(np.zeros((2, 40, 40)))
    with pytest.raises(ConfigError, match=r"images must have shape \[B, 40, 40\]"):
        PatchDenoiser().fit(np.zeros((2, 30, 30)))
    assert set(PatchDenoiser._param_names()) == set(PatchDenoiser._parameter_constraints)

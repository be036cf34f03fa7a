"""fit_many: the tile mixtures fitted in batches equal each mixture fitted alone."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from _p1_synthetic import make_dataset
from anticipation.denoise import patches
from anticipation.denoise.mppca import MixturePPCA
from anticipation.denoise.mppca_batched import _batches, _grouped_scatter, fit_many
from anticipation.denoise.neural_gas import neural_gas_many
from anticipation.errors import ConfigError


def _problems(rng, sizes, d=6):
    """Mixture data of very unequal sizes, with centres from Neural Gas."""
    data = []
    for n in sizes:
        k = rng.integers(1, 4)
        centres = rng.uniform(-2, 2, (k, d))
        data.append(centres[rng.integers(0, k, n)] + 0.3 * rng.standard_normal((n, d)))
    m = [max(1, n // 25) for n in sizes]
    inits = neural_gas_many(data, m, rng, t_max_per_unit=50, progress=False)
    return data, m, inits


def _assert_same(alone, together):
    for a, b in zip(alone, together, strict=True):
        np.testing.assert_allclose(b.means_, a.means_, atol=1e-9)
        np.testing.assert_allclose(b.weights_, a.weights_, atol=1e-9)
        np.testing.assert_allclose(b.explained_variance_, a.explained_variance_, atol=1e-9)
        np.testing.assert_allclose(b.noise_variance_, a.noise_variance_, atol=1e-9)
        # eigenvector signs are LAPACK's choice: compare the projectors U Uᵀ
        np.testing.assert_allclose(
            np.einsum("mdq,meq->mde", b.components_, b.components_),
            np.einsum("mdq,meq->mde", a.components_, a.components_),
            atol=1e-7,
        )
        np.testing.assert_allclose(b.log_likelihood_, a.log_likelihood_, rtol=1e-9)
        assert b.n_splits_ == a.n_splits_ and b.n_iter_ == a.n_iter_


@settings(max_examples=6, deadline=None)
@given(
    q=st.integers(0, 6),
    seed=st.integers(0, 10_000),
    sizes=st.lists(st.integers(30, 300), min_size=1, max_size=7),
    max_elements=st.sampled_from([1, 2_000, 1 << 24]),
)
def test_fit_many_equals_each_mixture_fitted_alone(q, seed, sizes, max_elements):
    rng = np.random.default_rng(seed)
    data, m, inits = _problems(rng, sizes)

    def make():
        return [MixturePPCA(n_units=mk, n_components=q, n_iter=8, progress=False) for mk in m]

    alone = [mix.fit(x, means_init=c) for mix, x, c in zip(make(), data, inits, strict=True)]
    together = fit_many(make(), data, inits, max_elements=max_elements)
    _assert_same(alone, together)


def test_batches_cover_every_mixture_once_within_the_bounds():
    n = [1500, 1400, 90, 80, 12, 1500]
    m = [16, 15, 1, 1, 1, 16]
    groups = _batches(n, m, 5, max_elements=1 << 24)
    assert sorted(k for g in groups for k in g) == list(range(len(n)))
    for g in groups:
        padded = len(g) * max(n[k] for k in g) * max(m[k] for k in g)
        assert padded <= 1.25 * sum(n[k] * m[k] for k in g)
    assert all(len(g) == 1 for g in _batches(n, m, 5, max_elements=1))


def test_grouped_scatter_is_the_sum_of_outer_products(rng):
    key = torch.from_numpy(np.sort(rng.integers(0, 7, 200)))
    z = torch.from_numpy(rng.standard_normal((200, 4)))
    out = _grouped_scatter(z, key, 9)
    for k in range(9):
        rows = z[key == k]
        torch.testing.assert_close(out[k], rows.T @ rows)


def test_fit_many_refuses_mismatched_inputs(rng):
    data, m, inits = _problems(rng, [60, 80])
    mixes = [MixturePPCA(n_units=mk, n_components=2) for mk in m]
    with pytest.raises(ConfigError, match="one of each per mixture"):
        fit_many(mixes, data[:1], inits)
    with pytest.raises(ConfigError, match=r"means_init\[1\]"):
        fit_many(mixes, data, [inits[0], inits[1][:, :3]])
    with pytest.raises(ConfigError, match="n_units=500 exceeds"):
        fit_many([MixturePPCA(n_units=500)], data[:1], [np.zeros((500, 6))])


def test_fit_many_falls_back_to_one_by_one_for_unlike_mixtures(rng):
    data, m, inits = _problems(rng, [60, 80])
    mixes = [MixturePPCA(n_units=m[0], n_components=1), MixturePPCA(n_units=m[1], n_iter=4)]
    seen = []
    fit_many(mixes, data, inits, on_batch=seen.append)
    assert seen == [1, 1] and mixes[1].n_iter_ == 4


def test_patch_denoiser_fitted_in_batches_denoises_the_same(monkeypatch):
    images = make_dataset(np.random.default_rng(3), n_sequences=12, steps=4).frames

    def fit():
        den = _small_denoiser()
        return den.fit(images).transform(images[:5])

    one_by_one = fit()
    monkeypatch.setattr(patches, "_batched_em", lambda device: True)
    torch.testing.assert_close(fit(), one_by_one, atol=1e-5, rtol=0)


def _small_denoiser():
    return patches.PatchDenoiser(
        n_components=3, units_per_patch=40, t_max_per_unit=50, n_iter=5, progress=False
    )

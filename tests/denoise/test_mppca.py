import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal
from sklearn.decomposition import PCA

from anticipation.denoise.mppca import MixturePPCA
from anticipation.errors import ConfigError


def _subspace_gaussians(rng, k=3, n=400, d=10, q=2, noise=0.01):
    xs, bases, centres = [], [], []
    for _ in range(k):
        c = rng.uniform(-3, 3, d)
        u, _ = np.linalg.qr(rng.standard_normal((d, q)))
        z = rng.standard_normal((n, q)) * np.array([1.0, 0.6])[:q]
        xs.append(c + z @ u.T + math.sqrt(noise) * rng.standard_normal((n, d)))
        bases.append(u)
        centres.append(c)
    return np.concatenate(xs), bases, np.array(centres)


@settings(max_examples=8, deadline=None)
@given(q=st.integers(0, 6), seed=st.integers(0, 10_000))
def test_one_unit_equals_sklearn_probabilistic_pca(q, seed):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((200, 6)) @ rng.standard_normal((6, 6))
    ours = MixturePPCA(n_units=1, n_components=q, n_iter=3, progress=False).fit(x)
    if q == 6:
        ref_cov = np.cov(x.T, bias=True)
        np.testing.assert_allclose(ours.unit_covariances()[0], ref_cov, rtol=1e-8, atol=1e-10)
        return
    ref = PCA(n_components=q).fit(x)
    scale = (x.shape[0] - 1) / x.shape[0]  # sklearn normalises by N - 1, PPCA's ML by N
    np.testing.assert_allclose(ours.means_[0], ref.mean_, atol=1e-10)
    np.testing.assert_allclose(ours.noise_variance_[0], ref.noise_variance_ * scale, rtol=1e-8)
    np.testing.assert_allclose(
        ours.explained_variance_[0], ref.explained_variance_ * scale, rtol=1e-8
    )
    np.testing.assert_allclose(
        ours.unit_covariances()[0], ref.get_covariance() * scale, rtol=1e-7, atol=1e-10
    )
    # same subspace (eigenvector signs are arbitrary)
    np.testing.assert_allclose(
        np.abs(ours.components_[0].T @ ref.components_.T), np.eye(q), atol=1e-6
    )


def test_mixture_recovers_known_subspaces(rng):
    x, bases, centres = _subspace_gaussians(rng)
    mix = MixturePPCA(n_units=3, n_components=2, t_max_per_unit=300, seed=2, progress=False)
    mix.fit(x)
    match = np.linalg.norm(mix.means_[:, None] - centres[None], axis=2).argmin(axis=1)
    assert sorted(match) == [0, 1, 2]
    for i, j in enumerate(match):
        # cosines of the principal angles between fitted and true subspaces
        s = np.linalg.svd(mix.components_[i].T @ bases[j], compute_uv=False)
        assert s.min() > 0.99
        assert mix.noise_variance_[i] == pytest.approx(0.01, rel=0.2)
    np.testing.assert_allclose(mix.weights_, 1 / 3, atol=0.01)


def test_mahalanobis_and_likelihood_match_scipy(rng):
    x, _, _ = _subspace_gaussians(rng, k=2, d=6)
    mix = MixturePPCA(n_units=2, n_components=2, seed=0, t_max_per_unit=100).fit(x)
    covs = mix.unit_covariances()
    p = mix.mahalanobis(x[:20])
    for i in range(2):
        logpdf = multivariate_normal(mix.means_[i], covs[i]).logpdf(x[:20])
        np.testing.assert_allclose(-2 * logpdf - 6 * math.log(2 * math.pi), p[:, i], rtol=1e-8)
    dens = sum(
        mix.weights_[i] * multivariate_normal(mix.means_[i], covs[i]).pdf(x[:20]) for i in range(2)
    )
    np.testing.assert_allclose(mix.score_samples(x[:20]), np.log(dens), rtol=1e-8)


@pytest.mark.parametrize("s2", [1e-3, 0.05])
def test_mahalanobis_with_noise_is_the_likelihood_of_a_noisy_sample(rng, s2):
    x, _, _ = _subspace_gaussians(rng, k=2, d=6)
    mix = MixturePPCA(n_units=2, n_components=2, seed=0, t_max_per_unit=100).fit(x)
    covs = mix.unit_covariances() + s2 * np.eye(6)[None]
    p = mix.mahalanobis(x[:20], noise=s2)
    for i in range(2):
        logpdf = multivariate_normal(mix.means_[i], covs[i]).logpdf(x[:20])
        np.testing.assert_allclose(-2 * logpdf - 6 * math.log(2 * math.pi), p[:, i], rtol=1e-8)
    with pytest.raises(ConfigError, match="noise"):
        mix.mahalanobis(x[:2], noise=-1.0)


def test_noise_aware_choice_finds_the_generating_unit_more_often(rng):
    """A tight unit observed through noise: line 6 as in P1 gives its samples to a broad unit.

    Unit A lies on a line (residual variance 1e-4), unit B is broad (0.02 per dimension) and
    overlaps it; noisy samples of A (s² = 0.01) are far outside A's residual variance.
    """
    d, n = 16, 4000
    a_dir = np.eye(d)[0]
    a = 0.01 * rng.standard_normal((n, d)) + rng.standard_normal((n, 1)) * 0.5 * a_dir
    b = 0.15 * rng.standard_normal((n, d)) + 0.05
    mix = MixturePPCA(n_units=2, n_components=1, seed=0, t_max_per_unit=100)
    mix.fit(np.concatenate([a, b]), means_init=np.stack([a.mean(0), b.mean(0)]))
    tight = int(np.argmin(mix.noise_variance_))
    s2 = 0.01
    clean = 0.5 * rng.standard_normal((500, 1)) * a_dir + mix.means_[tight]
    noisy = clean + math.sqrt(s2) * rng.standard_normal(clean.shape)
    literal = (mix.mahalanobis(noisy).argmin(axis=1) == tight).mean()
    aware = (mix.mahalanobis(noisy, noise=s2).argmin(axis=1) == tight).mean()
    assert literal < 0.5 < 0.9 < aware


def test_log_domain_responsibilities_survive_far_points(rng):
    x, _, _ = _subspace_gaussians(rng, k=2, d=6)
    mix = MixturePPCA(n_units=2, n_components=1, seed=0, t_max_per_unit=100).fit(x)
    far = np.full((3, 6), 1e3)
    r = mix.predict_proba(far)
    assert np.isfinite(r).all()
    np.testing.assert_allclose(r.sum(axis=1), 1.0)


def test_remove_and_split_keeps_m_constant(rng):
    x, _, centres = _subspace_gaussians(rng, k=2, n=300, d=5)
    init = np.concatenate([centres, [[50.0] * 5]])  # a third unit far from all data
    mix = MixturePPCA(n_units=3, n_components=2, n_iter=5, seed=0).fit(x, means_init=init)
    assert mix.n_splits_ >= 1
    assert mix.means_.shape == (3, 5) and mix.weights_.shape == (3,)
    assert mix.weights_.min() >= (2 + 2) / x.shape[0]
    assert mix.weights_.sum() == pytest.approx(1.0)
    off = MixturePPCA(n_units=3, n_components=2, n_iter=5, split=False, seed=0)
    off.fit(x, means_init=init)
    assert off.n_splits_ == 0 and off.weights_.min() < 1e-6


def test_same_seed_same_fit(rng):
    x, _, _ = _subspace_gaussians(rng, k=2, d=4)
    a = MixturePPCA(n_units=2, n_components=1, seed=5, t_max_per_unit=50).fit(x)
    b = MixturePPCA(n_units=2, n_components=1, seed=5, t_max_per_unit=50).fit(x)
    np.testing.assert_array_equal(a.means_, b.means_)
    np.testing.assert_array_equal(a.components_, b.components_)


def test_validation_messages():
    with pytest.raises(
        ConfigError,
        match=r"'n_components' parameter of MixturePPCA must be an "
        r"int in \[0, 4\]",
    ):
        MixturePPCA(n_components=5).fit(np.zeros((10, 4)))
    with pytest.raises(ConfigError, match="The 'init' parameter of MixturePPCA must be one of"):
        MixturePPCA(init="kmeans").fit(np.zeros((10, 4)))
    with pytest.raises(ConfigError, match="n_units=20 exceeds the 10 data points"):
        MixturePPCA(n_units=20, n_components=1).fit(np.zeros((10, 4)))
    assert set(MixturePPCA._param_names()) == set(MixturePPCA._parameter_constraints)

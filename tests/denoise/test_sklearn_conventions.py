"""The estimators follow scikit-learn's protocol (issue 18, "scikit-learn conventions").

``get_params(deep=True)``, ``set_params`` and ``score`` (the mixture's mean log-likelihood), so
that ``sklearn.base.clone`` and model selection (``GridSearchCV``) take them as they are.
"""

from __future__ import annotations

import numpy as np
import pytest

from anticipation.denoise.mppca import MixturePPCA
from anticipation.denoise.neural_gas import NeuralGas
from anticipation.denoise.patches import PatchDenoiser
from anticipation.errors import ConfigError

sklearn = pytest.importorskip("sklearn")
from sklearn.base import clone  # noqa: E402
from sklearn.mixture import GaussianMixture  # noqa: E402
from sklearn.model_selection import GridSearchCV  # noqa: E402


def _blobs(rng, n=60):
    """Two elongated 3-D clusters."""
    a = rng.normal(size=(n // 2, 3)) * [1.0, 0.3, 0.1] + [4.0, 0.0, 0.0]
    b = rng.normal(size=(n - n // 2, 3)) * [0.2, 1.0, 0.1] - [4.0, 0.0, 0.0]
    return rng.permutation(np.concatenate([a, b]))


@pytest.mark.parametrize("cls", [MixturePPCA, NeuralGas, PatchDenoiser])
def test_get_params_set_params_and_clone(cls):
    est = cls(seed=3)
    params = est.get_params(deep=True)
    assert params == est.get_params(deep=False) == est.get_params()
    assert est.set_params(seed=5) is est and est.get_params()["seed"] == 5
    twin = clone(est)
    assert type(twin) is cls and twin is not est
    assert twin.get_params() == est.get_params()
    with pytest.raises(ConfigError, match=r"Invalid parameter 'n_unit' for estimator"):
        est.set_params(n_unit=2)
    assert isinstance(ConfigError("x"), ValueError)  # what scikit-learn raises there


def test_clone_of_a_fitted_mixture_is_unfitted_and_refits_the_same(rng):
    x = _blobs(rng)
    est = MixturePPCA(n_units=2, n_components=1, n_iter=5, init="random", seed=0).fit(x)
    twin = clone(est)
    assert not hasattr(twin, "means_")
    np.testing.assert_allclose(twin.fit(x).means_, est.means_)


def test_nested_parameters_reach_the_inner_estimator():
    class Holder(NeuralGas):
        _parameter_constraints = {**NeuralGas._parameter_constraints, "inner": [object]}

        def __init__(self, *, inner=None, n_units=10, seed=0):
            super().__init__(n_units=n_units, seed=seed)
            self.inner = inner

    holder = Holder(inner=MixturePPCA(n_units=2))
    assert holder.get_params(deep=True)["inner__n_units"] == 2
    assert "inner__n_units" not in holder.get_params(deep=False)
    holder.set_params(inner__n_units=4, n_units=3)
    assert holder.inner.n_units == 4 and holder.n_units == 3


def test_score_is_the_mean_log_likelihood(rng):
    x = _blobs(rng)
    # q = d: every unit a full-covariance Gaussian, the model of scikit-learn's GaussianMixture
    est = MixturePPCA(n_units=1, n_components=3, n_iter=3, init="random", split=False).fit(x)
    assert est.score(x) == pytest.approx(est.score_samples(x).mean())
    ref = GaussianMixture(1, covariance_type="full", reg_covar=1e-12).fit(x)
    assert est.score(x) == pytest.approx(ref.score(x), rel=1e-6)
    ng = NeuralGas(n_units=2, t_max_per_unit=50.0).fit(x)
    d2 = ((x[:, None] - ng.cluster_centers_[None]) ** 2).sum(-1).min(1)
    assert ng.score(x) == pytest.approx(-d2.mean())


def test_grid_search_over_the_mixture(rng):
    x = _blobs(rng)
    base = MixturePPCA(n_iter=5, init="random", split=False, seed=0)
    search = GridSearchCV(base, {"n_units": [1, 2], "n_components": [0, 1]}, cv=2)
    search.fit(x)
    assert set(search.best_params_) == {"n_units", "n_components"}
    assert len(search.cv_results_["mean_test_score"]) == 4
    assert np.isfinite(search.cv_results_["mean_test_score"]).all()
    # two separated clusters: two units explain held-out data better than one
    assert search.best_params_["n_units"] == 2
    assert search.best_estimator_.means_.shape == (2, 3)
    assert base.get_params()["n_units"] == 1  # the search cloned, never touched the base

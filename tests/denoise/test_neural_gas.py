import numpy as np
import pytest

from anticipation.denoise.neural_gas import NeuralGas, neural_gas_many
from anticipation.errors import ConfigError


def _clusters(rng, k=4, n=60, d=3):
    centres = rng.uniform(-5, 5, (k, d))
    x = np.concatenate([c + 0.1 * rng.standard_normal((n, d)) for c in centres])
    return x, centres


def test_neural_gas_covers_every_cluster(rng):
    x, centres = _clusters(rng)
    ng = NeuralGas(n_units=8, t_max_per_unit=500, seed=1, progress=False).fit(x)
    dist = np.linalg.norm(ng.cluster_centers_[:, None] - centres[None], axis=2)
    assert dist.min(axis=0).max() < 0.3  # every cluster has a centre on it
    qerr = np.linalg.norm(x[:, None] - ng.cluster_centers_[None], axis=2).min(axis=1).mean()
    assert qerr < 0.3
    assert (ng.predict(centres) == dist.argmin(axis=0)).all()


def test_many_equals_single_problem(rng):
    x, _ = _clusters(rng)
    single = NeuralGas(n_units=5, t_max_per_unit=50, seed=4, progress=False).fit(x)
    (many,) = neural_gas_many([x], [5], np.random.default_rng(4), t_max_per_unit=50)
    np.testing.assert_array_equal(single.cluster_centers_, many)


def test_many_handles_different_sizes_and_empty_problems(rng):
    a, _ = _clusters(rng, k=2)
    b, _ = _clusters(rng, k=3, d=3)
    out = neural_gas_many(
        [a, np.zeros((0, 3)), b], [2, 0, 3], np.random.default_rng(0), t_max_per_unit=100
    )
    assert [o.shape for o in out] == [(2, 3), (0, 3), (3, 3)]
    assert np.isfinite(out[2]).all()


def test_same_seed_same_centres(rng):
    x, _ = _clusters(rng)
    a = NeuralGas(n_units=3, t_max_per_unit=30, seed=9).fit(x).cluster_centers_
    b = NeuralGas(n_units=3, t_max_per_unit=30, seed=9).fit(x).cluster_centers_
    np.testing.assert_array_equal(a, b)


def test_bad_inputs(rng):
    with pytest.raises(ConfigError, match="The 'eps_initial' parameter of NeuralGas"):
        NeuralGas(eps_initial=2.0).fit(np.zeros((20, 2)))
    with pytest.raises(ConfigError, match="N >= n_units=5"):
        NeuralGas(n_units=5).fit(np.zeros((3, 2)))
    assert set(NeuralGas._param_names()) == set(NeuralGas._parameter_constraints)

"""The transport model's ``gaussian`` kernel and its mass budget (models/transport.py)."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from _p1_synthetic import make_dataset
from anticipation.experiments.p1._chain_measures import MASS_BAND, mass_budgets
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.registry import load_forward_model
from anticipation.models.transport import TransportForwardModel, motor_features


@pytest.fixture(scope="module")
def data():
    return make_dataset(np.random.default_rng(4), n_sequences=10, steps=4)


def _structured(radius: int = 2) -> TransportForwardModel:
    m = TransportForwardModel(radius=radius, kernel="gaussian")
    active = np.ones((40, 40), bool)
    active[:3] = False
    m._set_structure(active)
    return m


@settings(max_examples=25, deadline=None)
@given(
    mu=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)),
    sigma=st.floats(0.4, 2.0),
    command=st.tuples(st.floats(-60, 60), st.floats(-60, 60)),
)
def test_gaussian_logits_are_a_gaussian_over_the_window(mu, sigma, command):
    """With only the constant feature, the window weights are exp(−|o − μ|²/2σ²) / Z."""
    m = _structured()
    p = m._pixels.numel()
    kern = torch.zeros(p, 4, 6, dtype=torch.float64)
    gamma = -1.0 / (2 * sigma**2)
    kern[:, 0, 0], kern[:, 1, 0], kern[:, 2, 0] = -2 * gamma * mu[0], -2 * gamma * mu[1], gamma
    kern[:, 3, 0] = -50.0  # no appearance
    logits = m._logits_of(kern)
    phi = motor_features(torch.tensor([command], dtype=torch.float64), m.speed_scale)[0]
    w = torch.softmax(logits @ phi, dim=1)[0, : m.n_window].numpy()
    r = m.radius
    dy, dx = np.divmod(np.arange(m.n_window), 2 * r + 1)
    d2 = (dy - r - mu[0]) ** 2 + (dx - r - mu[1]) ** 2
    ref = np.exp(-d2 / (2 * sigma**2))
    np.testing.assert_allclose(w, ref / ref.sum(), rtol=1e-9, atol=1e-12)


def test_mass_budget_counts_where_every_source_sends_its_weight():
    m = TransportForwardModel(radius=1)
    m._set_structure(np.ones((40, 40), bool))
    m.constant_ = np.zeros((40, 40), np.float32)
    m._constant_flat = torch.zeros(1600)
    g = torch.Generator().manual_seed(0)
    m.logits_ = torch.randn(1600, m.n_window + 1, 6, generator=g)
    m.appearance_, m.reaction_ = torch.rand(1600), torch.zeros(1600)
    cmd = np.array([30.0, -10.0], np.float32)
    budget = m.mass_budget(cmd)
    w = m.source_weights(cmd)
    ref = np.zeros((42, 42))
    for k in range(m.n_window):
        dy, dx = divmod(k, 3)
        ref[dy : dy + 40, dx : dx + 40] += w[:, :, k]
    np.testing.assert_allclose(budget, ref[1:41, 1:41], rtol=1e-5, atol=1e-6)
    # what stays inside the image is what the window weights hand out
    inside = w[1:-1, 1:-1, : m.n_window].sum()
    assert budget.sum() >= inside - 1e-3
    assert budget.sum() <= w[..., : m.n_window].sum() + 1e-3
    # a step that keeps every pixel in place passes each one on exactly once
    m.logits_ = torch.zeros_like(m.logits_)
    m.logits_[:, m.n_window // 2, 0] = 40.0
    np.testing.assert_allclose(m.mass_budget(cmd), 1.0, atol=1e-5)


def test_gaussian_kernel_with_penalties_trains_and_round_trips(data, tmp_path):
    kw = {"kernel": "gaussian", "mass_weight": 0.05, "epochs": 6, "progress": False, "seed": 2}
    a = TransportForwardModel(**kw).fit(data)
    assert a.history_.train_loss[-1] < a.history_.train_loss[0]
    back = load_forward_model(a.save(tmp_path / "fwd"))
    assert back.get_params() == a.get_params()
    x, c = data.frames[:3], data.commands[:3]
    torch.testing.assert_close(back.predict(x, c), a.predict(x, c), rtol=0, atol=1e-6)


def test_chains_diagnostic_reads_the_budget_of_transport_models_only(data):
    m = TransportForwardModel(epochs=2, progress=False, seed=1).fit(data)
    out = mass_budgets(m)
    assert len(out["rows"]) == 38 and out["map"].shape == (40, 40)
    lo, hi = MASS_BAND
    b = m.mass_budget(np.array([20.0, -20.0], np.float32))
    b = b[np.isfinite(b)]
    row = next(r for r in out["rows"] if r["command"] == [20.0, -20.0])
    assert row["outside_band"] == pytest.approx(np.mean((b < lo) | (b > hi)), abs=1e-4)
    assert 0.0 <= out["outside_spin"] <= 1.0
    assert mass_budgets(PixelForwardModel()) is None


def test_unknown_kernel_refused(data):
    with pytest.raises(Exception, match="kernel"):
        TransportForwardModel(kernel="box", epochs=1, progress=False).fit(data)


def test_training_runs_with_other_seeds_differ_and_zero_noise_does_not(data):
    """Independent training runs differ by their seed (P1's runs differ by their start)."""
    kw = {"epochs": 3, "progress": False}
    a = TransportForwardModel(seed=1, **kw).fit(data)
    b = TransportForwardModel(seed=2, **kw).fit(data)
    assert not torch.equal(a.logits_, b.logits_)
    c = TransportForwardModel(seed=1, init_noise=0.0, **kw).fit(data)
    d = TransportForwardModel(seed=2, init_noise=0.0, **kw).fit(data)
    assert torch.equal(c.logits_, d.logits_)

import json

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import ConfigError, DatasetError, ModelFileError, NotFittedError
from anticipation.models.sector_mlp import SectorForwardModel


def _patterns(rng, n=300):
    sensors = rng.uniform(40.0, 80.0, (n, 10))
    commands = rng.choice(np.arange(-60.0, 61.0, 20.0), (n, 2))
    turn = (commands[:, :1] - commands[:, 1:]) / 20.0
    fwd = (commands[:, :1] + commands[:, 1:]) / 40.0
    targets = sensors + turn * np.cos(np.arange(10)) - fwd * np.sin(np.arange(10))
    return sensors, commands, targets


@pytest.fixture
def fitted(rng):
    return SectorForwardModel(epochs=60, seed=3).fit(_patterns(rng, 150))


def test_architecture_has_355_parameters(fitted):
    counted = sum(t.numel() for t in (fitted.w1_, fitted.b1_, fitted.w2_, fitted.b2_))
    assert fitted.n_parameters == counted == 355
    assert fitted.w1_.shape == (15, 12) and fitted.w2_.shape == (10, 15)


def test_initial_weights_uniform_in_half_range(rng):
    model = SectorForwardModel(epochs=1, step_init=1e-6, step_min=1e-6).fit(_patterns(rng, 20))
    w = torch.cat([t.ravel() for t in (model.w1_, model.b1_, model.w2_, model.b2_)])
    assert w.abs().max() <= 0.5 + 1e-5 and w.abs().max() > 0.4


def test_gradients_match_finite_differences(fitted, rng):
    sensors, commands, _ = _patterns(rng, 5)
    s = torch.tensor(sensors, requires_grad=True)
    c = torch.tensor(commands, requires_grad=True)
    params = [p.clone().requires_grad_() for p in (fitted.w1_, fitted.b1_, fitted.w2_, fitted.b2_)]

    def net(s, c, w1, b1, w2, b2):
        fitted.w1_, fitted.b1_, fitted.w2_, fitted.b2_ = w1, b1, w2, b2
        return fitted.forward(s, c)

    assert torch.autograd.gradcheck(net, (s, c, *params), eps=1e-6, atol=1e-5, rtol=1e-4)


def test_training_reduces_loss_and_fits(rng):
    data = _patterns(rng, 300)
    model = SectorForwardModel(epochs=300, seed=0).fit(data)
    assert model.loss_curve_[-1] < 0.05 * model.loss_curve_[0]
    held = _patterns(np.random.default_rng(7), 100)
    err = np.mean((model.predict(held[0], held[1]) - held[2]) ** 2)
    base = np.mean((held[0] - held[2]) ** 2)
    assert err < 0.3 * base  # an untrained network is far above base


@settings(max_examples=25, deadline=None)
@given(
    st.integers(min_value=3, max_value=40),
    st.floats(min_value=-100, max_value=100),
    st.floats(min_value=0.1, max_value=50),
)
def test_normalisation_round_trip(n, shift, scale):
    rng = np.random.default_rng(n)
    sensors = shift + scale * rng.standard_normal((n, 10))
    commands = rng.choice([-40.0, 0.0, 20.0], (n, 2))
    model = SectorForwardModel(epochs=1).fit((sensors, commands, sensors))
    z = model.normalise_inputs(sensors, commands)
    s2, c2 = model.denormalise_inputs(z)
    np.testing.assert_allclose(s2, sensors, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(c2, commands, atol=1e-9)
    np.testing.assert_allclose(z[:, :10].mean(0), 0.0, atol=1e-9)
    np.testing.assert_allclose(z[:, :10].std(0), 1.0, atol=1e-9)


@pytest.mark.parametrize("variant", ["rprop+", "irprop-"])
def test_both_rprop_variants_learn(variant, rng):
    model = SectorForwardModel(epochs=60, rprop_variant=variant).fit(_patterns(rng, 100))
    assert model.loss_curve_[-1] < 0.5 * model.loss_curve_[0]


def test_same_seed_same_model_and_numpy_equals_torch(rng):
    data = _patterns(rng, 100)
    a = SectorForwardModel(epochs=30, seed=5).fit(data)
    b = SectorForwardModel(epochs=30, seed=5).fit(data)
    c = SectorForwardModel(epochs=30, seed=6).fit(data)
    np.testing.assert_array_equal(a.w1_.numpy(), b.w1_.numpy())
    assert not np.allclose(a.w1_.numpy(), c.w1_.numpy())
    out_np = a.predict(data[0][:7], data[1][:7])
    out_t = a.predict(torch.tensor(data[0][:7]), torch.tensor(data[1][:7]))
    assert isinstance(out_t, torch.Tensor) and isinstance(out_np, np.ndarray)
    np.testing.assert_allclose(out_np, out_t.numpy(), rtol=1e-12)
    assert a.predict(data[0][0], data[1][0]).shape == (10,)


def test_save_load_round_trip(fitted, tmp_path, rng):
    path = fitted.save(tmp_path / "sector")
    loaded = SectorForwardModel.load(path)
    s, c, _ = _patterns(rng, 9)
    np.testing.assert_array_equal(loaded.predict(s, c), fitted.predict(s, c))
    assert loaded.get_params() == fitted.get_params()
    np.testing.assert_array_equal(loaded.sensor_min_, fitted.sensor_min_)
    manifest = json.loads((path / "manifest.json").read_text())
    assert manifest["kind"] == "sector_mlp" and manifest["extra"]["n_parameters"] == 355


def test_load_refuses_other_kind(fitted, tmp_path):
    path = fitted.save(tmp_path / "m")
    manifest = json.loads((path / "manifest.json").read_text())
    manifest["kind"] = "pixel_mlp"
    (path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ModelFileError, match="field 'kind' is 'pixel_mlp', expected 'sector_mlp'"):
        SectorForwardModel.load(path)


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"n_hidden": 0}, "The 'n_hidden' parameter of SectorForwardModel must be an int in \\[1"),
        ({"epochs": 2.5}, "The 'epochs' parameter"),
        ({"init_range": -1.0}, "The 'init_range' parameter"),
        ({"eta_minus": 1.5}, "The 'eta_minus' parameter"),
        ({"eta_plus": 0.9}, "The 'eta_plus' parameter"),
        ({"seed": "x"}, "The 'seed' parameter"),
        ({"step_init": 100.0}, "step_min <= step_init <= step_max"),
        ({"rprop_variant": "adam"}, "The 'rprop_variant' parameter"),
    ],
)
def test_bad_parameters(params, message, rng):
    with pytest.raises(ConfigError, match=message):
        SectorForwardModel(**params).fit(_patterns(rng, 10))


def test_bad_data_and_unfitted(rng):
    s, c, t = _patterns(rng, 10)
    with pytest.raises(DatasetError, match="field 'commands' has shape \\(10, 3\\)"):
        SectorForwardModel(epochs=1).fit((s, np.zeros((10, 3)), t))
    with pytest.raises(DatasetError, match="NaN"):
        SectorForwardModel(epochs=1).fit((s * np.nan, c, t))
    with pytest.raises(NotFittedError):
        SectorForwardModel().predict(s, c)
    model = SectorForwardModel(epochs=1).fit((s, c, t))
    with pytest.raises(ConfigError, match="sensors must have shape \\(B, 10\\)"):
        model.predict(s[:, :9], c)


def test_fit_accepts_a_dataset_like_object(rng):
    s, c, t = _patterns(rng, 20)

    class Data:
        frames = np.concatenate([s, t])
        src = np.arange(20)
        dst = np.arange(20, 40)
        commands = c

    a = SectorForwardModel(epochs=5).fit(Data())
    b = SectorForwardModel(epochs=5).fit((s, c, t))
    np.testing.assert_allclose(a.w1_.numpy(), b.w1_.numpy())


def test_extreme_inputs_give_finite_outputs_without_warnings(fitted):
    out = fitted.predict(np.full((2, 10), 1e6), np.array([[-1e9, 1e9], [0.0, 0.0]]))
    assert np.all(np.isfinite(out))

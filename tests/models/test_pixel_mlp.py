import json

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from _p1_synthetic import make_dataset, visible_mask
from anticipation.errors import ConfigError, DatasetError, ModelFileError, NotFittedError
from anticipation.models.pixel_mlp import ROW_BATCH, PixelForwardModel, neighbourhood_index


@pytest.fixture(scope="module")
def data():
    return make_dataset(np.random.default_rng(7), n_sequences=12, steps=4)


@pytest.fixture(scope="module")
def model(data):
    return PixelForwardModel(epochs=3, progress=False, seed=3).fit(data)


def test_neighbourhood_index_matches_padding():
    idx = neighbourhood_index(5)
    assert idx.shape == (1600, 123)
    img = np.arange(1600, dtype=np.float64).reshape(40, 40) + 1
    col = np.concatenate([img.ravel(), [0.0, -1.0, -2.0]])
    padded = np.pad(img, 5)
    for p in (0, 39, 41, 820, 1599):
        i, j = divmod(p, 40)
        np.testing.assert_array_equal(col[idx[p, :121]], padded[i : i + 11, j : j + 11].ravel())
        np.testing.assert_array_equal(col[idx[p, 121:]], [-1.0, -2.0])


@pytest.mark.parametrize("n", [1, 3, ROW_BATCH, ROW_BATCH + 4])  # row and column layouts
def test_vectorised_layer_equals_1600_separate_mlps(model, data, n):
    x = data.frames[data.src[:n]]
    c = data.commands[:n]
    fast = model.predict(x, c)
    for b in range(0, n, 3):
        slow = model.predict_loop(x[b], c[b])
        torch.testing.assert_close(fast[b], slow, rtol=0, atol=2e-6)


def test_a_batch_predicts_what_its_images_predict_one_by_one(model, data):
    n = ROW_BATCH + 4  # the column layout beside the single-image row layout
    x, c = data.frames[data.src[:n]], data.commands[:n]
    batch = model.predict(x, c)
    for k in (2, ROW_BATCH):  # and row-layout batches
        torch.testing.assert_close(model.predict(x[:k], c[:k]), batch[:k], rtol=0, atol=1e-6)
    for b in range(n):
        one = model.predict(x[b], c[b : b + 1])[0]
        torch.testing.assert_close(one, batch[b], rtol=0, atol=1e-6)


def test_chunk_size_does_not_change_predictions(model, data):
    n = ROW_BATCH + 4  # chunks are the column layout's (larger batches)
    x, c = data.frames[data.src[:n]], data.commands[:n]
    ref = model.predict(x, c)
    model.chunk_pixels = 7
    try:
        torch.testing.assert_close(model.predict(x, c), ref, rtol=0, atol=1e-6)
    finally:
        model.chunk_pixels = 32


@settings(max_examples=10, deadline=None)
@given(
    b=st.integers(1, 6),
    vl=st.floats(-60, 60),
    vr=st.floats(-60, 60),
    seed=st.integers(0, 1000),
)
def test_expand_equals_batched_predict(model, b, vl, vr, seed):
    rng = np.random.default_rng(seed)
    img = rng.random((40, 40)).astype(np.float32)
    cmds = np.array([[vl, vr]] * b, dtype=np.float32) + rng.normal(0, 5, (b, 2)).astype(np.float32)
    ref = model.predict(np.repeat(img[None], b, 0), cmds)
    got = model.predict_expand(img, cmds)
    assert got.shape == (b, 40, 40)
    torch.testing.assert_close(got, ref, rtol=0, atol=1e-5)


def test_initial_weights_uniform_in_range(data):
    m = PixelForwardModel(epochs=0, progress=False, seed=1).fit(data)
    w = torch.cat([p.reshape(-1) for p in m._params()])
    assert float(w.abs().max()) <= 0.1
    assert float(w.min()) < -0.099 and float(w.max()) > 0.099
    assert abs(float(w.mean())) < 0.002


def test_never_seeing_pixels_are_skipped_and_constant(model, data):
    vis = visible_mask()
    targets = data.frames[data.dst]
    np.testing.assert_array_equal(~model.active_, targets.std(axis=0) < model.skip_tol)
    assert not np.any(model.active_ & ~vis)  # what the mirror never shows has no MLP
    np.testing.assert_allclose(model.constant_, targets.mean(axis=0), atol=1e-6)
    out = model.predict(data.frames[:2], data.commands[:2]).numpy()
    skipped = int((~model.active_).sum())
    np.testing.assert_array_equal(
        out[:, ~model.active_], np.broadcast_to(model.constant_[~model.active_], (2, skipped))
    )


def test_same_seed_same_model(data):
    a = PixelForwardModel(epochs=2, radius=2, progress=False, seed=5).fit(data)
    b = PixelForwardModel(epochs=2, radius=2, progress=False, seed=5).fit(data)
    for pa, pb in zip(a._params(), b._params(), strict=True):
        assert torch.equal(pa, pb)


def test_gradients_match_finite_differences(data):
    m = PixelForwardModel(
        epochs=0, radius=1, n_hidden=3, init_range=0.5, progress=False, seed=2, chunk_pixels=50
    )
    m.fit(data)
    for name in ("weights_in_", "bias_in_", "weights_out_", "bias_out_"):
        setattr(m, name, getattr(m, name).double())
    tiles = [
        (a.double(), t.double())
        for a, t in m._make_tiles(data.frames, data.src, data.dst, data.commands)
    ]
    _, grads = m.loss_and_grad(tiles)
    rng = np.random.default_rng(0)
    for param, grad in zip(m._params(), grads, strict=True):
        flat, gflat = param.view(-1), grad.view(-1)
        for i in rng.choice(flat.numel(), 3, replace=False):
            old = float(flat[i])
            flat[i] = old + 1e-6
            lp, _ = m.loss_and_grad(tiles, grad=False)
            flat[i] = old - 1e-6
            lm, _ = m.loss_and_grad(tiles, grad=False)
            flat[i] = old
            fd = (lp - lm) / 2e-6
            assert fd == pytest.approx(float(gflat[i]), rel=1e-4, abs=1e-6)


def test_training_reduces_loss(data):
    m = PixelForwardModel(epochs=15, radius=2, n_hidden=4, progress=False, seed=0).fit(data)
    loss = m.history_.train_loss
    assert len(loss) == 15
    assert loss[-1] < 0.5 * loss[0]


def test_save_load_round_trip(model, data, tmp_path):
    model.save(tmp_path / "fwd")
    back = PixelForwardModel.load(tmp_path / "fwd")
    x, c = data.frames[:4], data.commands[:4]
    assert torch.equal(back.predict(x, c), model.predict(x, c))
    assert back.get_params() == model.get_params()
    assert back.history_.train_loss == model.history_.train_loss


def test_corrupted_and_mismatched_files_refused(model, tmp_path):
    path = model.save(tmp_path / "fwd")
    weights = path / "weights.safetensors"
    raw = bytearray(weights.read_bytes())
    raw[-5] ^= 0xFF
    weights.write_bytes(bytes(raw))
    with pytest.raises(ModelFileError, match="checksum"):
        PixelForwardModel.load(path)
    path = model.save(tmp_path / "fwd2")
    man = json.loads((path / "manifest.json").read_text())
    man["kind"] = "patch_denoiser"
    (path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ModelFileError, match="'kind'"):
        PixelForwardModel.load(path)
    path = model.save(tmp_path / "fwd3")
    man = json.loads((path / "manifest.json").read_text())
    man["hyperparameters"]["n_hidden"] = 7
    (path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ModelFileError, match="weights_in"):
        PixelForwardModel.load(path)


def test_not_fitted_and_bad_inputs(model):
    with pytest.raises(NotFittedError):
        PixelForwardModel().predict(np.zeros((1, 40, 40)), np.zeros((1, 2)))
    with pytest.raises(ConfigError, match=r"images must have shape \[B, 40, 40\]"):
        model.predict(np.zeros((1, 30, 30)), np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="2 images but 1 commands"):
        model.predict(np.zeros((2, 40, 40)), np.zeros((1, 2)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"epochs": -1}, "The 'epochs' parameter of PixelForwardModel must be an int in"),
        ({"variant": "adam"}, "The 'variant' parameter of PixelForwardModel must be one of"),
        ({"held_out": 1.0}, "The 'held_out' parameter"),
        ({"eta_minus": 1.5}, "The 'eta_minus' parameter"),
    ],
)
def test_parameter_validation(data, kwargs, message):
    with pytest.raises(ConfigError, match=message):
        PixelForwardModel(progress=False, **kwargs).fit(data)


def test_every_parameter_has_a_constraint():
    names = PixelForwardModel._param_names()
    assert set(names) == set(PixelForwardModel._parameter_constraints)


def test_bad_dataset_refused(data):
    class Bad:
        frames = data.frames
        src = data.src
        dst = data.dst + 10_000
        commands = data.commands

    with pytest.raises(DatasetError, match="field 'dst'"):
        PixelForwardModel(epochs=0, progress=False).fit(Bad())


def test_a_model_without_active_pixels_predicts_its_constants_for_any_batch(data):
    # every target pixel "never varies" under a tolerance above any std: no MLP at all
    m = PixelForwardModel(epochs=0, skip_tol=2.0, progress=False, seed=1).fit(data)
    assert not m.active_.any()
    for b in (1, 3):
        out = m.predict(data.frames[:b], data.commands[:b]).numpy()
        np.testing.assert_array_equal(out, np.broadcast_to(m.constant_, (b, 40, 40)))

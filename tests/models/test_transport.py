import json

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from _p1_synthetic import make_dataset
from anticipation.errors import ConfigError, DatasetError, ModelFileError, NotFittedError
from anticipation.models.registry import forward_model_class, load_forward_model
from anticipation.models.transport import (
    TransportForwardModel,
    _BandedRows,
    motor_features,
    sequence_chains,
)


@pytest.fixture(scope="module")
def data():
    return make_dataset(np.random.default_rng(11), n_sequences=14, steps=4)


@pytest.fixture(scope="module")
def model(data):
    return TransportForwardModel(epochs=4, progress=False, seed=3).fit(data)


def _random_model(seed: int = 0, radius: int = 5, padding: str = "zeros") -> TransportForwardModel:
    m = TransportForwardModel(radius=radius, appearance=True, padding=padding)
    active = np.ones((40, 40), bool)
    active[:2] = False
    active[20, 7] = False
    m._set_structure(active)
    m.constant_ = np.full((40, 40), 0.25, np.float32)
    m._constant_flat = torch.from_numpy(m.constant_.ravel().copy())
    g = torch.Generator().manual_seed(seed)
    p = m._pixels.numel()
    m.logits_ = torch.randn(p, m.n_window + 1, 6, generator=g)
    m.appearance_ = torch.rand(p, generator=g)
    m.reaction_ = torch.rand(p, generator=g)
    return m


def _reference_step(m: TransportForwardModel, image: np.ndarray, command) -> np.ndarray:
    """The module docstring's formula, one pixel at a time."""
    r = m.radius
    u = motor_features(torch.tensor([command], dtype=torch.float32), m.speed_scale)[0].numpy()
    padded = np.pad(image, r, mode="edge" if m.padding == "edge" else "constant")
    out = m.constant_.copy()
    logits = m.logits_.numpy()
    for k, p in enumerate(m._pixels.tolist()):
        i, j = divmod(p, 40)
        z = logits[k] @ u
        w = np.exp(z - z.max())
        w /= w.sum()
        window = padded[i : i + 2 * r + 1, j : j + 2 * r + 1].ravel()
        y = w[:-1] @ window + w[-1] * float(m.appearance_[k])
        rho = float(m.reaction_[k])
        out[i, j] = y + rho * y * (1 - y) * (2 * y - 1)
    return out


@pytest.mark.parametrize("padding", ["zeros", "edge"])
@pytest.mark.parametrize("appearance", [True, False])
def test_prediction_is_the_formula_pixel_by_pixel(appearance, padding):
    m = _random_model(radius=2, padding=padding)
    m.appearance = appearance
    if not appearance:  # no appearance source: its logit is never read, its value never used
        m.logits_[:, -1] = -1e4
    img = np.random.default_rng(0).random((40, 40)).astype(np.float32)
    for cmd in ((20.0, -20.0), (0.0, 0.0), (-40.0, 60.0)):
        got = m.predict(img, cmd).numpy()[0]
        np.testing.assert_allclose(got, _reference_step(m, img, cmd), atol=2e-6)


@settings(max_examples=15, deadline=None)
@given(
    b=st.integers(1, 7),
    n_cmd=st.integers(1, 4),
    seed=st.integers(0, 1000),
    padding=st.sampled_from(["zeros", "edge"]),
)
def test_banded_gemm_equals_gathered_windows(b, n_cmd, seed, padding):
    m = _random_model(seed, padding=padding)
    rng = np.random.default_rng(seed)
    x = torch.from_numpy(rng.random((b, 1600)).astype(np.float32))
    pool = rng.integers(-3, 4, (n_cmd, 2)) * 20.0
    c = torch.from_numpy(pool[rng.integers(n_cmd, size=b)].astype(np.float32))
    fast = m._advance(x, c)[:, m._pixels]  # <= 4 distinct commands: the banded GEMM
    ref = m._react(m._gathered(x, m._weights(c, m.logits_), m.appearance_), m.reaction_)
    torch.testing.assert_close(fast, ref, rtol=0, atol=2e-6)


def test_every_inference_route_gives_the_same_images():
    m = _random_model(3)
    rng = np.random.default_rng(3)
    x = rng.random((40, 40, 40)).astype(np.float32)
    cmds = (rng.integers(-3, 4, (40, 2)) * 20.0).astype(np.float32)
    many = m.predict(x, cmds)  # > B/8 distinct commands: gathered windows
    one_by_one = torch.cat([m.predict(x[i], cmds[i]) for i in range(40)])  # cached bands
    torch.testing.assert_close(many, one_by_one, rtol=0, atol=2e-6)
    m.logits_ = m.logits_ * 0.5  # new weights: the cached bands must not be reused
    torch.testing.assert_close(
        m.predict(x[:1], cmds[0]),
        torch.from_numpy(_reference_step(m, x[0], tuple(cmds[0])))[None],
        rtol=0,
        atol=2e-6,
    )


def test_outputs_are_convex_combinations(model, data):
    x = data.frames[data.src]
    y = model.predict(x, data.commands).numpy()
    assert y.min() >= -1e-6 and y.max() <= 1 + 1e-6
    # an all-dark image stays all dark where the appearance source is unused and inside
    ones = model.predict(np.ones((1, 40, 40)), (20.0, 20.0)).numpy()[0]
    assert ones[model.active_].max() <= 1 + 1e-6


def test_predict_expand_equals_batched_predict(model, data):
    cmds = np.array([[20, 50], [50, 20], [-30, 30], [25, -25], [0, 0]], np.float32)
    img = data.frames[3]
    a = model.predict_expand(img, cmds)
    b = model.predict(np.repeat(img[None], len(cmds), 0), cmds)
    torch.testing.assert_close(a, b, rtol=0, atol=2e-6)


def test_banded_rows_backward_matches_autograd_reference():
    torch.manual_seed(0)
    pad = torch.rand(3, 50 * 40, dtype=torch.float64, requires_grad=True)
    band = torch.rand(40, 440, 40, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(
        lambda p, b: _BandedRows.apply(p, b, 11), (pad, band), eps=1e-6, atol=1e-5, fast_mode=True
    )


def test_sequence_chains_follow_constant_commands():
    src = np.array([0, 1, 2, 3, 5, 6, 7, 9])
    dst = np.array([1, 2, 3, 4, 6, 7, 8, 9])
    cmd = np.array([[20, 20]] * 3 + [[40, 0]] + [[20, 0]] * 3 + [[0, 0]], float)
    seq = np.array([0, 0, 0, 0, 1, 1, 1, 2])
    step = np.array([2, 3, 4, 5, 2, 3, 4, 0])
    chains = sequence_chains(src, dst, cmd, seq, step)
    assert [c.tolist() for c in chains] == [[0, 1, 2], [4, 5, 6]]


def _total_loss(m: TransportForwardModel, params, data) -> tuple[float, list[torch.Tensor]]:
    flat = torch.from_numpy(data.frames.reshape(-1, 1600))
    src, dst, cmd = data.src, data.dst, data.commands
    chains = sequence_chains(src, dst, cmd, data.sequence, np.zeros_like(src))
    groups = []
    for c in np.unique(cmd, axis=0):
        mine = np.flatnonzero((cmd == c).all(axis=1))
        frames = [
            np.concatenate([[src[ch[0]]], dst[ch]])
            for ch in chains
            if np.array_equal(cmd[ch[0]], c)
        ]
        frames.sort(key=lambda f: -len(f))
        groups.append((c.astype(np.float32), (src[mine], dst[mine]), frames))
    one, chain, penalty, grads = m._loss_and_grad(params, flat, groups)
    return one + m.chain_weight * chain + penalty, grads


@pytest.mark.parametrize(
    ("kernel", "mass_weight", "smooth_weight"),
    [("free", 0.0, 0.0), ("gaussian", 0.3, 0.0), ("free", 0.2, 1e-4)],
)
def test_chain_loss_gradient_matches_finite_differences(data, kernel, mass_weight, smooth_weight):
    m = TransportForwardModel(
        radius=1,
        chain_weight=0.7,
        max_chain=4,
        kernel=kernel,
        mass_weight=mass_weight,
        smooth_weight=smooth_weight,
        progress=False,
    )
    m._set_structure(np.ones((40, 40), bool))
    m.constant_ = np.zeros((40, 40), np.float32)
    m._constant_flat = torch.zeros(1600)
    g = torch.Generator().manual_seed(1)
    params = [
        torch.randn(
            1600, 4 if kernel == "gaussian" else m.n_window + 1, 6, generator=g, dtype=torch.float64
        ),
        torch.randn(1600, generator=g, dtype=torch.float64),
        torch.randn(1600, generator=g, dtype=torch.float64),
    ]
    for p in params:
        p.requires_grad_(True)
    small = data.__class__(
        frames=data.frames.astype(np.float64),
        src=data.src[:10],
        dst=data.dst[:10],
        commands=data.commands[:10],
        sequence=data.sequence[:10],
        obstacles=[],
    )
    m._constant_flat = m._constant_flat.double()
    loss, grads = _total_loss(m, params, small)
    grads = [gr.clone() for gr in grads]
    rng = np.random.default_rng(0)
    with torch.no_grad():
        for param, grad in zip(params, grads, strict=True):
            flat = param.view(-1)
            for i in rng.choice(flat.numel(), 4, replace=False):
                old = float(flat[i])
                flat[i] = old + 1e-6
                lp, _ = _total_loss(m, params, small)
                flat[i] = old - 1e-6
                lm, _ = _total_loss(m, params, small)
                flat[i] = old
                fd = (lp - lm) / 2e-6
                assert fd == pytest.approx(float(grad.view(-1)[i]), rel=1e-4, abs=1e-7)


def test_training_learns_the_motion(data):
    m = TransportForwardModel(epochs=15, progress=False, seed=0).fit(data)
    loss = m.history_.train_loss
    assert loss[-1] < 0.6 * loss[0]
    x, y, c = data.frames[data.src], data.frames[data.dst], data.commands
    moving = np.abs(c).sum(1) > 0
    err = ((m.predict(x[moving], c[moving]).numpy() - y[moving]) ** 2).mean()
    assert err < 0.6 * ((x[moving] - y[moving]) ** 2).mean()  # better than "image unchanged"
    # the learned flow of a left spin (v_R > v_L) rotates the image: mean displacement not 0
    flow = m.flow((-40.0, 40.0))
    assert np.abs(flow[m.active_]).mean() > 0.2


@pytest.mark.parametrize(
    "extra",
    [{}, {"kernel": "free", "appearance": True}, {"mass_weight": 0.05, "smooth_weight": 1e-4}],
)
def test_same_seed_same_model_and_resume_is_bit_identical(data, tmp_path, extra):
    kw = {"epochs": 6, "progress": False, "seed": 5, "held_out": 0.2, "eval_every": 2} | extra
    a = TransportForwardModel(**kw).fit(data)
    b = TransportForwardModel(**kw).fit(data)
    assert torch.equal(a.logits_, b.logits_)

    class Stop(Exception):
        pass

    def stop_at_3(epoch, history):
        if epoch == 3:
            raise Stop

    with pytest.raises(Stop):
        TransportForwardModel(**kw).fit(
            data, checkpoint_dir=tmp_path / "ck", checkpoint_every=1, callback=stop_at_3
        )
    c = TransportForwardModel(**kw).fit(data, checkpoint_dir=tmp_path / "ck")
    assert torch.equal(a.logits_, c.logits_)
    assert torch.equal(a.appearance_, c.appearance_)
    assert torch.equal(a.reaction_, c.reaction_)
    assert a.history_.train_loss == c.history_.train_loss


def test_save_load_round_trip_through_the_registry(model, data, tmp_path):
    path = model.save(tmp_path / "fwd")
    back = load_forward_model(path)
    assert isinstance(back, TransportForwardModel)
    for name in ("logits_", "appearance_", "reaction_"):
        assert torch.equal(getattr(back, name), getattr(model, name))
    x, c = data.frames[:4], data.commands[:4]
    # the same weights; the GEMM kernel may round differently with the buffers' alignment
    torch.testing.assert_close(back.predict(x, c), model.predict(x, c), rtol=0, atol=1e-6)
    assert back.get_params() == model.get_params()
    assert forward_model_class("transport") is TransportForwardModel
    assert forward_model_class("p1").__name__ == "PixelForwardModel"
    with pytest.raises(ConfigError, match="unknown forward model 'mlp'; allowed: p1, transport"):
        forward_model_class("mlp")


def test_edge_padding_round_trips_and_old_manifests_load_zero_padded(model, tmp_path):
    edge = _random_model(1, padding="edge")
    back = TransportForwardModel.load(edge.save(tmp_path / "edge"))
    assert back.padding == "edge"
    img = np.random.default_rng(1).random((40, 40)).astype(np.float32)
    torch.testing.assert_close(back.predict(img, (30.0, -30.0)), edge.predict(img, (30.0, -30.0)))
    # a model saved before the option existed was zero-padded, whatever the default is now
    path = model.save(tmp_path / "old")
    man = json.loads((path / "manifest.json").read_text())
    del man["hyperparameters"]["padding"]
    (path / "manifest.json").write_text(json.dumps(man))
    assert TransportForwardModel.load(path).padding == "zeros"


def _shift_down_model(padding: str) -> TransportForwardModel:
    """Every pixel takes the value one row above it (radius 2, all pixels active, no reaction)."""
    m = TransportForwardModel(radius=2, padding=padding)
    m._set_structure(np.ones((40, 40), bool))
    m.constant_ = np.zeros((40, 40), np.float32)
    m._constant_flat = torch.zeros(1600)
    m.logits_ = torch.full((1600, m.n_window + 1, 6), -1e4)
    m.logits_[:, 1 * 5 + 2, 0] = 0.0  # window offset (-1, 0)
    m.appearance_, m.reaction_ = torch.zeros(1600), torch.zeros(1600)
    return m


def test_edge_padding_keeps_a_bar_that_reaches_the_border():
    """A dark bar from the top border moves down one row; the border keeps feeding it."""
    img = np.zeros((40, 40), np.float32)
    img[:6, 20] = 1.0
    edge = _shift_down_model("edge").predict(img, (0.0, 0.0)).numpy()[0]
    zeros = _shift_down_model("zeros").predict(img, (0.0, 0.0)).numpy()[0]
    np.testing.assert_array_equal(edge[:7, 20], np.ones(7))
    np.testing.assert_array_equal(zeros[:7, 20], [0, 1, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(np.delete(edge, 20, axis=1), 0)


def test_bad_model_directories_refused(model, tmp_path):
    path = model.save(tmp_path / "fwd")
    man = json.loads((path / "manifest.json").read_text())
    man["kind"] = "patch_denoiser"
    (path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ModelFileError, match="not a forward model"):
        load_forward_model(path)
    with pytest.raises(ModelFileError, match="'kind'"):
        TransportForwardModel.load(path)
    path = model.save(tmp_path / "fwd2")
    man = json.loads((path / "manifest.json").read_text())
    man["hyperparameters"]["radius"] = 3
    (path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ModelFileError, match="'logits'"):
        TransportForwardModel.load(path)
    bad = _random_model()
    bad.reaction_[3] = 1.5
    path = bad.save(tmp_path / "react")
    with pytest.raises(ModelFileError, match="'reaction' holds values outside"):
        TransportForwardModel.load(path)
    bad = _random_model()
    bad.logits_[0, 0, 0] = float("nan")
    path = bad.save(tmp_path / "nan")
    with pytest.raises(ModelFileError, match="NaN or Inf"):
        TransportForwardModel.load(path)
    with pytest.raises(ModelFileError, match="no manifest"):
        load_forward_model(tmp_path / "nowhere")


def test_not_fitted_and_bad_inputs(model):
    with pytest.raises(NotFittedError):
        TransportForwardModel().predict(np.zeros((1, 40, 40)), np.zeros((1, 2)))
    with pytest.raises(ConfigError, match=r"images must have shape \[B, 40, 40\]"):
        model.predict(np.zeros((1, 30, 30)), np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="2 images but 1 commands"):
        model.predict(np.zeros((2, 40, 40)), np.zeros((1, 2)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"epochs": -1}, "The 'epochs' parameter of TransportForwardModel must be an int in"),
        ({"chain_weight": -1.0}, "The 'chain_weight' parameter"),
        ({"radius": 0}, "The 'radius' parameter"),
        ({"held_out": 1.0}, "The 'held_out' parameter"),
    ],
)
def test_parameter_validation(data, kwargs, message):
    with pytest.raises(ConfigError, match=message):
        TransportForwardModel(progress=False, **kwargs).fit(data)


def test_every_parameter_has_a_constraint():
    names = TransportForwardModel._param_names()
    assert set(names) == set(TransportForwardModel._parameter_constraints)


def test_bad_dataset_refused(data):
    class Bad:
        frames = data.frames
        src = data.src
        dst = data.dst + 10_000
        commands = data.commands

    with pytest.raises(DatasetError, match="field 'dst'"):
        TransportForwardModel(epochs=0, progress=False).fit(Bad())


def _kernel_spread(model, cmd):
    """Per pixel, the weighted variance (px²) of its window sources around their mean."""
    w = model.source_weights(cmd)[..., : model.n_window]
    r = model.radius
    dr, dc = np.divmod(np.arange(model.n_window), 2 * r + 1)
    dr, dc = dr - r, dc - r
    tot = np.maximum(w.sum(axis=2), 1e-12)
    mr, mc = (w * dr).sum(2) / tot, (w * dc).sum(2) / tot
    return ((w * ((dr - mr[..., None]) ** 2 + (dc - mc[..., None]) ** 2)).sum(2) / tot)[
        model.active_
    ]


def test_sharpness_narrows_the_kernels_at_inference_only(data, tmp_path):
    base = TransportForwardModel(epochs=3, progress=False, seed=5).fit(data)
    sharp = TransportForwardModel(epochs=3, progress=False, seed=5, sharpness=3.0).fit(data)
    assert torch.equal(base.logits_, sharp.logits_)  # training never uses it
    img, cmd = data.frames[2], (40.0, -40.0)
    assert (_kernel_spread(sharp, cmd) <= _kernel_spread(base, cmd) + 1e-6).all()
    assert _kernel_spread(sharp, cmd).mean() < 0.9 * _kernel_spread(base, cmd).mean()
    before = base.predict(img, cmd)
    base.set_params(sharpness=3.0)  # on a fitted model: the cached bands must not be reused
    after = base.predict(img, cmd)
    assert not torch.equal(before, after)
    torch.testing.assert_close(after, sharp.predict(img, cmd), rtol=0, atol=0)
    many = np.array([cmd, (20.0, 50.0)], np.float32)
    torch.testing.assert_close(
        sharp.predict_expand(img, many),
        sharp.predict(np.stack([img, img]), many),
        rtol=0,
        atol=2e-6,
    )
    back = TransportForwardModel.load(sharp.save(tmp_path / "sharp"))
    assert back.sharpness == 3.0
    torch.testing.assert_close(back.predict(img, cmd), sharp.predict(img, cmd), rtol=0, atol=1e-6)

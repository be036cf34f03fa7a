import math

import numpy as np
import pytest
import torch

from anticipation.errors import ConfigError, DatasetError, ModelFileError, NotFittedError
from anticipation.explore.head_recording import record_self_motion
from anticipation.models.ctrnn import CTRNN, ctrnn_step
from anticipation.models.io import save_model_dir


def _sig(x):
    return 1.0 / (1.0 + np.exp(-x))


def test_step_matches_update_equation_by_hand():
    d, c = 2, 3
    n = d + c
    rng = np.random.default_rng(0)
    w = rng.normal(size=(n, d + c))
    b = rng.normal(size=n)
    tau = np.array([2.0, 2.0, 5.0, 5.0, 5.0])
    x = rng.uniform(size=(1, d))
    u = rng.normal(size=(1, n))
    got = ctrnn_step(
        torch.tensor(x), torch.tensor(u), torch.tensor(w), torch.tensor(b), torch.tensor(1 / tau)
    ).numpy()[0]
    # by hand, unit by unit
    h = [x[0, 0], x[0, 1], _sig(u[0, 2]), _sig(u[0, 3]), _sig(u[0, 4])]
    for i in range(n):
        net_in = sum(w[i, j] * h[j] for j in range(d + c)) + b[i]
        expected = (1 - 1 / tau[i]) * u[0, i] + net_in / tau[i]
        assert math.isclose(got[i], expected, rel_tol=1e-12, abs_tol=1e-12)


def _tiny_sequences():
    return [np.linspace([0.5, 0.4], [0.5 + dx, 0.4], 5) for dx in (0.0, 0.2, -0.2)]


@pytest.mark.parametrize("closed_loop", [0.0, 0.5, 1.0])
def test_bptt_gradients_match_finite_differences(closed_loop):
    seqs = _tiny_sequences()
    net = CTRNN(n_context=3, n_epochs=1, closed_loop=closed_loop, seed=1, progress=False)
    net.fit(seqs)
    data = torch.tensor(np.stack(seqs))
    mask = torch.ones(data.shape[:2], dtype=torch.float64)
    w = net.weights_.clone().requires_grad_()
    b = net.bias_.clone().requires_grad_()
    c0 = net.initial_context_.clone().requires_grad_()
    loss = net.sequence_loss(w, b, c0, data, mask)
    gw, gb, gc = torch.autograd.grad(loss, [w, b, c0])
    eps = 1e-6
    for tensor, grad in ((w, gw), (b, gb), (c0, gc)):
        flat = tensor.detach().clone().reshape(-1)
        for k in range(0, flat.numel(), max(1, flat.numel() // 7)):
            plus, minus = flat.clone(), flat.clone()
            plus[k] += eps
            minus[k] -= eps
            args = {"w": w.detach(), "b": b.detach(), "c0": c0.detach()}
            name = "w" if tensor is w else "b" if tensor is b else "c0"
            args[name] = plus.view(tensor.shape)
            lp = float(net.sequence_loss(args["w"], args["b"], args["c0"], data, mask))
            args[name] = minus.view(tensor.shape)
            lm = float(net.sequence_loss(args["w"], args["b"], args["c0"], data, mask))
            fd = (lp - lm) / (2 * eps)
            assert abs(fd - float(grad.reshape(-1)[k])) < 1e-7 + 1e-5 * abs(fd)


@pytest.fixture(scope="module")
def basic():
    rec = record_self_motion(n_samples=6, step_deg=(1.0, 0.8), seed=0)
    net = CTRNN(n_epochs=1500, learning_rate=0.02, seed=0, progress=False).fit(rec.sequences)
    return rec, net


def test_initial_states_separate_the_five_basic_sequences(basic):
    rec, net = basic
    seqs = np.stack(rec.sequences)
    # all five sequences start from the same sample: only the initial context tells them apart
    assert np.allclose(seqs[:, 0], seqs[0, 0], atol=2e-3)
    gen = net.generate(np.arange(5), seqs.shape[1] - 1)
    err = np.abs(gen[:, None] - seqs[None]).max(axis=(2, 3))  # [context, sequence]
    assert np.all(np.argmin(err, axis=1) == np.arange(5))
    assert np.all(np.diag(err) < 0.004), np.diag(err)
    off = err + np.eye(5) * 1e9
    assert np.all(off.min(axis=1) > 5 * np.diag(err))


def test_recognition_finds_the_sequence_and_predicts_on(basic):
    rec, net = basic
    left = rec.sequences[1]
    pred = net.predict_ahead(left[None, :3], 2)[0]
    np.testing.assert_allclose(pred, left[3:5], atol=0.01)


def test_save_load_round_trip(basic, tmp_path):
    _, net = basic
    net.save(tmp_path / "m")
    back = CTRNN.load(tmp_path / "m")
    np.testing.assert_allclose(back.generate([2], 5), net.generate([2], 5), rtol=0, atol=1e-12)
    save_model_dir(tmp_path / "other", "pixel_mlp", {"w": np.zeros(2)}, {})
    with pytest.raises(ModelFileError, match="field 'kind'"):
        CTRNN.load(tmp_path / "other")


def test_same_seed_same_model():
    a = CTRNN(n_epochs=20, seed=3, progress=False).fit(_tiny_sequences())
    b = CTRNN(n_epochs=20, seed=3, progress=False).fit(_tiny_sequences())
    c = CTRNN(n_epochs=20, seed=4, progress=False).fit(_tiny_sequences())
    assert torch.equal(a.weights_, b.weights_)
    assert not torch.equal(a.weights_, c.weights_)


def test_errors():
    with pytest.raises(NotFittedError):
        CTRNN().generate([0], 3)
    with pytest.raises(ConfigError, match="The 'tau_context' parameter of CTRNN must be"):
        CTRNN(tau_context=0.5).fit(_tiny_sequences())
    with pytest.raises(DatasetError, match=r"sequence 1 has values in \[-1"):
        CTRNN(n_epochs=1).fit([np.full((3, 2), 0.5), np.full((3, 2), -1.0)])
    with pytest.raises(DatasetError, match="expected"):
        CTRNN(n_epochs=1).fit([np.zeros(3)])

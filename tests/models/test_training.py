import numpy as np
import pytest
import torch

from _p1_synthetic import make_dataset
from anticipation.errors import ConfigError
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.training import Rprop, train_full_batch


def _quadratic_grad(x: torch.Tensor) -> torch.Tensor:
    # gradient of sum((x - 1)^2 * scale) with varied curvature; oscillates under large steps
    scale = torch.linspace(0.1, 10.0, x.numel()).reshape(x.shape)
    return 2 * scale * (x - 1.0)


def test_irprop_minus_equals_torch_rprop():
    x0 = torch.randn(7, 3, generator=torch.Generator().manual_seed(0))
    ours = x0.clone()
    opt = Rprop([ours], variant="irprop-")
    ref = x0.clone().requires_grad_(True)
    topt = torch.optim.Rprop([ref], lr=0.1, etas=(0.5, 1.2), step_sizes=(1e-6, 50.0))
    for _ in range(40):
        opt.step([_quadratic_grad(ours)])
        topt.zero_grad()
        ref.grad = _quadratic_grad(ref.detach())
        topt.step()
        assert torch.equal(ours, ref.detach())


def test_rprop_plus_backtracks_on_sign_change():
    w = torch.tensor([0.0])
    opt = Rprop([w], variant="rprop+", delta0=1.0)
    opt.step([torch.tensor([-1.0])])  # first step: +delta0
    assert float(w) == pytest.approx(1.0)
    opt.step([torch.tensor([-1.0])])  # same sign: step grows to 1.2
    assert float(w) == pytest.approx(2.2)
    opt.step([torch.tensor([1.0])])  # sign flip: undo the last update, no new step
    assert float(w) == pytest.approx(1.0)
    assert float(opt.delta[0]) == pytest.approx(0.6)
    opt.step([torch.tensor([1.0])])  # previous gradient was zeroed: plain step of 0.6
    assert float(w) == pytest.approx(0.4)


def test_rprop_minimises_a_quadratic():
    for variant in ("rprop+", "irprop-"):
        x = torch.zeros(20)
        opt = Rprop([x], variant=variant)
        for _ in range(200):
            opt.step([_quadratic_grad(x)])
        torch.testing.assert_close(x, torch.ones(20), atol=1e-4, rtol=0)


def test_rprop_rejects_bad_parameters():
    with pytest.raises(ConfigError, match="'variant'"):
        Rprop([torch.zeros(1)], variant="sgd")
    with pytest.raises(ConfigError, match="eta_minus"):
        Rprop([torch.zeros(1)], eta_minus=1.5)


@pytest.fixture(scope="module")
def data():
    return make_dataset(np.random.default_rng(3), n_sequences=10, steps=3)


def _small(**kw):
    return PixelForwardModel(radius=2, n_hidden=4, progress=False, seed=11, **kw)


def test_resume_after_interruption_is_bit_identical(data, tmp_path):
    full = _small(epochs=6).fit(data)

    def interrupt(epoch, history):
        if epoch == 3:
            raise KeyboardInterrupt

    ckpt = tmp_path / "ckpt"
    with pytest.raises(KeyboardInterrupt):
        _small(epochs=6).fit(data, checkpoint_dir=ckpt, checkpoint_every=2, callback=interrupt)
    assert (ckpt / "manifest.json").is_file()
    resumed = _small(epochs=6).fit(data, checkpoint_dir=ckpt, checkpoint_every=2)
    for a, b in zip(full._params(), resumed._params(), strict=True):
        assert torch.equal(a, b)
    assert resumed.history_.train_loss == full.history_.train_loss


def test_checkpoint_of_another_run_refused(data, tmp_path):
    ckpt = tmp_path / "ckpt"
    _small(epochs=2).fit(data, checkpoint_dir=ckpt, checkpoint_every=1)
    with pytest.raises(ConfigError, match="different training run"):
        _small(epochs=2, delta0=0.05).fit(data, checkpoint_dir=ckpt)


def test_held_out_early_stopping_keeps_best_weights(data):
    m = _small(epochs=12, held_out=0.3, eval_every=2, patience=4).fit(data)
    h = m.history_
    assert h.held_out_epochs[0] == 2
    best = int(np.argmin(h.held_out_loss))
    assert h.best_epoch == h.held_out_epochs[best]
    # the weights kept are the best held-out ones: re-evaluating gives that loss
    seq = np.unique(data.sequence)
    rng = np.random.default_rng(11)
    held = rng.permutation(seq)[: int(round(0.3 * seq.size))]
    mask = np.isin(data.sequence, held)
    pred = m.predict(data.frames[data.src[mask]], data.commands[mask]).numpy()
    mse = float(((pred - data.frames[data.dst[mask]]) ** 2).mean())
    assert mse == pytest.approx(h.held_out_loss[best], rel=1e-4)
    if h.stopped_early:
        assert len(h.train_loss) < 12


def test_train_full_batch_plain_loop():
    x = torch.zeros(5)
    hist = train_full_batch(
        [x],
        lambda: (float(((x - 1) ** 2).sum()), [2 * (x - 1)]),
        epochs=50,
        rprop={"variant": "irprop-"},
        progress=False,
    )
    assert len(hist.train_loss) == 50 and hist.best_epoch == 50
    assert hist.train_loss[-1] < 1e-3


def test_cli_train_commands_are_wired(tmp_path, capsys):
    from anticipation.cli import build_parser, main

    args = build_parser().parse_args(
        [
            "train",
            "forward",
            "--data",
            "d.h5",
            "--out",
            "m",
            "--epochs",
            "7",
            "--variant",
            "irprop-",
            "--held-out",
            "0.1",
        ]
    )
    assert (args.epochs, args.variant, args.held_out) == (7, "irprop-", 0.1)
    assert args.model == "p1"
    args = build_parser().parse_args(
        ["train", "forward", "--data", "d", "--out", "m", "--model", "transport"]
    )
    assert (args.model, args.epochs, args.chain_weight) == ("transport", None, None)
    args = build_parser().parse_args(["train", "denoiser", "--data", "d.h5", "--out", "m"])
    assert (args.q, args.prediction_noise, args.noise_from) == (5, 0.0, None)
    assert args.novelty_quantile is None  # P1's Algorithm 1 unless asked
    base = ["train", "denoiser", "--data", "d", "--out", "m", "--novelty-quantile"]
    assert build_parser().parse_args([*base, "0.99"]).novelty_quantile == 0.99
    with pytest.raises(SystemExit):  # only the stored quantiles
        build_parser().parse_args([*base, "0.97"])
    with pytest.raises(SystemExit):  # one source of s² at most
        build_parser().parse_args(
            [
                "train",
                "denoiser",
                "--data",
                "d",
                "--out",
                "m",
                "--prediction-noise",
                "0.01",
                "--noise-from",
                "f",
            ]
        )
    missing = str(tmp_path / "missing.h5")
    assert main(["train", "forward", "--data", missing, "--out", str(tmp_path / "m")]) == 2
    assert "missing.h5" in capsys.readouterr().err
    assert main(["train", "forward", "--data", missing, "--out", "m", "--epochs", "0"]) == 2
    assert main(["train", "forward", "--data", missing, "--out", "m", "--chain-weight", "0.5"]) == 2
    assert "--chain-weight applies to --model transport only" in capsys.readouterr().err

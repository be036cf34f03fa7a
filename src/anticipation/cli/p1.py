"""Commands of the ``p1`` area: train P1's forward model and patch denoiser.

```
anticipation train forward  --data DATASET --out MODEL_DIR [--scale tiny|quick|paper]
                            [--model p1|transport] [--epochs N] [--variant rprop+|irprop-]
                            [--held-out F] [--patience N] [--checkpoint DIR] [--seed N]
                            [--chain-weight W] [--force]
anticipation train denoiser --data DATASET --out MODEL_DIR [--scale tiny|quick|paper] [--q Q]
                            [--max-images N] [--seed N] [--force]
                            [--prediction-noise S2 | --noise-from FORWARD_DIR]
                            [--novelty-quantile Q]
```

``DATASET`` is a P1 exploration dataset (``anticipation collect p1``); the forward model (P1's
Eq. 1 per-pixel MLP, or with ``--model transport`` the transport model of
``models/transport.py``) learns its patterns, the denoiser its frames. Both write a model
directory (``weights.safetensors`` and ``manifest.json``) that ``anticipation judge`` reads.
``--scale`` (default ``quick``) takes the sizes of the reproduction's recipe (``_recipes.py``;
``paper`` is P1's 2 000 epochs, hours); the expected time is printed first, then progress bars, to
stderr. An existing ``--out`` is replaced only with ``--force``; an interrupted ``train forward
--checkpoint DIR`` resumes from its last checkpoint.

The denoiser's ``prediction_noise`` s² (0 by default: P1's Algorithm 1) is the variance of the
error in the predictions it will denoise; ``--noise-from FORWARD_DIR`` measures it as that
forward model's one-step error on ``DATASET``'s intervals (pass data the forward model was not
trained on: its training error is about half its held-out error). ``--novelty-quantile Q``
turns the denoiser's novelty gate on (``denoise/novelty.py``; beyond P1, off by default): tiles
whose best unit is farther than that quantile of the training patches stay as predicted. The
thresholds of every quantile are stored either way; the experiments chose 0.95 for the transport
model and 0.999 for Eq. 1 on the validation scenes.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from anticipation.cli import _checks as C
from anticipation.cli import _recipes as R
from anticipation.denoise.novelty import NOVELTY_QUANTILES
from anticipation.errors import ConfigError
from anticipation.scales import SCALES


def _train_forward(args: argparse.Namespace) -> int:
    C.check_epochs(args.epochs)
    if args.chain_weight is not None and args.model != "transport":
        raise ConfigError("--chain-weight applies to --model transport only")
    out = C.check_out(args.out, "dir", args.force)
    from anticipation.explore.dataset import load_training_dataset
    from anticipation.models.io import record_training_data, training_data
    from anticipation.models.registry import forward_model_class

    kwargs = R.forward_recipe(args.model, args.scale)
    for name in ("epochs", "held_out", "patience", "chain_weight"):
        if getattr(args, name) is not None:
            kwargs[name] = getattr(args, name)
    kwargs.update(variant=args.variant, seed=args.seed, progress=True)
    cls = forward_model_class(args.model)
    data = load_training_dataset(args.data, kind="retina")
    model = cls(**kwargs)
    epochs = kwargs.get("epochs", model.epochs)
    n_train = len(data.src) * (1.0 - kwargs.get("held_out", 0.0))
    seconds, reference = R.epoch_estimate(args.model, epochs, n_train)
    R.say_estimate(
        f"train forward --model {args.model} --scale {args.scale}: {epochs} epochs on "
        f"{n_train:.0f} patterns",
        seconds,
        reference,
        "early stopping may end it sooner" if kwargs.get("patience") else "",
    )
    start = time.perf_counter()
    model.fit(data, checkpoint_dir=args.checkpoint)
    model.save(out)
    record_training_data(out, training_data(args.data, content_hash=data.content_hash))
    h = model.history_
    held = (
        f", held-out MSE {min(h.held_out_loss):.4g} at epoch {h.best_epoch}"
        if (h.held_out_loss)
        else ""
    )
    what = "per-pixel MLPs" if args.model == "p1" else "transported pixels"
    print(
        f"trained {int(model.active_.sum())} {what} ({args.model}) on {len(data.src)} patterns, "
        f"{len(h.train_loss)} RPROP ({args.variant}) epochs in "
        f"{time.perf_counter() - start:.0f} s; "
        f"training MSE {h.train_loss[-1]:.4g}{held}; wrote {out}"
    )
    return 0


def _train_denoiser(args: argparse.Namespace) -> int:
    out = C.check_out(args.out, "dir", args.force)
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.explore.dataset import load_training_dataset
    from anticipation.models.io import record_training_data, training_data

    recipe = R.denoiser_recipe(args.scale)
    cap = args.max_images if args.max_images is not None else recipe["max_images"]
    data = load_training_dataset(args.data, kind="retina")
    frames = np.asarray(data.frames, dtype=np.float32)
    if cap is not None and frames.shape[0] > cap:
        rng = np.random.default_rng(args.seed)
        frames = frames[np.sort(rng.choice(frames.shape[0], cap, replace=False))]
    s2 = args.prediction_noise
    if args.noise_from is not None:
        from anticipation.denoise.patches import forward_prediction_noise
        from anticipation.models.registry import load_forward_model

        s2 = forward_prediction_noise(load_forward_model(args.noise_from), data)
    per_image, reference = R.DENOISER_COSTS[args.scale]
    R.say_estimate(
        f"train denoiser --scale {args.scale}: {frames.shape[0]} images",
        per_image * frames.shape[0],
        reference,
    )
    # an s² outside [0, 1] is refused by PatchDenoiser's declared constraints (fit checks them)
    den = PatchDenoiser(
        n_components=args.q,
        prediction_noise=s2,
        novelty_quantile=args.novelty_quantile,
        t_max_per_unit=recipe["t_max_per_unit"],
        n_iter=recipe["n_iter"],
        seed=args.seed,
        progress=True,
    )
    start = time.perf_counter()
    den.fit(frames)
    den.save(out)
    record_training_data(out, training_data(args.data, content_hash=data.content_hash))
    units = [mx.n_units for mx in den.mixtures_ if mx is not None]
    print(
        f"fitted {len(units)} tile mixtures (q = {args.q}, mean m = {np.mean(units):.1f}) on "
        f"{frames.shape[0]} images in {time.perf_counter() - start:.0f} s; prediction noise "
        f"s² = {s2:.4g}; wrote {out}"
    )
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="P1 exploration dataset (HDF5, collect p1)")
    p.add_argument("--out", required=True, help="model directory to write")
    p.add_argument("--scale", choices=SCALES, default="quick", help=R.SCALE_HELP)
    C.add_force(p)


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add ``train forward`` and ``train denoiser``."""
    fwd = train.add_parser(
        "forward",
        help="train a forward model: P1's per-pixel MLP or the transport model",
        description="Train a forward model on a P1 exploration dataset. The default --scale "
        "quick takes minutes; --scale paper is P1's 2 000 RPROP epochs (hours). The expected "
        "time is printed before training starts.",
    )
    _common(fwd)
    fwd.add_argument(
        "--model",
        choices=("p1", "transport"),
        default="p1",
        help="p1: P1's Eq. 1 per-pixel MLP; transport: the motor-conditioned transport model",
    )
    fwd.add_argument(
        "--epochs",
        type=int,
        default=None,
        help=f"RPROP epochs, 1..{C.MAX_EPOCHS} (default: the --scale recipe's; p1 quick 200, "
        "paper 2000 as in P1; transport quick 100, paper 200)",
    )
    fwd.add_argument(
        "--chain-weight",
        type=C.float_in(0.0),
        default=None,
        help="transport only: weight of the open-loop chain loss (default 1; 0: one step)",
    )
    fwd.add_argument(
        "--variant",
        choices=("rprop+", "irprop-"),
        default="rprop+",
        help="RPROP variant (default rprop+ with weight backtracking, Riedmiller & Braun 1993)",
    )
    fwd.add_argument(
        "--held-out",
        type=C.float_in(0.0, 1.0, open_high=True),
        default=None,
        help="fraction of sequences held out for early stopping, in [0, 1) (default: the "
        "recipe's; quick 0.1, paper 0)",
    )
    fwd.add_argument(
        "--patience",
        type=C.int_in(1, C.MAX_EPOCHS),
        default=None,
        help="early-stopping patience in epochs (default: the recipe's; quick 60, paper none)",
    )
    fwd.add_argument("--checkpoint", default=None, help="checkpoint directory (resumable)")
    C.add_seed(fwd, "seed of the weight initialisation and the held-out split")
    C.add_device(fwd)
    fwd.set_defaults(handler=_train_forward)
    den = train.add_parser(
        "denoiser",
        help="train P1's mixture-of-PPCA patch denoiser",
        description="Fit P1's patch denoiser (Neural Gas, then EM per tile) on a P1 dataset's "
        "frames; the expected time is printed first.",
    )
    _common(den)
    den.add_argument(
        "--q", type=C.int_in(0, 64), default=5, help="principal components per unit, 0..64 (P1: 5)"
    )
    den.add_argument(
        "--max-images",
        type=C.int_in(1, 10_000_000),
        default=None,
        help="subsample the frames to this many (default: the recipe's; quick 1500, paper all)",
    )
    C.add_seed(den, "seed of the subsample and the fit")
    C.add_device(den)
    noise = den.add_mutually_exclusive_group()
    noise.add_argument(
        "--prediction-noise",
        type=C.float_in(0.0, 1.0),
        default=0.0,
        metavar="S2",
        help="variance per pixel of the prediction error to denoise, in [0, 1] (0: P1's "
        "Algorithm 1)",
    )
    noise.add_argument(
        "--noise-from",
        default=None,
        metavar="FORWARD_DIR",
        help="measure s2 as this forward model's one-step error on --data (use held-out data)",
    )
    den.add_argument(
        "--novelty-quantile",
        type=float,
        choices=NOVELTY_QUANTILES,
        default=None,
        metavar="Q",
        help="novelty gate (beyond P1): keep tiles farther than this quantile of the training "
        f"patches as predicted; one of {', '.join(map(str, NOVELTY_QUANTILES))} (default: off)",
    )
    den.set_defaults(handler=_train_denoiser)

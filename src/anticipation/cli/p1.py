"""Commands of the ``p1`` area: train P1's forward model and patch denoiser.

```
anticipation train forward  --data DATASET --out MODEL_DIR [--model p1|transport] [--epochs N]
                            [--variant rprop+|irprop-] [--held-out F] [--patience N]
                            [--checkpoint DIR] [--seed N] [--chain-weight W]
anticipation train denoiser --data DATASET --out MODEL_DIR [--q Q] [--max-images N] [--seed N]
                            [--prediction-noise S2 | --noise-from FORWARD_DIR]
```

``DATASET`` is a P1 exploration dataset (``anticipation collect p1``); the forward model (P1's
Eq. 1 per-pixel MLP, or with ``--model transport`` the transport model of
``models/transport.py``) learns its patterns, the denoiser its frames. Both write a model
directory (``weights.safetensors`` and ``manifest.json``) that ``anticipation judge`` reads.
Progress bars go to stderr; an interrupted ``train forward --checkpoint DIR`` resumes from its
last checkpoint.

The denoiser's ``prediction_noise`` s² (0 by default: P1's Algorithm 1) is the variance of the
error in the predictions it will denoise; ``--noise-from FORWARD_DIR`` measures it as that
forward model's one-step error on ``DATASET``'s intervals (pass data the forward model was not
trained on: its training error is about half its held-out error).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from anticipation.errors import ConfigError


def _train_forward(args: argparse.Namespace) -> int:
    from anticipation.explore.dataset import load_dataset
    from anticipation.models.registry import forward_model_class

    if args.epochs is not None and args.epochs < 1:
        raise ConfigError(f"--epochs must be an int >= 1; got {args.epochs}")
    cls = forward_model_class(args.model)
    kwargs = {
        "variant": args.variant,
        "held_out": args.held_out,
        "patience": args.patience,
        "seed": args.seed,
        "progress": True,
    }
    if args.epochs is not None:
        kwargs["epochs"] = args.epochs
    if args.chain_weight is not None:
        if args.model != "transport":
            raise ConfigError("--chain-weight applies to --model transport only")
        kwargs["chain_weight"] = args.chain_weight
    data = load_dataset(args.data, kind="retina")
    model = cls(**kwargs)
    start = time.perf_counter()
    model.fit(data, checkpoint_dir=args.checkpoint)
    model.save(args.out)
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
        f"training MSE {h.train_loss[-1]:.4g}{held}; wrote {args.out}"
    )
    return 0


def _train_denoiser(args: argparse.Namespace) -> int:
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.explore.dataset import load_dataset

    data = load_dataset(args.data, kind="retina")
    frames = np.asarray(data.frames, dtype=np.float32)
    if args.max_images is not None and frames.shape[0] > args.max_images:
        rng = np.random.default_rng(args.seed)
        frames = frames[np.sort(rng.choice(frames.shape[0], args.max_images, replace=False))]
    s2 = args.prediction_noise
    if args.noise_from is not None:
        from anticipation.denoise.patches import forward_prediction_noise
        from anticipation.models.registry import load_forward_model

        s2 = forward_prediction_noise(load_forward_model(args.noise_from), data)
    # an s² outside [0, 1] is refused by PatchDenoiser's declared constraints (fit checks them)
    den = PatchDenoiser(n_components=args.q, prediction_noise=s2, seed=args.seed, progress=True)
    start = time.perf_counter()
    den.fit(frames)
    den.save(args.out)
    units = [mx.n_units for mx in den.mixtures_ if mx is not None]
    print(
        f"fitted {len(units)} tile mixtures (q = {args.q}, mean m = {np.mean(units):.1f}) on "
        f"{frames.shape[0]} images in {time.perf_counter() - start:.0f} s; prediction noise "
        f"s² = {s2:.4g}; wrote {args.out}"
    )
    return 0


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add ``train forward`` and ``train denoiser``."""
    fwd = train.add_parser(
        "forward", help="train a forward model: P1's per-pixel MLP or the transport model"
    )
    fwd.add_argument("--data", required=True, help="P1 exploration dataset (HDF5)")
    fwd.add_argument("--out", required=True, help="model directory to write")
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
        help="RPROP epochs (default: p1 2000 as in P1, transport 200)",
    )
    fwd.add_argument(
        "--chain-weight",
        type=float,
        default=None,
        help="transport only: weight of the open-loop chain loss (default 1; 0: one step)",
    )
    fwd.add_argument("--variant", choices=("rprop+", "irprop-"), default="rprop+")
    fwd.add_argument("--held-out", type=float, default=0.0, help="fraction of sequences held out")
    fwd.add_argument("--patience", type=int, default=None, help="early-stopping patience (epochs)")
    fwd.add_argument("--checkpoint", default=None, help="checkpoint directory (resumable)")
    fwd.add_argument("--seed", type=int, default=0)
    fwd.set_defaults(handler=_train_forward)
    den = train.add_parser("denoiser", help="train P1's mixture-of-PPCA patch denoiser")
    den.add_argument("--data", required=True, help="P1 exploration dataset (HDF5)")
    den.add_argument("--out", required=True, help="model directory to write")
    den.add_argument("--q", type=int, default=5, help="principal components per unit (P1: 5)")
    den.add_argument("--max-images", type=int, default=None, help="subsample the frames")
    den.add_argument("--seed", type=int, default=0)
    noise = den.add_mutually_exclusive_group()
    noise.add_argument(
        "--prediction-noise",
        type=float,
        default=0.0,
        metavar="S2",
        help="variance per pixel of the prediction error to denoise (0: P1's Algorithm 1)",
    )
    noise.add_argument(
        "--noise-from",
        default=None,
        metavar="FORWARD_DIR",
        help="measure s2 as this forward model's one-step error on --data (use held-out data)",
    )
    den.set_defaults(handler=_train_denoiser)

"""Commands of the ``p3`` area: record, train the CTRNNs, run the head (P3).

```
anticipation p3 record self-motion|object --out FILE.h5 [--scale S] [--seed N] [--force]
anticipation train ctrnn (--data FILE.h5 | --recording self-motion|object) --out MODEL_DIR
                         [--scale tiny|quick|paper] [--epochs N] [--seed N] [--closed-loop R]
                         [--force]
anticipation p3 track --models DIR --out DIR [--scenario jumps|occlusion|switch]
                      [--mode predict|literal|stop] [--seed N] [--json] [--force]
```

``--scale`` (default ``quick``) takes the epochs and recording sizes of the reproduction's P3
recipe (``anticipation.experiments.p3.sizes``); the expected training time is printed first.

``train ctrnn`` fits one CTRNN (P3 §II-B) on a recording (``--data``) or records one first in
the simulated head world (``--recording``). ``p3 track`` runs the predictive action selector in
closed loop with the head world; ``--models DIR`` holds ``self_motion/`` and ``feature/`` model
directories (as written by ``train ctrnn --out DIR/self_motion`` and ``--out DIR/feature``).
It writes ``episode.npz`` (the log) and ``episode.png``, and prints a summary (one JSON object
with ``--json``). A predictor no better than "unchanged" on a fresh recording
(``_model_check.py``) gives a warning on stderr and in ``"warnings"``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from anticipation.cli import _checks as C
from anticipation.cli import _recipes as R
from anticipation.errors import ConfigError, ModelFileError
from anticipation.scales import SCALES

# closed-loop ratio used for each recording kind (see anticipation.experiments.p3)
_CLOSED_LOOP = {"self-motion": 1.0, "object": 0.0}
KINDS = ("self-motion", "object")


def _record(kind: str, seed: int, scale: str):
    from anticipation.experiments.p3 import SM_STEP_DEG
    from anticipation.explore.head_recording import record_object_motion, record_self_motion

    n = R.ctrnn_recipe(kind, scale)["n"]
    if kind == "self-motion":
        return record_self_motion(n_samples=n, step_deg=SM_STEP_DEG, seed=seed)
    return record_object_motion(n_sequences=n, seed=seed)


def _cmd_record(args: argparse.Namespace) -> int:
    C.check_out(args.out, "file", args.force)
    from anticipation.explore.head_recording import save_recording

    rec = _record(args.kind, args.seed, args.scale)
    save_recording(rec, args.out)
    print(f"recorded {len(rec.sequences)} {args.kind} sequences; wrote {args.out}")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from anticipation.explore.head_recording import load_recording
    from anticipation.models.ctrnn import CTRNN
    from anticipation.models.io import file_sha256, record_training_data, training_data

    if (args.data is None) == (args.recording is None):
        raise ConfigError("train ctrnn: give exactly one of --data FILE or --recording KIND")
    C.check_epochs(args.epochs, "train ctrnn: --epochs")
    out = C.check_out(args.out, "dir", args.force)
    source = None
    if args.data:
        rec = load_recording(args.data)
        source = training_data(args.data, file_sha256=file_sha256(args.data))
    else:
        rec = _record(args.recording, args.seed, args.scale)
    epochs = args.epochs or R.ctrnn_recipe(rec.kind, args.scale)["epochs"]
    ratio = _CLOSED_LOOP[rec.kind] if args.closed_loop is None else args.closed_loop
    seconds, reference = R.epoch_estimate(f"ctrnn-{rec.kind}", epochs, len(rec.sequences))
    R.say_estimate(
        f"train ctrnn --scale {args.scale}: {epochs} epochs on {len(rec.sequences)} {rec.kind} "
        "sequences",
        seconds,
        reference,
    )
    net = CTRNN(n_epochs=epochs, closed_loop=float(ratio), seed=args.seed, progress=None)
    net.fit(rec.sequences)
    net.save(out)
    if source is not None:
        record_training_data(out, source)
    print(
        f"trained CTRNN ({net.n_io_} I/O + {net.n_context} context units) on "
        f"{len(rec.sequences)} {rec.kind} sequences, {epochs} epochs; final MSE "
        f"{net.final_loss_:.3g}; wrote {out}"
    )
    return 0


def _cmd_track(args: argparse.Namespace) -> int:
    from anticipation._atomic import atomic_path
    from anticipation._seeding import resolve_rng
    from anticipation.experiments import p3 as P

    out = C.check_out(args.out, "dir", args.force)
    mdir = Path(args.models)
    for sub in ("self_motion", "feature"):
        if not (mdir / sub / "manifest.json").is_file():
            raise ModelFileError(
                f"{mdir / sub}: no CTRNN model directory; train one with 'anticipation train "
                f"ctrnn --recording {sub.replace('_', '-').replace('feature', 'object')} --out "
                f"{mdir / sub}'"
            )
    m = P.P3Models.load(mdir)
    from anticipation.cli._model_check import p3_warnings, warn

    warnings = warn(p3_warnings(m, args.seed, str(mdir)))
    rng = resolve_rng(args.seed)
    mode = "stop" if args.mode == "stop" else "predict"
    compensate = args.mode == "predict"
    schedule = None
    sheet = None
    start = None
    if args.scenario == "jumps":
        from anticipation.world.head import DT_S, CupMotion

        motion = CupMotion.jumps(P.jump_targets(rng, 5), hold_s=28 * DT_S)
        n_steps = int(motion.duration / DT_S)
    elif args.scenario == "occlusion":
        import math

        from anticipation.world.head import normalise_joints

        motion, sheet, n_steps = P.occlusion_setup(rng)
        p0 = motion.position(0.0)
        start = normalise_joints(np.array([math.atan2(p0[1], p0[0]), 0.0]))
    else:
        from anticipation.world.head import CupMotion, random_cup_position

        on, off, n_steps = P.SWITCH_STEPS
        motion = CupMotion.static(random_cup_position(rng, yaw_deg=18.0))
        schedule = [(-1.0 if (k < on or k >= off) else 1.0) for k in range(n_steps)]
    log = P.run_episode(
        m,
        motion,
        n_steps,
        seed=int(rng.integers(2**31)),
        sheet=sheet,
        mode=mode,
        a_s_schedule=schedule,
        start_joints=start,
        compensate=compensate,
    )
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "episode.npz") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **log)
    from anticipation.cli._p3_plot import episode_figure

    plt = P.pyplot()
    fig = episode_figure(log, args.scenario, args.mode, schedule)
    with atomic_path(out / "episode.png", suffix=".png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    seen = ~np.isnan(log["e_obs"])
    summary = {
        "scenario": args.scenario,
        "mode": args.mode,
        "n_steps": int(n_steps),
        "fraction_seen": float(seen.mean()),
        "median_observed_error": float(np.nanmedian(log["e_obs"])) if seen.any() else None,
        "final_true_error": float(log["e_true"][-1]),
        "episode": str(out / "episode.npz"),
        "warnings": warnings,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        for k, v in summary.items():
            if k != "warnings":  # already on stderr
                print(f"{k}: {v}")
    return 0


def register(
    commands: argparse._SubParsersAction,
    train: argparse._SubParsersAction,
    judge: argparse._SubParsersAction,
) -> None:
    """Add this area's commands to the top-level, ``train`` and ``judge`` sub-parsers."""
    tr = train.add_parser("ctrnn", help="train a P3 CTRNN (self-motion or feature predictor)")
    tr.add_argument("--data", help="recording file (HDF5) written by 'p3 record'")
    tr.add_argument(
        "--recording",
        choices=KINDS,
        help="record one first in the simulated head world: self-motion (the self-motion "
        "predictor, track's self_motion/) or object (the feature predictor, track's feature/)",
    )
    tr.add_argument("--out", required=True, help="model directory to write")
    tr.add_argument("--scale", choices=SCALES, default="quick", help=R.SCALE_HELP)
    tr.add_argument(
        "--epochs",
        type=int,
        default=None,
        help=f"BPTT epochs, 1..{C.MAX_EPOCHS} (default: the recipe's; self-motion quick 3000, "
        "paper 6000; object quick 800, paper 3000)",
    )
    C.add_seed(tr, "seed of the recording and the weight initialisation")
    C.add_device(tr)
    C.add_force(tr)
    tr.add_argument(
        "--closed-loop",
        type=C.float_in(0.0, 1.0),
        default=None,
        help="closed-loop ratio in [0, 1] (default: 1 for self-motion, 0 for object)",
    )
    tr.set_defaults(handler=_cmd_train)

    p3 = commands.add_parser("p3", help="P3: the NAO head's predictive action selector")
    sub = p3.add_subparsers(dest="p3_command", metavar="COMMAND", required=True)
    rec = sub.add_parser("record", help="record training sequences in the head world")
    rec.add_argument(
        "kind",
        choices=KINDS,
        metavar="KIND",
        help="self-motion: the head's own movements (P3 §II-C.1); object: a moving cup (§II-C.2)",
    )
    rec.add_argument("--out", required=True, help="HDF5 file to write")
    rec.add_argument(
        "--scale",
        choices=SCALES,
        default="quick",
        help="recording size of the recipe (object: tiny 10, quick and paper 46 sequences)",
    )
    C.add_seed(rec, "seed of the recording")
    C.add_force(rec)
    rec.set_defaults(handler=_cmd_record)
    tk = sub.add_parser("track", help="run the selector in closed loop with the head world")
    tk.add_argument("--models", required=True, help="directory with self_motion/ and feature/")
    tk.add_argument("--out", required=True, help="output directory (episode.npz, episode.png)")
    tk.add_argument(
        "--scenario",
        choices=("jumps", "occlusion", "switch"),
        default="jumps",
        help="jumps: the cup jumps from place to place (P3 Fig. 4, default); occlusion: it "
        "moves behind a sheet of paper (Fig. 7); switch: tracking, then evasion, then tracking "
        "again (Fig. 8)",
    )
    tk.add_argument(
        "--mode",
        choices=("predict", "literal", "stop"),
        default="predict",
        help="predict: the selector with self-motion compensation (default); literal: P3's "
        "selector as written, without it; stop: the head stops when the cup is lost",
    )
    C.add_seed(tk, "seed of the cup's motion and the world")
    C.add_device(tk)
    C.add_force(tk)
    tk.add_argument("--json", action="store_true", help="print one JSON object")
    tk.set_defaults(handler=_cmd_track)

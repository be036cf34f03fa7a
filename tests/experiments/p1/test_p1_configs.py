"""P1's experiment layout (issue 14): one frozen config per experiment, measure / figures /
result, and the per-scale values the configs took over from the modules' old dicts.

The pinned values below are the sizes the experiments ran with before the configs existed; a
config that drifts from them changes numbers (and cache keys) at that scale, which a refactor
must not do.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect

import numpy as np
import pytest

import anticipation.experiments.p1 as p1
from anticipation.errors import ConfigError
from anticipation.experiments.base import ExperimentResult, Figure
from anticipation.experiments.p1._config import P1Config
from anticipation.scales import SCALES

MODULES = (
    "chains",
    "denoiser_units",
    "fig7",
    "fig10",
    "fig13",
    "fig14",
    "fig15",
    "fig16",
    "onestep",
    "validation",
)
"""Every public P1 module with an experiment of its own (``variants`` only registers twins)."""


def _config_class(module):
    found = [
        obj
        for obj in vars(module).values()
        if inspect.isclass(obj) and issubclass(obj, P1Config) and obj is not P1Config
    ]
    assert len(found) == 1, f"{module.__name__}: one P1Config subclass, found {found}"
    return found[0]


@pytest.mark.parametrize("name", MODULES)
def test_every_experiment_has_a_frozen_config_and_the_three_steps(name):
    module = importlib.import_module(f"anticipation.experiments.p1.{name}")
    cls = _config_class(module)
    for scale in SCALES:
        cfg = cls.for_scale(scale)
        assert cfg.scale == scale
        hash(cfg)  # a value: frozen and hashable (no lists or dicts)
        with pytest.raises(dataclasses.FrozenInstanceError):
            cfg.scale = "other"  # type: ignore[misc]
        assert cfg.to_json()["scale"] == scale
    for step, params in (
        ("measure", ["ctx", "cfg"]),
        ("figures", ["ctx", "cfg", "measured"]),
        ("result", ["cfg", "measured", "figures"]),
        ("run", ["ctx"]),
    ):
        assert list(inspect.signature(getattr(module, step)).parameters) == params
    assert module.EXPERIMENT.run is module.run


def test_fig7_config_refuses_a_protocol_its_targets_cannot_read():
    from anticipation.experiments.p1.fig7 import Fig7Config

    with pytest.raises(ConfigError, match=r"Fig7Config.qs \(0, 1\): must contain 5"):
        Fig7Config(qs=(0, 1))
    with pytest.raises(ConfigError, match=r"Fig7Config.steps 8: allowed >= 10"):
        dataclasses.replace(Fig7Config.for_scale("tiny"), steps=8)


def test_a_bad_scale_names_the_config_and_the_choices():
    from anticipation.experiments.p1.fig14 import Fig14Config

    with pytest.raises(ConfigError, match=r"Fig14Config: scale 'huge'; allowed: one of"):
        Fig14Config.for_scale("huge")


# what the modules' per-scale dicts held before the configs (scale -> values)
PINNED = {
    ("fig7", "starts"): {"tiny": 2, "quick": 8, "paper": 16},
    ("chains", "starts"): {"tiny": 2, "quick": 6, "paper": 16},
    ("chains", "command_stride"): {"tiny": 8, "quick": 1, "paper": 1},
    ("fig10", "step_cap"): {"tiny": 15, "quick": 60, "paper": 60},
    ("fig13", "step_cap"): {"tiny": 30, "quick": 200, "paper": 200},
    ("fig14", "steps"): {"tiny": 8, "quick": 30, "paper": 30},
    ("fig14", "starts"): {"tiny": 2, "quick": 16, "paper": 32},
    ("fig14", "qs"): {
        "tiny": (1, 5, 20),
        "quick": (1, 5, 20, 40),
        "paper": (1, 2, 3, 5, 8, 12, 20, 40),
    },
    ("fig14", "denoiser_runs"): {"tiny": 1, "quick": 1, "paper": None},
    ("fig15", "qs"): {
        "tiny": (0, 5),
        "quick": (0, 1, 2, 3, 4, 5, 20),
        "paper": (0, 1, 2, 3, 4, 5, 8, 12, 20),
    },
    ("fig15", "denoiser_runs"): {"tiny": 1, "quick": 1, "paper": None},
    ("fig15", "step_cap"): {"tiny": 30, "quick": 200, "paper": 200},
    ("fig16", "depths"): {
        "tiny": (1, 2, 3),
        "quick": (2, 4, 6, 8, 9, 10, 11, 12, 13, 14),
        "paper": (2, 4, 6, 8, 9, 10, 11, 12, 13, 14),
    },
    ("fig16", "runs"): {"tiny": 1, "quick": 1, "paper": None},
    ("fig16", "compare_depth"): {"tiny": 2, "quick": 4, "paper": 10},
    ("fig16", "compare_setups"): {"tiny": 2, "quick": 4, "paper": 16},
    ("validation", "step_cap"): {"tiny": 20, "quick": 200, "paper": 200},
}


@pytest.mark.parametrize(("name", "field"), sorted(PINNED))
def test_configs_keep_the_sizes_of_every_scale(name, field):
    cls = _config_class(importlib.import_module(f"anticipation.experiments.p1.{name}"))
    assert {s: getattr(cls.for_scale(s), field) for s in SCALES} == PINNED[name, field]


def test_the_package_exports_what_the_command_line_needs():
    from anticipation.experiments.p1 import _drawings, _pipeline

    assert sorted(p1.__all__) == sorted(
        ["DENOISER_SIZES", "FORWARD_RECIPES", "annotate", "gif_bytes", "save_gif"]
    )
    assert p1.FORWARD_RECIPES is _pipeline.FORWARD_RECIPES
    assert p1.FORWARD_RECIPES["p1"] is _pipeline.FORWARD_SIZES
    assert p1.DENOISER_SIZES is _pipeline.DENOISER_SIZES
    assert p1.save_gif is _drawings.save_gif and p1.annotate is _drawings.annotate


# ----------------------------------------------------------------------- targets on made-up data
def _fig14_measured(rates: dict[int, float]) -> dict:
    """Made-up Fig. 14 measurements: one run per q, ``rates[q]`` emerged blobs per step."""
    truth = np.zeros((1, 3, 40, 40), dtype=np.float32)
    truth[:, :, 5:8, 5:8] = 1.0
    qs = sorted(rates)
    per_q = {q: [{"events": [(0, 1, 1.0, 1.0)] * int(2 * rates[q])}] for q in qs}
    counts = ("emerged", "emerged_near", "spurious", "blobs")
    summary = {
        k: {s: [rates[q] if k == "emerged" else 0.0 for q in qs] for s in ("mean", "min", "max")}
        for k in counts
    }
    return {"truth": truth, "qs": qs, "per_q": per_q, "summary": summary}


def test_fig14_result_on_made_up_rates():
    from anticipation.experiments.p1 import fig14

    cfg = fig14.Fig14Config.for_scale("quick")
    res = fig14.result(cfg, _fig14_measured({1: 0.1, 5: 0.2, 20: 0.3, 40: 1.5}), [])
    assert isinstance(res, ExperimentResult)
    (target,) = res.targets
    assert target.meets and target.measured["per step"]["q=40"] == 1.5
    assert target.measured["in total"] == {"q=1": 0, "q=5": 0, "q=20": 0, "q=40": 3}
    assert res.values["q"] == [1, 5, 20, 40] and res.values["true_blobs_per_image"] == 1.0
    assert "scale quick" in res.notes
    # the largest q no higher than one in 1..5: not met
    assert not fig14.result(cfg, _fig14_measured({1: 0.1, 5: 0.9, 40: 0.9}), []).targets[0].meets
    # no q in 1..5 measured: not met
    assert not fig14.result(cfg, _fig14_measured({20: 0.1, 40: 0.9}), []).targets[0].meets


def test_fig13_result_on_made_up_verdicts():
    from anticipation.experiments.p1 import fig13
    from anticipation.experiments.p1._deadends import score, verdict_summary
    from anticipation.experiments.p1._judgments import SceneImages, TrainingRun

    labels = ["dead_end", "passage"] * 8
    images = np.zeros((16, 40, 40), dtype=np.float32)
    images[::2, 5, 5:9] = 1.0  # the dead ends differ from the passages: no twins
    scenes = SceneImages(
        [f"s{k}" for k in range(16)], images, labels, np.full(16, np.nan), (20, 20)
    )
    runs = [TrainingRun(f"F1D{j}", "f", "d") for j in (1, 2)]
    verdicts = [labels, labels[:-1] + [None]]  # run 2 leaves the last set-up undecided
    outs = [{"verdicts": v, "steps": [3] * 16, "wall_s": 0.5} for v in verdicts]
    errors = [score(v, labels) for v in verdicts]
    measured = {
        "scenes": scenes,
        "runs": runs,
        "outs": outs,
        "steps": np.full((2, 16), 3),
        "errors": errors,
        "n_wrong": np.array([len(e["dead_end"]) + len(e["passage"]) for e in errors]),
        "forward_alone": verdict_summary(
            [TrainingRun("F1", "f", None)], [{"verdicts": labels[::-1], "steps": [2] * 16}], labels
        ),
        "novelty_gate": verdict_summary(
            [TrainingRun(f"F1D{j}g", "f", "d", novelty_quantile=0.99) for j in (1, 2)],
            [{"verdicts": labels, "steps": [3] * 16}] * 2,
            labels,
        )
        | {"novelty_quantile": 0.99},
    }
    figs = [Figure("figures/x.png", "x")]
    res = fig13.result(fig13.Fig13Config.for_scale("quick"), measured, figs)
    alone = res.values["forward_alone"]  # beside the target: every set-up judged the other way
    assert alone["errors_per_run"] == [16] and alone["runs_all_correct"] == 0
    assert alone["steps_total_per_run"] == [32] and "runs all correct 0 of 1" in res.notes
    assert res.values["errors_per_run"] == [0, 1] and res.values["runs_all_correct"] == 1
    assert res.values["misclassified"]["F1D2"] == {
        "dead_end": [],
        "passage": [16],
        "undecided": [16],
    }
    assert res.values["steps_total"] == {"mean": 48.0, "min": 48, "max": 48, "per_run": [48, 48]}
    assert not res.targets[0].meets  # 1 of 2 runs all right; quick scale needs 2 of 2
    assert res.targets[1].meets  # the gated runs: 2 of 2 all right, a target of its own
    assert res.targets[1].measured == {"runs all correct": 2, "runs": 2}
    assert [
        r["F1D1g verdict"] for r in res.tables["classification per setup and training run"]
    ] == labels
    assert res.figures == figs and "step cap 200" in res.notes
    assert res.values["indistinguishable_pairs"] == []


def test_gated_runs_need_a_quantile_chosen_for_the_forward_model(tmp_path):
    from anticipation.errors import ConfigError
    from anticipation.experiments.context import RunContext
    from anticipation.experiments.p1._runs import NOVELTY_QUANTILE, TrainingRun, gated_runs

    runs = [TrainingRun("F1D1", "f", "d", 0.01), TrainingRun("F1", "f", None)]
    ctx = RunContext(tmp_path, scale="tiny", progress=False)
    (gated,) = gated_runs(ctx, runs)  # the run without denoiser has nothing to gate
    assert gated.label == "F1D1g" and gated.novelty_quantile == NOVELTY_QUANTILE["p1"]
    assert gated.prediction_noise == 0.01 and runs[0].novelty_quantile is None
    ctx.forward_model = "transport"
    assert gated_runs(ctx, runs)[0].novelty_quantile == NOVELTY_QUANTILE["transport"]
    object.__setattr__(ctx, "forward_model", "mine")  # a forward model of one's own
    with pytest.raises(ConfigError, match="no quantile for forward model 'mine'"):
        gated_runs(ctx, runs)

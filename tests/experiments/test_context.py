"""The run context: its keys and seeds are pinned, its options validated in one message form."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from anticipation.errors import ConfigError
from anticipation.experiments import base, context
from anticipation.experiments.context import (
    RunContext,
    check_flag,
    check_scale,
    check_seed,
    config_error,
    derive_seed,
    stable_hash,
)

# ------------------------------------------------------------------------- pinned values
# Computed with the code before the split of experiments/base.py (issue 14): a change here
# would silently invalidate every cached artifact, or change every seeded number.


def test_artifact_keys_are_those_of_existing_caches(tmp_path, monkeypatch):
    monkeypatch.setattr(context, "__version__", "0.0-pinned")
    ctx = RunContext(out_dir=tmp_path, scale="tiny", seed=3)
    upstream = ctx.cache_dir / "p1-dataset-abc"
    upstream.mkdir(parents=True)
    params = {"data": upstream, "n": 5, "lr": 0.1, "model": "p1", "v": 2}
    assert ctx.artifact_key("p1-forward", params) == "e46c3add4b2aad75"
    assert RunContext(out_dir=tmp_path).artifact_key("p2-data", {}) == "b8eb1c09e8bd640d"


def test_hashes_and_seeds_are_pinned():
    assert stable_hash({"a": [1, 2.5, None], "b": float("nan")}) == "4283e2ebf91b166f"
    assert derive_seed(7, "p1.fig13", 2) == 7234458693319050190
    assert RunContext(out_dir="unused", seed=7).seed_for("p1.fig13", 2) == 7234458693319050190


def test_base_re_exports_the_context():
    for name in context.__all__:
        assert getattr(base, name) is getattr(context, name), name
    assert base.RunContext is RunContext and base._relative_paths is context._relative_paths


# ---------------------------------------------------------------------------- validation


def test_config_error_has_the_one_message_form():
    error = config_error("RunContext", "seed", -1, "an integer >= 0")
    assert isinstance(error, ConfigError)
    assert str(error) == "RunContext: seed -1; allowed: an integer >= 0"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"scale": "huge"}, "RunContext: scale 'huge'; allowed: one of ('tiny', 'quick', 'paper')"),
        ({"scale": None}, "RunContext: scale None; allowed: one of ('tiny', 'quick', 'paper')"),
        ({"seed": -1}, "RunContext: seed -1; allowed: an integer >= 0"),
        ({"seed": 1.5}, "RunContext: seed 1.5; allowed: an integer >= 0"),
        ({"seed": True}, "RunContext: seed True; allowed: an integer >= 0"),
        ({"progress": "yes"}, "RunContext: progress 'yes'; allowed: None, True or False"),
        ({"forward_model": "mlp"}, "RunContext: forward_model 'mlp'; allowed: one of ('p1', "),
        ({"out_dir": None}, "RunContext: out_dir None; allowed: a path (str or os.PathLike)"),
        ({"cache_dir": 3}, "RunContext: cache_dir 3; allowed: a path (str or os.PathLike)"),
    ],
)
def test_bad_context_options(tmp_path, kwargs, message):
    options = {"out_dir": tmp_path, **kwargs}
    with pytest.raises(ConfigError) as info:
        RunContext(**options)
    assert str(info.value).startswith(message)


def test_good_context_options(tmp_path):
    ctx = RunContext(tmp_path, scale="paper", seed=np.int64(5), progress=False)
    assert ctx.seed == 5 and type(ctx.seed) is int  # numpy integers are accepted as ints
    assert RunContext(tmp_path, seed=np.int64(5)).artifact_key("s", {}) == RunContext(
        tmp_path, seed=5
    ).artifact_key("s", {})
    assert RunContext(str(tmp_path), forward_model="transport").figure_path("a.png")[1] == (
        str(Path("figures") / "transport-a.png")
    )
    assert RunContext(tmp_path, cache_dir=tmp_path / "c").cache_dir == tmp_path / "c"


def test_checks_return_what_they_accept():
    assert check_scale("f", "tiny") == "tiny"
    assert check_seed("f", 0) == 0
    assert check_flag("f", "rerun", False) is False
    assert check_flag("f", "progress", None, optional=True) is None
    with pytest.raises(ConfigError, match=r"^f: rerun None; allowed: True or False$"):
        check_flag("f", "rerun", None)

"""The per-experiment config contract: one frozen record per scale, bad scales named."""

from __future__ import annotations

import dataclasses

import pytest

from anticipation.errors import ConfigError
from anticipation.experiments.config import ExperimentConfig
from anticipation.scales import SCALES


@dataclasses.dataclass(frozen=True)
class _Demo(ExperimentConfig):
    steps: int = 3
    qs: tuple[int, ...] = (1, 2)

    PER_SCALE = {"tiny": {"steps": 1}, "quick": {}, "paper": {"steps": 265, "qs": (0, 5)}}


def test_for_scale_fills_defaults_and_is_frozen():
    tiny, quick, paper = (_Demo.for_scale(s) for s in SCALES)
    assert (tiny.steps, quick.steps, paper.steps) == (1, 3, 265)
    assert paper.qs == (0, 5) and quick.qs == (1, 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tiny.steps = 2  # type: ignore[misc]
    assert hash(paper) == hash(_Demo.for_scale("paper"))


def test_unknown_or_missing_scale_names_the_config_and_the_choices():
    with pytest.raises(ConfigError, match=r"_Demo: scale 'huge'.*tiny"):
        _Demo.for_scale("huge")

    @dataclasses.dataclass(frozen=True)
    class Partial(ExperimentConfig):
        PER_SCALE = {"tiny": {}}

    with pytest.raises(ConfigError, match=r"Partial.PER_SCALE has no entry for scale 'paper'"):
        Partial.for_scale("paper")


def test_to_json_lists_the_fields():
    assert _Demo.for_scale("paper").to_json() == {"steps": 265, "qs": [0, 5]}

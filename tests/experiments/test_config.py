"""The per-experiment config contract: one frozen record per scale, bad scales named."""

from __future__ import annotations

import dataclasses

import pytest

from anticipation._estimator import Interval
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


@dataclasses.dataclass(frozen=True)
class _Typed(ExperimentConfig):
    steps: int = 3
    rate: float = 0.5
    name: str = "a"
    on: bool = True
    cap: int | None = None
    qs: tuple[int, ...] = (1, 2)
    band: tuple[float, float] = (0.5, 1.5)
    positive: int = 1

    CONSTRAINTS = {"positive": [Interval(int, 1, None)]}
    PER_SCALE = {"tiny": {}, "quick": {}, "paper": {}}


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("steps", 2.5, "'steps' parameter of _Typed must be an int in"),
        ("steps", True, "'steps' parameter of _Typed must be an int in"),
        ("rate", float("nan"), "'rate' parameter of _Typed must be a float in"),
        ("name", 3, "'name' parameter of _Typed must be an instance of str"),
        ("on", 1, "'on' parameter of _Typed must be an instance of bool"),
        ("cap", "10", "'cap' parameter of _Typed must be an int in .* or one of None"),
        ("qs", [1, 2], "'qs' parameter of _Typed must be a tuple of items each an int"),
        ("qs", (1, 2.5), "'qs' parameter of _Typed must be a tuple"),
        ("band", (0.5,), "'band' parameter of _Typed must be a tuple of 2 items"),
        ("positive", 0, r"'positive' parameter of _Typed must be an int in \[1, inf\)"),
    ],
)
def test_fields_are_checked_against_their_constraints_in_the_estimators_form(field, value, message):
    good = _Typed.for_scale("quick")
    assert dataclasses.replace(good, cap=7, rate=2).cap == 7  # an int is a float here
    with pytest.raises(ConfigError, match=message) as info:
        dataclasses.replace(good, **{field: value})
    assert str(info.value).endswith(f"Got {value!r} instead.")


def test_every_shipped_config_of_every_scale_passes_its_constraints():
    import importlib
    import pkgutil

    import anticipation.experiments as E

    for mod in pkgutil.walk_packages(E.__path__, "anticipation.experiments."):
        importlib.import_module(mod.name)

    def subclasses(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from subclasses(sub)

    shipped = {c for c in subclasses(ExperimentConfig) if c.__module__.startswith("anticipation.")}
    assert len(shipped) >= 20
    for cls in shipped:
        assert set(cls.field_constraints()) == {f.name for f in dataclasses.fields(cls) if f.init}
        for scale in cls.PER_SCALE:
            cls.for_scale(scale)  # raises ConfigError on a value outside its field's constraints

import json

import numpy as np
import pytest
import torch

from anticipation._atomic import atomic_path, write_text_atomic
from anticipation._estimator import Estimator, Interval, Options
from anticipation._seeding import resolve_rng, torch_generator
from anticipation.cli import build_parser, main
from anticipation.errors import ConfigError, ModelFileError, NotFittedError
from anticipation.models.io import load_model_dir, save_model_dir


def test_atomic_write_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []
    write_text_atomic(target, "whole")
    assert target.read_text() == "whole"


def test_resolve_rng_is_reproducible():
    a = resolve_rng(3).random(4)
    b = resolve_rng(3).random(4)
    np.testing.assert_array_equal(a, b)
    g = np.random.default_rng(1)
    assert resolve_rng(g) is g
    t1 = torch.rand(3, generator=torch_generator(5))
    t2 = torch.rand(3, generator=torch_generator(5))
    assert torch.equal(t1, t2)
    with pytest.raises(TypeError):
        resolve_rng("seven")


class _Toy(Estimator):
    _parameter_constraints = {"tol": [Interval(float, 0, None)], "mode": [Options(("a", "b"))]}

    def __init__(self, tol=1e-3, mode="a"):
        self.tol = tol
        self.mode = mode

    def fit(self):
        self._validate_params()
        self.value_ = 1.0
        return self

    def predict(self):
        self._check_is_fitted()
        return self.value_


def test_estimator_contract_messages():
    with pytest.raises(
        ConfigError,
        match=r"The 'tol' parameter of _Toy must be a float in "
        r"\[0, inf\)\. Got -1\.0 instead\.",
    ):
        _Toy(tol=-1.0).fit()
    with pytest.raises(ConfigError, match="one of 'a', 'b'"):
        _Toy(mode="c").fit()
    with pytest.raises(NotFittedError):
        _Toy().predict()
    assert _Toy().fit().predict() == 1.0
    assert _Toy(tol=0.5).get_params() == {"tol": 0.5, "mode": "a"}


def test_model_dir_round_trip_and_rejections(tmp_path):
    w = {"w": torch.arange(6, dtype=torch.float32).reshape(2, 3), "b": np.zeros(3, np.float32)}
    d = save_model_dir(tmp_path / "m", "toy", w, {"h": 15}, seed=1, data_hash="abc")
    tensors, manifest = load_model_dir(d, "toy")
    assert torch.equal(tensors["w"], w["w"])
    assert manifest["hyperparameters"] == {"h": 15}
    with pytest.raises(ModelFileError, match="field 'kind'"):
        load_model_dir(d, "other")
    raw = bytearray((d / "weights.safetensors").read_bytes())
    raw[-1] ^= 0xFF
    (d / "weights.safetensors").write_bytes(bytes(raw))
    with pytest.raises(ModelFileError, match="checksum"):
        load_model_dir(d, "toy")
    (d / "manifest.json").write_text("{not json")
    with pytest.raises(ModelFileError, match="not valid JSON"):
        load_model_dir(d, "toy")
    m2 = save_model_dir(tmp_path / "m2", "toy", w, {})
    man = json.loads((m2 / "manifest.json").read_text())
    man["format_version"] = 99
    (m2 / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ModelFileError, match="format_version"):
        load_model_dir(m2, "toy")


def test_cli_parser_builds_and_version(capsys):
    parser = build_parser()
    assert parser.prog == "anticipation"
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert "anticipation" in capsys.readouterr().out

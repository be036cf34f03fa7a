"""Edited, corrupt and hostile model directories: each a clear ModelFileError (issue 20).

The probes: ``weights_sha256`` deleted (the check silently turned off), NaN/Inf weights that
loaded and judged, manifest fields of the wrong type (``AttributeError``), missing tensors
(``KeyError``), unreadable files (``PermissionError``), a ``denoiser`` that is a file (silently
ignored), broken safetensors headers. Plus a fuzz property: a randomly edited manifest is a
ModelFileError or a valid model, never another exception.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from safetensors.torch import save_file

from anticipation.errors import ModelFileError
from anticipation.models import io as model_io
from anticipation.models.io import (
    load_model_dir,
    manifest_kind,
    optional_model_dir,
    save_model_dir,
)
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.models.registry import load_forward_model
from anticipation.models.sector_mlp import SectorForwardModel


@pytest.fixture(scope="module")
def sector_dir(tmp_path_factory):
    rng = np.random.default_rng(0)
    sensors = rng.uniform(40.0, 80.0, (40, 10))
    commands = rng.choice(np.arange(-60.0, 61.0, 20.0), (40, 2))
    model = SectorForwardModel(epochs=5, seed=3).fit((sensors, commands, sensors + 1.0))
    return model.save(tmp_path_factory.mktemp("models") / "sector")


@pytest.fixture
def sector(sector_dir, tmp_path):
    """A fresh copy of a valid sector model directory."""
    out = tmp_path / "sector"
    out.mkdir()
    for name in (model_io.MANIFEST, model_io.WEIGHTS):
        (out / name).write_bytes((sector_dir / name).read_bytes())
    return out


def edit_manifest(path, change):
    man = json.loads((path / "manifest.json").read_text())
    change(man)
    (path / "manifest.json").write_text(json.dumps(man))


def rewrite_weights(path, tensors):
    """Replace the weights and make the manifest agree, as a deliberate tamperer would."""
    save_file(tensors, str(path / model_io.WEIGHTS))
    digest = hashlib.sha256((path / model_io.WEIGHTS).read_bytes()).hexdigest()

    def agree(man):
        man["weights_sha256"] = digest
        man["tensors"] = {
            k: {"shape": list(v.shape), "dtype": str(v.dtype)} for k, v in tensors.items()
        }

    edit_manifest(path, agree)


def test_a_valid_directory_loads(sector):
    assert isinstance(SectorForwardModel.load(sector), SectorForwardModel)


def test_weights_sha256_is_mandatory(sector):
    edit_manifest(sector, lambda m: m.pop("weights_sha256"))
    with pytest.raises(ModelFileError, match=r"field 'weights_sha256' is missing; it is mandatory"):
        SectorForwardModel.load(sector)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_weights_are_refused(sector, bad):
    tensors, _ = load_model_dir(sector, "sector_mlp")
    tensors = {k: v.clone() for k, v in tensors.items()}
    tensors["w1"][0, 0] = bad
    rewrite_weights(sector, tensors)
    with pytest.raises(ModelFileError, match=r"tensor 'w1' holds 1 NaN or Inf value\(s\)"):
        SectorForwardModel.load(sector)


WRONG_TYPES = [
    ("seed", "x", r"field 'seed' is a str \('x'\); expected an int or null"),
    ("hyperparameters", [1], r"field 'hyperparameters' is a list \(\[1\]\); expected an object"),
    ("extra", "n", r"field 'extra' is a str \('n'\); expected an object"),
    ("tensors", 3, r"field 'tensors' is an int \(3\); expected an object"),
    ("data_hash", 5, r"field 'data_hash' is an int \(5\); expected a str or null"),
    ("library_version", None, r"field 'library_version' is null \(None\); expected a str"),
    ("weights_sha256", "abc", r"field 'weights_sha256' is 'abc'; expected 64 lowercase hex"),
    ("format_version", "1", r"field 'format_version' is '1'; this library reads 1"),
    ("format_version", True, r"field 'format_version' is 'True'; this library reads 1"),
    ("kind", ["sector_mlp"], r"field 'kind' is \"\['sector_mlp'\]\", expected 'sector_mlp'"),
]


@pytest.mark.parametrize(("name", "value", "message"), WRONG_TYPES, ids=[w[0] for w in WRONG_TYPES])
def test_manifest_fields_of_the_wrong_type(sector, name, value, message):
    edit_manifest(sector, lambda m: m.__setitem__(name, value))
    with pytest.raises(ModelFileError, match=message):
        SectorForwardModel.load(sector)


def test_nested_manifest_fields_of_the_wrong_type(sector):
    edit_manifest(sector, lambda m: m["tensors"]["w1"].__setitem__("shape", "15x12"))
    with pytest.raises(ModelFileError, match=r"field 'tensors.w1.shape' is a str"):
        SectorForwardModel.load(sector)
    edit_manifest(sector, lambda m: m["tensors"]["w1"].__setitem__("shape", [15, 12]))
    edit_manifest(sector, lambda m: m["extra"].__setitem__("n_patterns", "40"))
    with pytest.raises(ModelFileError, match=r"field 'extra.n_patterns' is a str \('40'\)"):
        SectorForwardModel.load(sector)
    edit_manifest(sector, lambda m: m.__setitem__("extra", {}))
    with pytest.raises(ModelFileError, match=r"field 'extra.n_patterns' is missing"):
        SectorForwardModel.load(sector)
    (sector / "manifest.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ModelFileError, match=r"JSON nested too deeply"):
        manifest_kind(sector)


def test_missing_tensors_are_named(tmp_path):
    w = {"active": np.ones((40, 40), bool), "constant": np.zeros((40, 40), np.float32)}
    path = save_model_dir(tmp_path / "p", "pixel_mlp", w, PixelForwardModel().get_params())
    with pytest.raises(ModelFileError, match=r"tensor\(s\) \['bias_in', 'bias_out', 'weights_in'"):
        PixelForwardModel.load(path)
    with pytest.raises(ModelFileError, match=r"tensor\(s\) \['bias_in', .* missing"):
        load_forward_model(path)
    ck = {"param.0": torch.zeros(2), "best.0": torch.zeros(2), "rprop.delta.0": torch.zeros(2)}
    path = save_model_dir(tmp_path / "c", "rprop_checkpoint", ck, {}, extra={})
    with pytest.raises(ModelFileError, match=r"field 'extra.epoch' is missing"):
        load_model_dir(path, "rprop_checkpoint")
    extra = {"epoch": 1, "best_loss": None, "history": {}}
    path = save_model_dir(tmp_path / "c", "rprop_checkpoint", ck, {}, extra=extra)
    with pytest.raises(ModelFileError, match=r"field 'extra.history.train_loss' is missing"):
        load_model_dir(path, "rprop_checkpoint")
    extra["history"] = {"train_loss": [], "held_out_epochs": [], "held_out_loss": [],
                        "best_epoch": 0, "stopped_early": False}  # fmt: skip
    path = save_model_dir(tmp_path / "c", "rprop_checkpoint", ck, {}, extra=extra)
    with pytest.raises(ModelFileError, match=r"\['rprop.prev_grad.0', 'rprop.prev_update.0'\]"):
        load_model_dir(path, "rprop_checkpoint")


def test_unreadable_files_are_model_file_errors(sector, monkeypatch):
    real_open = open

    def deny(path, *args, **kwargs):
        if str(path).endswith(model_io.WEIGHTS):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(model_io, "open", deny, raising=False)
    with pytest.raises(ModelFileError, match=r"weights.safetensors: cannot be read \(Permission"):
        SectorForwardModel.load(sector)
    monkeypatch.undo()
    if os.geteuid() != 0:  # root reads anything; elsewhere try the real thing too
        (sector / "manifest.json").chmod(0)
        with pytest.raises(ModelFileError, match=r"manifest.json: cannot be read"):
            SectorForwardModel.load(sector)


def test_a_part_that_is_a_file_is_refused(tmp_path, sector):
    root = tmp_path / "models"
    root.mkdir()
    assert optional_model_dir(root, "denoiser") is None
    (root / "denoiser").write_text("not a directory")
    with pytest.raises(ModelFileError, match=r"denoiser: expected a model directory .* a file"):
        optional_model_dir(root, "denoiser")
    (root / "denoiser").unlink()
    (root / "denoiser").symlink_to(tmp_path / "nowhere")
    with pytest.raises(ModelFileError, match=r"found a dangling link"):
        optional_model_dir(root, "denoiser")
    assert optional_model_dir(sector.parent, "sector") == sector
    with pytest.raises(ModelFileError, match=r"is a file; expected a model directory"):
        SectorForwardModel.load(sector / "manifest.json")


HEADERS = [
    struct.pack("<Q", 2**40) + b"{}",  # declared header far beyond the file
    struct.pack("<Q", 5) + b"{nope",  # not JSON
    struct.pack("<Q", 60) + b'{"w1": {"dtype": "F32", "shape": [9, 9], "data_offsets": [0, 8]}}',
    b"\x00\x00",  # shorter than the length prefix
]


@pytest.mark.parametrize("raw", HEADERS, ids=range(len(HEADERS)))
def test_broken_safetensors_headers(sector, raw):
    (sector / model_io.WEIGHTS).write_bytes(raw)
    digest = hashlib.sha256(raw).hexdigest()
    edit_manifest(sector, lambda m: m.__setitem__("weights_sha256", digest))
    with pytest.raises(ModelFileError, match=r"not a readable safetensors file"):
        SectorForwardModel.load(sector)


# ------------------------------------------------------------------- fuzz
_JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 50) | st.floats() | st.text(max_size=6),
    lambda kids: (
        st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=4), kids, max_size=3)
    ),
    max_leaves=6,
)
_KEYS = st.sampled_from(
    [
        ("format_version",), ("kind",), ("seed",), ("data_hash",), ("tensors",), ("extra",),
        ("weights_sha256",), ("hyperparameters",), ("hyperparameters", "n_hidden"),
        ("hyperparameters", "epochs"), ("hyperparameters", "bogus"), ("extra", "n_patterns"),
        ("tensors", "w1"), ("tensors", "w1", "shape"), ("tensors", "b1", "dtype"),
    ]
)  # fmt: skip


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(edits=st.lists(st.tuples(_KEYS, _JSON, st.booleans()), min_size=1, max_size=3))
def test_fuzz_edited_manifests_are_model_file_errors_or_valid(sector_dir, tmp_path, edits):
    path = tmp_path / "fuzz"
    path.mkdir(exist_ok=True)
    (path / model_io.WEIGHTS).write_bytes((sector_dir / model_io.WEIGHTS).read_bytes())
    man = json.loads((sector_dir / model_io.MANIFEST).read_text())
    for keys, value, delete in edits:
        node = man
        for k in keys[:-1]:
            node = node.get(k) if isinstance(node, dict) else None
        if isinstance(node, dict):
            if delete:
                node.pop(keys[-1], None)
            else:
                node[keys[-1]] = value
    (path / model_io.MANIFEST).write_text(json.dumps(man))
    try:
        if man.get("kind") == "sector_mlp":
            model = SectorForwardModel.load(path)
        else:  # any other kind (or none): the registry must refuse it clearly
            model = load_forward_model(path)
    except ModelFileError as exc:
        assert str(path) in str(exc) and len(str(exc)) < 1000
    else:
        assert isinstance(model, SectorForwardModel)
        model.predict(np.full((1, 10), 50.0), np.zeros((1, 2)))

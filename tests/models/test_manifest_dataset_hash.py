"""A model trained by ``train forward`` or ``train denoiser`` names its dataset (issue 18).

The manifest's ``data`` field is ``{file, content_hash}``, the hash being the dataset file's root
attribute ``content_hash``; retraining on another file (``--force``) names the new one. ``train
sector`` is covered in ``tests/explore/test_dataset_conventions.py``. Tiny scale, a few epochs.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from _p1_synthetic import make_dataset
from anticipation.cli import main
from anticipation.explore.dataset import Dataset, new_metadata, save_dataset


def retina_dataset(seed: int) -> Dataset:
    """A small P1-like dataset (the synthetic top-view world) as a library ``Dataset``."""
    syn = make_dataset(np.random.default_rng(seed), n_sequences=5, steps=3)
    step = np.zeros(syn.n_patterns, dtype=np.int64)
    for s in np.unique(syn.sequence):
        moving = np.flatnonzero((syn.sequence == s) & (syn.src != syn.dst))
        step[moving] = np.arange(1, len(moving) + 1)
    return Dataset(
        frames=syn.frames,
        frame_pose=np.full((len(syn.frames), 3), np.nan),
        src=syn.src,
        dst=syn.dst,
        commands=syn.commands,
        executed=syn.commands.copy(),
        sequence=syn.sequence,
        step=step,
        metadata=new_metadata("p1", seed),
    )


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("data")
    out = {
        name: save_dataset(retina_dataset(seed), root / f"{name}.h5")
        for name, seed in (("first", 1), ("second", 2))
    }
    hashes = {name: _file_hash(path) for name, path in out.items()}
    assert hashes["first"] != hashes["second"]
    return out


def _file_hash(path: Path) -> str:
    with h5py.File(path, "r") as f:
        return str(f.attrs["content_hash"])


def _data_field(model_dir: Path) -> dict:
    return json.loads((model_dir / "manifest.json").read_text("utf-8"))["data"]


def _train(argv: list[str], capsys) -> None:
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 0, err[-2000:]


@pytest.mark.parametrize("model", ["p1", "transport"])
def test_train_forward_names_its_dataset(files, tmp_path, capsys, model):
    from anticipation.models.registry import load_forward_model

    out = tmp_path / "forward"
    args = ["train", "forward", "--model", model, "--scale", "tiny", "--epochs", "2"]
    _train([*args, "--data", str(files["first"]), "--out", str(out)], capsys)
    assert _data_field(out) == {"file": "first.h5", "content_hash": _file_hash(files["first"])}
    assert load_forward_model(out) is not None  # the rewritten manifest still loads
    _train([*args, "--data", str(files["second"]), "--out", str(out), "--force"], capsys)
    assert _data_field(out) == {"file": "second.h5", "content_hash": _file_hash(files["second"])}


def test_train_denoiser_names_its_dataset(files, tmp_path, capsys):
    from anticipation.denoise.patches import PatchDenoiser

    out = tmp_path / "denoiser"
    args = ["train", "denoiser", "--scale", "tiny", "--max-images", "12", "--q", "2"]
    _train([*args, "--data", str(files["first"]), "--out", str(out)], capsys)
    assert _data_field(out) == {"file": "first.h5", "content_hash": _file_hash(files["first"])}
    assert PatchDenoiser.load(out) is not None
    _train([*args, "--data", str(files["second"]), "--out", str(out), "--force"], capsys)
    assert _data_field(out) == {"file": "second.h5", "content_hash": _file_hash(files["second"])}

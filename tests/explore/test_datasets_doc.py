"""docs/datasets.md's Python examples, run exactly as written on a small dataset (issue 18).

The code blocks are read from the page and executed unchanged in a directory that holds a
``dataset.h5`` written here; the test then checks what they computed against the arrays it wrote.
The xarray example is skipped, with a message, only when xarray or h5netcdf is not installed.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

from anticipation.explore.dataset import Dataset, new_metadata, save_dataset

DOC = Path(__file__).resolve().parents[2] / "docs" / "datasets.md"

# patterns 1 and 3 stand still: the xarray example's `moving` drops them
COMMANDS = np.array([[40, 40], [0, 0], [-20, 0], [0, 0], [0, 60]], dtype=np.float32)


def python_blocks() -> list[str]:
    """The page's ``python`` code blocks, in order."""
    return re.findall(r"```python\n(.*?)```", DOC.read_text("utf-8"), re.S)


def block_with(needle: str) -> str:
    (code,) = [b for b in python_blocks() if needle in b]
    return code


def run_block(code: str) -> dict:
    namespace: dict = {"__name__": "docs_datasets_md"}
    exec(compile(code, str(DOC), "exec"), namespace)
    return namespace


@pytest.fixture
def dataset(tmp_path, monkeypatch) -> Dataset:
    """``dataset.h5`` in the working directory, as the examples name it."""
    g = np.random.default_rng(5)
    n_frames = 7
    ds = Dataset(
        frames=g.random((n_frames, 40, 40), dtype=np.float32),
        frame_pose=g.normal(size=(n_frames, 3)),
        src=np.array([0, 1, 2, 4, 5], dtype=np.int64),
        dst=np.array([1, 1, 3, 4, 6], dtype=np.int64),
        commands=COMMANDS,
        executed=COMMANDS + g.normal(0, 3, size=COMMANDS.shape).astype(np.float32),
        sequence=np.array([0, 0, 1, 2, 2], dtype=np.int64),
        step=np.array([1, 0, 1, 0, 1], dtype=np.int64),
        metadata=new_metadata("p1", 11),
    )
    monkeypatch.chdir(tmp_path)
    save_dataset(ds, Path("dataset.h5"))
    return ds


def test_the_page_has_the_two_examples():
    blocks = python_blocks()
    assert len(blocks) == 2
    assert "import json, h5py" in blocks[0] and "import xarray as xr" in blocks[1]


def test_the_h5py_example_runs_as_written(dataset, capsys):
    ns = run_block(block_with("import json, h5py"))
    assert capsys.readouterr().out.split() == ["p1", "11", dataset.content_hash]
    assert ns["metadata"]["protocol"] == "p1"
    np.testing.assert_array_equal(ns["first"], dataset.frames)  # fewer than 100 frames: all
    np.testing.assert_array_equal(ns["src"], dataset.src)
    np.testing.assert_array_equal(ns["dst"], dataset.dst)
    np.testing.assert_array_equal(ns["speeds"], dataset.commands)


def test_the_xarray_example_runs_as_written(dataset):
    missing = [m for m in ("xarray", "h5netcdf") if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"{' and '.join(missing)} not installed (pip install xarray h5netcdf)")
    ns = run_block(block_with("import xarray as xr"))
    inputs, moving = ns["inputs"], ns["moving"]
    assert inputs.dims == ("pattern", "row", "column")
    np.testing.assert_array_equal(inputs.values, dataset.frames[dataset.src])
    keep = (COMMANDS != 0).any(axis=1)
    assert moving.sizes["pattern"] == keep.sum() == 3
    np.testing.assert_array_equal(moving["pattern"].values, np.flatnonzero(keep))
    np.testing.assert_array_equal(moving["commands"].values, COMMANDS[keep])
    np.testing.assert_array_equal(moving["src"].values, dataset.src[keep])
    assert ns["frames"].sizes["frame"] == len(dataset.frames)
    assert ns["patterns"]["commands"].dims == ("pattern", "wheel")

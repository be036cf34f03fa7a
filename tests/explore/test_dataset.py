"""The HDF5 dataset format: round trip, validation messages, atomic writes, splits."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from anticipation.errors import DatasetError
from anticipation.explore.dataset import (
    EVAL_GROUP,
    Dataset,
    load_dataset,
    new_metadata,
    save_dataset,
)


def make(n_frames=6, n_patterns=5, kind="retina", rgb=False, seed=0) -> Dataset:
    g = np.random.default_rng(seed)
    shape = (n_frames, 40, 40) if kind == "retina" else (n_frames, 10)
    frames = g.random(shape, dtype=np.float32) * (1.0 if kind == "retina" else 50.0)
    src = g.integers(0, n_frames, n_patterns)
    dst = g.integers(0, n_frames, n_patterns)
    return Dataset(
        frames=frames,
        frame_pose=g.normal(size=(n_frames, 3)),
        src=src.astype(np.int64),
        dst=dst.astype(np.int64),
        commands=g.choice([-60, -40, -20, 0, 20, 40, 60], size=(n_patterns, 2)).astype(np.float32),
        executed=g.normal(0, 30, size=(n_patterns, 2)).astype(np.float32),
        sequence=np.sort(g.integers(0, 3, n_patterns)).astype(np.int64),
        step=g.integers(0, 6, n_patterns).astype(np.int64),
        metadata=new_metadata("p1", 7, scenes=["a", "b"], retina={"size": 40}),
        rgb=g.integers(0, 256, (n_frames, 12, 16, 3), dtype=np.uint8) if rgb else None,
    )


def assert_same(a: Dataset, b: Dataset) -> None:
    for name in ("frames", "frame_pose", "src", "dst", "commands", "executed", "sequence", "step"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name)
    assert (a.rgb is None) == (b.rgb is None)
    if a.rgb is not None:
        np.testing.assert_array_equal(a.rgb, b.rgb)
    assert a.metadata == b.metadata


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    n_frames=st.integers(1, 9),
    n_patterns=st.integers(0, 12),
    kind=st.sampled_from(["retina", "sectors"]),
    rgb=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_round_trip(tmp_path, n_frames, n_patterns, kind, rgb, seed):
    ds = make(n_frames, n_patterns, kind, rgb, seed)
    path = save_dataset(ds, tmp_path / f"d{seed}.h5")
    back = load_dataset(path, kind=kind)
    assert_same(ds, back)
    assert back.kind == kind
    assert back.content_hash == ds.content_hash
    np.testing.assert_array_equal(back.inputs, ds.frames[ds.src])
    np.testing.assert_array_equal(back.targets, ds.frames[ds.dst])
    assert back.n_patterns == n_patterns


def test_file_layout_marks_ground_truth_as_evaluation_only(tmp_path):
    path = save_dataset(make(), tmp_path / "d.h5")
    with h5py.File(path, "r") as f:
        assert f[EVAL_GROUP].attrs["evaluation_only"]
        assert f[f"{EVAL_GROUP}/frame_pose"].attrs["evaluation_only"]
        assert "frame_pose" not in f["patterns"] and "frame_pose" not in f
        assert f.attrs["kind"] == "retina"
        assert f["frames"].compression == "gzip"


def test_save_is_atomic_on_failure(tmp_path, monkeypatch):
    path = tmp_path / "d.h5"
    save_dataset(make(seed=1), path)
    before = path.read_bytes()

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(h5py.Group, "create_group", boom)
    with pytest.raises(KeyboardInterrupt):
        save_dataset(make(seed=2), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.h5"]


def _bad(field, value):
    ds = make()
    kw = {
        k: getattr(ds, k)
        for k in (
            "frames",
            "frame_pose",
            "src",
            "dst",
            "commands",
            "executed",
            "sequence",
            "step",
            "metadata",
            "rgb",
        )
    }
    kw[field] = value
    return kw


F, N = 6, 5
BAD = [
    (
        "frames",
        np.zeros((F, 40, 40), np.float64),
        "field 'frames' has dtype float64; expected float32",
    ),
    (
        "frames",
        np.zeros((F, 39, 40), np.float32),
        r"field 'frames' has shape \(6, 39, 40\); expected \(F, 40, 40\) retina images or "
        r"\(F, 10\) sectors",
    ),
    (
        "frames",
        np.full((F, 40, 40), 1.5, np.float32),
        r"field 'frames' has 9600 value\(s\) outside the allowed range \[0, 1\], e.g. 1.5",
    ),
    (
        "frames",
        np.full((F, 10), -1.0, np.float32),
        r"field 'frames' has 60 value\(s\) outside the allowed range \[0, 10000\]",
    ),
    ("frame_pose", np.zeros((F, 2)), r"field 'frame_pose' has shape \(6, 2\); expected \(6, 3\)"),
    (
        "frame_pose",
        np.full((F, 3), np.inf),
        r"field 'frame_pose' has 18 value\(s\) outside .* \(or NaN\)",
    ),
    ("src", np.zeros(N, np.int32), "field 'src' has dtype int32; expected int64"),
    (
        "src",
        np.full(N, F, np.int64),
        r"field 'src' has 5 value\(s\) outside the allowed range \[0, 5\], e.g. 6",
    ),
    ("dst", np.zeros(N + 1, np.int64), r"field 'dst' has shape \(6,\); expected \(5,\) like 'src'"),
    (
        "commands",
        np.full((N, 2), 2000.0, np.float32),
        r"field 'commands' has 10 value\(s\) outside the allowed range \[-1500, 1500\]",
    ),
    (
        "executed",
        np.full((N, 2), np.nan, np.float32),
        r"field 'executed' has 10 value\(s\) outside",
    ),
    (
        "commands",
        np.zeros((N, 3), np.float32),
        r"field 'commands' has shape \(5, 3\); expected \(5, 2\)",
    ),
    (
        "sequence",
        np.full(N, -1, np.int64),
        r"field 'sequence' has 5 value\(s\) outside the allowed range \[0, ",
    ),
    ("step", [0, 1, 2, 3, 4], "field 'step' is a list; expected a numpy array"),
    (
        "rgb",
        np.zeros((F, 4, 4, 4), np.uint8),
        r"field 'rgb' has shape \(6, 4, 4, 4\); expected \(6, H, W, 3\)",
    ),
    (
        "metadata",
        {"seed": 1},
        r"field 'metadata' lacks the key\(s\) \['protocol', 'library_version'\]",
    ),
]


@pytest.mark.parametrize(
    ("field", "value", "message"), BAD, ids=[f"{b[0]}-{i}" for i, b in enumerate(BAD)]
)
def test_validation_errors_name_field_and_range(tmp_path, field, value, message):
    with pytest.raises(DatasetError, match=r"<in-memory dataset>: " + message):
        Dataset(**_bad(field, value))
    # the same problem written into a file is reported with the file's name
    if not isinstance(value, np.ndarray) or field == "metadata":
        return
    path = save_dataset(make(), tmp_path / "d.h5")
    name = {"frame_pose": f"{EVAL_GROUP}/frame_pose", "frames": "frames", "rgb": "rgb"}.get(
        field, f"patterns/{field}"
    )
    with h5py.File(path, "a") as f:
        if name in f:
            del f[name]
        f.create_dataset(name, data=value)
    with pytest.raises(DatasetError, match=f"{path}: " + message):
        load_dataset(path)


def test_file_level_errors(tmp_path):
    path = save_dataset(make(), tmp_path / "d.h5")
    with pytest.raises(
        DatasetError, match=r"d.h5: field 'kind' is 'retina'; the caller needs 'sectors' data"
    ):
        load_dataset(path, kind="sectors")
    with h5py.File(path, "a") as f:
        f["patterns/commands"][0, 0] = 20.0 + float(f["patterns/commands"][0, 0])
    with pytest.raises(
        DatasetError, match=r"field 'content_hash' is .* the file was modified or corrupted"
    ):
        load_dataset(path)
    with h5py.File(path, "a") as f:
        del f["patterns/step"]
    with pytest.raises(DatasetError, match=r"field 'patterns/step' is missing"):
        load_dataset(path)
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = 99
    with pytest.raises(DatasetError, match=r"field 'format_version' is 99; this library reads 1"):
        load_dataset(path)
    (tmp_path / "x.h5").write_text("hello")
    with pytest.raises(DatasetError, match=r"x.h5: not a readable HDF5 file"):
        load_dataset(tmp_path / "x.h5")
    with pytest.raises(DatasetError, match=r"nope.h5: no such dataset file"):
        load_dataset(tmp_path / "nope.h5")
    with pytest.raises(DatasetError, match=r"'kind' must be one of \('retina', 'sectors'\)"):
        load_dataset(path, kind="pixels")


def test_split_by_sequence_keeps_sequences_whole():
    ds = make(n_frames=30, n_patterns=40, seed=3)
    ds = ds.replace(sequence=np.repeat(np.arange(8), 5).astype(np.int64))
    train, held = ds.split_by_sequence(0.25, rng=np.random.default_rng(0))
    assert set(train.sequence.tolist()).isdisjoint(held.sequence.tolist())
    assert len(set(held.sequence.tolist())) == 2
    assert train.n_patterns + held.n_patterns == ds.n_patterns
    # patterns keep their observations after frames are renumbered
    for part in (train, held):
        idx = np.flatnonzero(np.isin(ds.sequence, np.unique(part.sequence)))
        np.testing.assert_array_equal(part.inputs, ds.inputs[idx])
        np.testing.assert_array_equal(part.targets, ds.targets[idx])
        assert part.metadata["split"]["parent"] == ds.content_hash
    again = ds.split_by_sequence(0.25, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(again[1].sequence, held.sequence)
    with pytest.raises(DatasetError, match=r"'fraction' must be a float in \(0, 1\); got 1.0"):
        ds.split_by_sequence(1.0)
    with pytest.raises(DatasetError, match="need at least 2 sequences"):
        make().replace(sequence=np.zeros(5, np.int64)).split_by_sequence(0.5)

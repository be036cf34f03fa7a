"""Datasets describe themselves to other tools (issue 18, "Datasets (HDF5)").

Native root attributes, HDF5 dimension scales that netCDF-4 readers (xarray with h5netcdf) turn
into shared axes, a description and UDUNITS units on every array, the image orientation; files
of the older layout (JSON-text root copies) still load.
"""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from anticipation.explore.dataset import (
    EVAL_GROUP,
    IMAGE_ORIENTATION,
    Dataset,
    load_dataset,
    new_metadata,
    save_dataset,
)


def make(n_frames=5, n_patterns=4, kind="retina", rgb=False, seed=0) -> Dataset:
    g = np.random.default_rng(seed)
    shape = (n_frames, 40, 40) if kind == "retina" else (n_frames, 10)
    return Dataset(
        frames=g.random(shape, dtype=np.float32) * (1.0 if kind == "retina" else 50.0),
        frame_pose=g.normal(size=(n_frames, 3)),
        src=g.integers(0, n_frames, n_patterns).astype(np.int64),
        dst=g.integers(0, n_frames, n_patterns).astype(np.int64),
        commands=g.choice([-40, 0, 40], size=(n_patterns, 2)).astype(np.float32),
        executed=g.normal(0, 30, size=(n_patterns, 2)).astype(np.float32),
        sequence=np.arange(n_patterns, dtype=np.int64),
        step=np.ones(n_patterns, dtype=np.int64),
        metadata=new_metadata("p1", 7),
        rgb=g.integers(0, 256, (n_frames, 12, 16, 3), dtype=np.uint8) if rgb else None,
    )


def assert_same(a: Dataset, b: Dataset) -> None:
    for name in ("frames", "frame_pose", "src", "dst", "commands", "executed", "sequence", "step"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.metadata == b.metadata


@pytest.fixture(params=[("retina", True), ("sectors", False)], ids=["retina+rgb", "sectors"])
def written(request, tmp_path):
    kind, rgb = request.param
    ds = make(n_frames=5, n_patterns=4, kind=kind, rgb=rgb)
    return ds, save_dataset(ds, tmp_path / f"{kind}.h5")


def test_root_attributes_are_native_types(written):
    _, path = written
    with h5py.File(path, "r") as f:
        assert f.attrs["protocol"] == "p1"  # was the JSON text '"p1"'
        assert isinstance(f.attrs["seed"], np.integer) and f.attrs["seed"] == 7  # was '7'
        assert f.attrs["library_version"] == json.loads(f.attrs["metadata"])["library_version"]


def test_a_missing_seed_leaves_the_attribute_out(tmp_path):
    ds = make().replace(metadata=new_metadata("p1", None))
    path = save_dataset(ds, tmp_path / "d.h5")
    with h5py.File(path, "r") as f:
        assert "seed" not in f.attrs
    assert load_dataset(path).metadata["seed"] is None


def test_files_with_json_text_root_attributes_still_load(tmp_path):
    ds = make()
    path = save_dataset(ds, tmp_path / "old.h5")
    with h5py.File(path, "r+") as f:  # the layout written before issue 18
        for key in ("protocol", "seed", "library_version"):
            f.attrs[key] = json.dumps(ds.metadata[key])
    assert_same(load_dataset(path), ds)


def _dims(dset: h5py.Dataset) -> list[str]:
    out = []
    for dim in dset.dims:
        assert len(dim) == 1, f"{dset.name}: axis without exactly one dimension scale"
        out.append(dim[0].name)
    return out


def test_every_axis_has_a_dimension_scale_and_shared_axes_share_it(written):
    ds, path = written
    with h5py.File(path, "r") as f:
        assert _dims(f["frames"])[0] == "/frame"
        assert _dims(f[f"{EVAL_GROUP}/frame_pose"])[0] == "/frame"
        if ds.rgb is not None:
            assert _dims(f["rgb"]) == ["/frame", "/rgb_row", "/rgb_column", "/channel"]
        for name in ("src", "dst", "sequence", "step", "commands", "executed"):
            assert _dims(f[f"patterns/{name}"])[0] == "/patterns/pattern", name
        np.testing.assert_array_equal(f["frame"][()], np.arange(ds.n_frames))
        assert _dims(f["patterns/commands"]) == ["/patterns/pattern", "/patterns/wheel"]


def test_every_array_has_a_description_and_udunits_units(written):
    _, path = written
    arrays: list[h5py.Dataset] = []
    with h5py.File(path, "r") as f:
        f.visititems(lambda _, obj: arrays.append(obj) if isinstance(obj, h5py.Dataset) else None)
        for dset in arrays:
            assert dset.attrs.get("description"), dset.name
        for name in ("commands", "executed"):
            assert f[f"patterns/{name}"].attrs["units"] == "mm s-1"
        for name in ("src", "dst", "sequence", "step"):
            assert f[f"patterns/{name}"].attrs["units"] == "1"
        assert list(f[f"{EVAL_GROUP}/frame_pose"].attrs["component_units"]) == ["m", "m", "rad"]
        assert f["frames"].attrs["units"] == "1"
        if f.attrs["kind"] == "retina":
            assert f["frames"].attrs["orientation"] == IMAGE_ORIENTATION
            assert f["rgb"].attrs["orientation"] == IMAGE_ORIENTATION
        else:
            assert "clockwise" in f["frames"].attrs["orientation"]
            np.testing.assert_array_equal(f["sector"].attrs["bearing_deg"], -36.0 * np.arange(10))


def test_xarray_sees_the_shared_axes(written):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    ds, path = written
    with xr.open_dataset(path, engine="h5netcdf") as root:
        assert root["frames"].dims[0] == "frame"
        assert root.sizes["frame"] == ds.n_frames
        np.testing.assert_array_equal(root["frames"].values, ds.frames)
        assert root.attrs["protocol"] == "p1" and root.attrs["seed"] == 7
        if ds.rgb is not None:
            assert root["rgb"].dims == ("frame", "rgb_row", "rgb_column", "channel")
    with xr.open_dataset(path, engine="h5netcdf", group="patterns") as pat:
        assert {pat[name].dims[0] for name in pat.data_vars} == {"pattern"}
        assert pat["commands"].dims == ("pattern", "wheel")
        assert pat["commands"].attrs["units"] == "mm s-1"
        assert list(pat["wheel"].values) == ["left", "right"]
        np.testing.assert_array_equal(pat["src"].values, ds.src)
    with xr.open_dataset(path, engine="h5netcdf", group=EVAL_GROUP) as ev:
        assert ev["frame_pose"].dims == ("frame", "pose_component")
        np.testing.assert_array_equal(ev["frame_pose"].values, ds.frame_pose)


def test_an_empty_pattern_axis_is_written_and_read(tmp_path):
    ds = make(n_frames=2, n_patterns=0)
    path = save_dataset(ds, tmp_path / "empty.h5")
    assert load_dataset(path).n_patterns == 0
    with h5py.File(path, "r") as f:
        assert f["patterns/pattern"].shape == (0,)


# ------------------------------------------------------------ models name their dataset
def test_a_model_trained_by_the_cli_names_its_dataset(tmp_path, capsys):
    from anticipation.cli import main
    from anticipation.models.io import load_model_dir
    from anticipation.models.sector_mlp import SectorForwardModel

    ds = make(n_frames=8, n_patterns=12, kind="sectors", seed=3)
    data = save_dataset(ds, tmp_path / "p2-train.h5")
    out = tmp_path / "model"
    assert main(["train", "sector", "--data", str(data), "--out", str(out), "--epochs", "2"]) == 0
    capsys.readouterr()
    _, manifest = load_model_dir(out, "sector_mlp")
    assert manifest["data"] == {"file": "p2-train.h5", "content_hash": ds.content_hash}
    with h5py.File(data, "r") as f:
        assert manifest["data"]["content_hash"] == f.attrs["content_hash"]
    assert SectorForwardModel.load(out).n_patterns_ == 12  # the model still loads


def test_the_data_field_is_optional_and_checked(tmp_path):
    from anticipation.errors import ModelFileError
    from anticipation.models.io import (
        load_model_dir,
        record_training_data,
        save_model_dir,
        training_data,
    )

    out = save_model_dir(tmp_path / "m", "demo", {"w": np.ones(2)}, {})
    assert "data" not in load_model_dir(out, "demo")[1]  # models saved before issue 18 load
    record_training_data(out, training_data(tmp_path / "d.h5", content_hash="a" * 64))
    assert load_model_dir(out, "demo")[1]["data"] == {"file": "d.h5", "content_hash": "a" * 64}
    with pytest.raises(ModelFileError, match=r"field 'data.content_hash' is 'nope'; expected 64"):
        record_training_data(out, {"file": "d.h5", "content_hash": "nope"})
    with pytest.raises(ModelFileError, match="field 'data' names no hash"):
        record_training_data(out, {"file": "d.h5"})
    with pytest.raises(ModelFileError, match=r"unknown key\(s\) \['path'\]"):
        record_training_data(out, {"file": "d.h5", "path": "/x", "file_sha256": "b" * 64})
    assert load_model_dir(out, "demo")[1]["data"]["file"] == "d.h5"  # refused edits changed nothing

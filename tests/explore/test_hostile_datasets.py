"""Hostile and corrupt dataset files: each is a clear DatasetError, none reads outside the file.

Issue 20: external storage leaking a system file, links, virtual datasets, declared sizes of
hundreds of GiB, attributes of the wrong type, deep metadata JSON, damaged compressed chunks,
truncations, and degenerate data that "trained" with exit 0. Plus a fuzz property: a small HDF5
file of random structure is a DatasetError or a valid Dataset, never another exception.
"""

from __future__ import annotations

import time

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from anticipation.errors import DatasetError
from anticipation.explore import dataset as D
from anticipation.explore.dataset import (
    Dataset,
    check_trainable,
    load_dataset,
    load_training_dataset,
    new_metadata,
    save_dataset,
)

SECRET = b"root:x:0:0:SECRET-MARKER-7f3a:/root:/bin/bash\n" * 4


def make(n_frames=8, n_patterns=6, seed=0) -> Dataset:
    g = np.random.default_rng(seed)
    return Dataset(
        frames=g.random((n_frames, 40, 40), dtype=np.float32),
        frame_pose=g.normal(size=(n_frames, 3)),
        src=g.integers(0, n_frames, n_patterns).astype(np.int64),
        dst=g.integers(0, n_frames, n_patterns).astype(np.int64),
        commands=g.choice([-40, 0, 40], size=(n_patterns, 2)).astype(np.float32),
        executed=g.normal(0, 30, size=(n_patterns, 2)).astype(np.float32),
        sequence=np.arange(n_patterns, dtype=np.int64),
        step=np.ones(n_patterns, dtype=np.int64),
        metadata=new_metadata("p1", 3),
    )


@pytest.fixture
def good(tmp_path):
    return save_dataset(make(), tmp_path / "d.h5")


def assert_refused(path, match):
    """``load_dataset`` raises a DatasetError naming the file, and leaves no HDF5 file open."""
    with pytest.raises(DatasetError, match=match) as info:
        load_dataset(path)
    assert str(path) in str(info.value)
    assert len(h5py.h5f.get_obj_ids(types=h5py.h5f.OBJ_FILE)) == 0, "an HDF5 file was left open"
    return str(info.value)


def replace(path, name, **create):
    with h5py.File(path, "a") as f:
        del f[name]
        f.create_dataset(name, **create)


# ------------------------------------------------------------------- nothing outside the file
def test_external_storage_is_refused_before_reading_and_leaks_nothing(good, tmp_path):
    secret = tmp_path / "passwd"
    secret.write_bytes(SECRET)
    n = len(SECRET) // 8
    with h5py.File(good, "a") as f:
        del f["patterns/src"]
        f["patterns"].create_dataset(
            "src", shape=(n,), dtype="<i8", external=[(str(secret), 0, n * 8)]
        )
    msg = assert_refused(good, r"field 'patterns/src' uses HDF5 external storage")
    as_ints = np.frombuffer(SECRET[: n * 8], "<i8")
    assert "SECRET" not in msg and "root:x" not in msg
    assert not any(str(v) in msg for v in as_ints)


def test_external_storage_of_the_password_file_is_refused(good):
    with h5py.File(good, "a") as f:
        del f["patterns/src"]
        f["patterns"].create_dataset(
            "src", shape=(6,), dtype="<i8", external=[("/etc/passwd", 0, 48)]
        )
    msg = assert_refused(good, "external storage")
    assert "root:" not in msg and "/bin/" not in msg and ":0:0:" not in msg


def test_links_and_virtual_datasets_are_refused(good, tmp_path):
    other = save_dataset(make(seed=1), tmp_path / "other.h5")
    with h5py.File(good, "a") as f:
        del f["frames"]
        f["frames"] = h5py.ExternalLink(str(other), "/frames")
    assert_refused(good, r"field 'frames' is a ExternalLink; only hard links are read")
    with h5py.File(good, "a") as f:
        del f["frames"]
        f["frames"] = h5py.SoftLink("/rgb_elsewhere")
    assert_refused(good, r"field 'frames' is a SoftLink")
    with h5py.File(good, "a") as f:
        del f["frames"]
        f["patterns_copy"] = h5py.SoftLink("/patterns")
        layout = h5py.VirtualLayout(shape=(8, 40, 40), dtype="f4")
        layout[:] = h5py.VirtualSource(str(other), "frames", shape=(8, 40, 40))
        f.create_virtual_dataset("frames", layout)
    assert_refused(good, r"field 'frames' is an HDF5 virtual dataset")
    with h5py.File(good, "a") as f:  # a link higher up the path counts too
        del f["frames"]
        f["frames"] = np.zeros((8, 40, 40), np.float32)
        f.move("patterns", "real_patterns")
        f["patterns"] = h5py.SoftLink("/real_patterns")
    assert_refused(good, r"field 'patterns' is a SoftLink")


def test_plugin_filters_are_refused(good):
    with h5py.File(good, "a") as f:
        data = f["frames"][()]
        del f["frames"]
        f.create_dataset("frames", data=data, chunks=(4, 40, 40), scaleoffset=3)
    assert_refused(good, r"field 'frames' uses HDF5 filter\(s\) \[6\]; allowed:")


# ------------------------------------------------------------------- declared sizes
def test_a_declared_596_gib_is_refused_at_once(good):
    replace(good, "frames", shape=(100_000_000, 40, 40), dtype="f4", chunks=(64, 40, 40))
    start = time.perf_counter()
    assert_refused(good, r"field 'frames' declares 596.0 GiB .*allowed: at most 16 GiB per field")
    assert time.perf_counter() - start < 2.0


def test_declared_bytes_must_be_stored(good):
    replace(good, "frames", shape=(100_000, 40, 40), dtype="f4", chunks=(64, 40, 40))
    assert_refused(good, r"field 'frames' declares 640000000 bytes .* but stores only 0")
    replace(good, "frames", data=make().frames)
    replace(good, "patterns/src", shape=(10**9, 2**20), dtype="i8", chunks=(1, 1))
    assert_refused(good, r"field 'patterns/src' declares shape .*allowed: at most 100000000")


# ------------------------------------------------------------------- attributes and metadata
ATTRS = [
    ("format_version", "1", r"field 'format_version' is a str \('1'\); expected a int"),
    ("format_version", 1.0, r"field 'format_version' is a float \(1.0\); expected a int"),
    ("format_version", True, r"field 'format_version' is a bool"),
    ("format_version", np.arange(3), r"field 'format_version' is an attribute of shape \(3,\)"),
    ("kind", 5, r"field 'kind' is a int \(5\); expected a str"),
    ("metadata", 7, r"field 'metadata' is a int \(7\); expected a str"),
    ("metadata", "[1, 2]", r"field 'metadata' is JSON \[1, 2\]; expected a JSON object"),
    ("metadata", "{nope", r"field 'metadata' is not valid JSON"),
    ("content_hash", np.void(b"\xff\xfe"), r"field 'content_hash' is not UTF-8 text; expected"),
    ("format", "x" * 10_000, r"field 'format' is 'x{20,}\.\.\.x*'; expected"),
]


@pytest.mark.parametrize(("name", "value", "message"), ATTRS, ids=[a[0] for a in ATTRS])
def test_attributes_of_the_wrong_type(good, name, value, message):
    with h5py.File(good, "a") as f:
        f.attrs[name] = value
    msg = assert_refused(good, message)
    assert len(msg) < 600


def test_metadata_depth_and_size_are_bounded(good, monkeypatch):
    for depth in (40, 100_000):
        with h5py.File(good, "a") as f:
            f.attrs["metadata"] = "[" * depth + "]" * depth
        assert_refused(good, r"field 'metadata' nests lists/objects more than 32 levels deep")
    monkeypatch.setattr(D, "MAX_METADATA_CHARS", 50)
    with h5py.File(good, "a") as f:
        f.attrs["metadata"] = '{"protocol": "p1", "seed": 3, "library_version": "' + "9" * 60 + '"}'
    assert_refused(good, r"field 'metadata' is 112 characters of JSON; allowed: at most 50")


# ------------------------------------------------------------------- corruption
def test_a_damaged_compressed_chunk_names_file_and_field(good):
    with h5py.File(good, "r") as f:
        info = f["frames"].id.get_chunk_info(0)
    raw = bytearray(good.read_bytes())
    mid = info.byte_offset + info.size // 2
    raw[mid : mid + 16] = bytes(b ^ 0x5A for b in raw[mid : mid + 16])
    good.write_bytes(bytes(raw))
    assert_refused(good, r"field 'frames' cannot be read \(OSError: .*\); the file is corrupted")


def _structural_offsets(path) -> set[int]:
    """Where the file's structures start and end: every chunk of every array, each object header."""
    cuts: set[int] = set()
    with h5py.File(path, "r") as f:

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                offset = obj.id.get_offset()
                if offset is not None:  # contiguous storage
                    cuts.update({offset, offset + obj.id.get_storage_size()})
                if obj.chunks is not None:
                    for k in range(obj.id.get_num_chunks()):
                        info = obj.id.get_chunk_info(k)
                        cuts.update({info.byte_offset, info.byte_offset + info.size})

        f.visititems(visit)
    return cuts


def test_truncations_at_every_structural_boundary_are_clear_errors(good):
    # every 256 bytes (the superblock, object headers, heaps and B-trees all lie on such a cut's
    # either side) and the first and last byte of every chunk and contiguous array, +-1 byte
    raw = good.read_bytes()
    cuts = set(range(0, len(raw), 256)) | {8, len(raw) - 1}
    for c in _structural_offsets(good):
        cuts |= {c - 1, c, c + 1}
    cuts = sorted(c for c in cuts if 0 <= c < len(raw))
    assert len(cuts) > 40
    for cut in cuts:
        good.write_bytes(raw[:cut])
        with pytest.raises(DatasetError, match=str(good)):
            load_dataset(good)
    assert len(h5py.h5f.get_obj_ids(types=h5py.h5f.OBJ_FILE)) == 0


# ------------------------------------------------------------------- degenerate data
def test_degenerate_data_is_refused_for_training(tmp_path):
    ds = make()
    assert check_trainable(ds) is ds
    path = save_dataset(ds, tmp_path / "ok.h5")
    assert load_training_dataset(path, "retina").content_hash == ds.content_hash
    cases = [
        (ds.subset(np.zeros(ds.n_patterns, bool)), r"field 'frames' holds 0 images"),
        (ds.subset([0]), r"field 'patterns/src' holds 1 pattern\(s\); training needs at least 2"),
        (ds.replace(frames=np.full_like(ds.frames, 0.5)), r"all identical \(constant images\)"),
        (
            ds.replace(commands=np.zeros_like(ds.commands), dst=ds.src.copy()),
            r"field 'patterns/commands' holds only zero-velocity patterns",
        ),
    ]
    for i, (bad, message) in enumerate(cases):
        path = save_dataset(bad, tmp_path / f"bad{i}.h5")
        with pytest.raises(DatasetError, match=f"{path}: .*{message}"):
            load_training_dataset(path)


# ------------------------------------------------------------------- fuzz
_DTYPES = st.sampled_from(["f4", "f8", "i8", "i4", "u1", "S3", "?"])
_SHAPES = st.lists(st.integers(0, 5), min_size=0, max_size=4).map(tuple)
_PATHS = st.sampled_from(
    [
        "frames",
        "rgb",
        "patterns/src",
        "patterns/dst",
        "patterns/commands",
        "patterns/step",
        "evaluation_only/frame_pose",
        "patterns",
        "extra",
    ]
)
_ATTR_VALUES = st.one_of(
    st.integers(-3, 3),
    # h5py stores str as a variable-length string, which cannot hold NUL (it refuses to write
    # one); fixed-length byte strings can, so NUL-bearing values come as numpy bytes.
    st.text(st.characters(exclude_characters="\x00"), max_size=8),
    st.binary(max_size=8).map(np.bytes_),
    st.floats(allow_nan=True),
    st.just("retina"),
    st.just("anticipation-dataset"),
    st.lists(st.integers(0, 3), max_size=3),
)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    edits=st.lists(st.tuples(_PATHS, _DTYPES, _SHAPES), max_size=4),
    attrs=st.lists(
        st.tuples(
            st.sampled_from(["format", "format_version", "kind", "metadata", "content_hash"]),
            _ATTR_VALUES,
        ),
        max_size=3,
    ),
    drop=st.lists(st.sampled_from(["frames", "patterns/src", "evaluation_only"]), max_size=1),
)
def test_fuzz_random_structure_is_a_dataset_error_or_valid(tmp_path, edits, attrs, drop):
    path = save_dataset(make(n_frames=4, n_patterns=3), tmp_path / "fuzz.h5")
    with h5py.File(path, "a") as f:
        for name in drop:
            del f[name]
        for name, dtype, shape in edits:
            if name in f:
                del f[name]
            parent = name.rpartition("/")[0]
            if parent and parent in f and not isinstance(f[parent], h5py.Group):
                continue
            f.create_dataset(name, data=np.zeros(shape, dtype=dtype))
        for name, value in attrs:
            f.attrs[name] = value
    try:
        result = load_dataset(path)
    except DatasetError as exc:
        assert str(path) in str(exc) and len(str(exc)) < 1000
    else:
        assert isinstance(result, Dataset)
    assert len(h5py.h5f.get_obj_ids(types=h5py.h5f.OBJ_FILE)) == 0


@settings(max_examples=25, deadline=None)
@given(flips=st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(0, 7)), max_size=3))
def test_fuzz_bit_flips_are_a_dataset_error_or_valid(flips, tmp_path_factory):
    path = tmp_path_factory.mktemp("flip") / "d.h5"
    save_dataset(make(n_frames=4, n_patterns=3), path)
    raw = bytearray(path.read_bytes())
    for where, bit in flips:
        raw[int(where * len(raw))] ^= 1 << bit
    path.write_bytes(bytes(raw))
    try:
        assert isinstance(load_dataset(path), Dataset)
    except DatasetError as exc:
        assert str(path) in str(exc)
    assert len(h5py.h5f.get_obj_ids(types=h5py.h5f.OBJ_FILE)) == 0

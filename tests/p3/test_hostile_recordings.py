"""P3 recordings read as untrusted files: the dataset guards apply to them too (issue 20)."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from anticipation.errors import DatasetError
from anticipation.explore.head_recording import (
    load_recording,
    record_self_motion,
    save_recording,
)


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "sm.h5"
    save_recording(record_self_motion(n_samples=4, seed=1), path)
    return path


def _copy_with(good, tmp_path, edit) -> str:
    path = tmp_path / "edited.h5"
    path.write_bytes(good.read_bytes())
    with h5py.File(path, "r+") as f:
        edit(f)
    return path


def test_a_good_recording_still_loads(good):
    assert load_recording(good, "self-motion").kind == "self-motion"


def test_external_storage_of_a_system_file_is_refused_and_leaks_nothing(good, tmp_path):
    secret = tmp_path / "secret.bin"
    secret.write_bytes(b"TOP-SECRET-" * 64)
    n = 8

    def edit(f):
        del f["cup"]
        f.create_dataset("cup", shape=(n, 3), dtype="<f8", external=[(str(secret), 0, n * 24)])

    with pytest.raises(DatasetError, match="external storage") as err:
        load_recording(_copy_with(good, tmp_path, edit))
    assert "TOP-SECRET" not in str(err.value)


def test_a_soft_link_is_refused(good, tmp_path):
    def edit(f):
        f.move("samples", "real")
        f["samples"] = h5py.SoftLink("/real")

    with pytest.raises(DatasetError, match="link"):
        load_recording(_copy_with(good, tmp_path, edit))


@pytest.mark.parametrize(
    ("attr", "value", "match"),
    [
        ("kind", np.arange(3), "scalar"),
        ("format", 7, "expected a str"),
        ("names", "[1, 2", "names"),
        ("names", "[" * 100_000 + "]" * 100_000, "names"),
        ("metadata", "[" * 100_000 + "]" * 100_000, "nests"),
        ("metadata", "[1, 2]", "JSON object"),
    ],
)
def test_attributes_of_the_wrong_type_or_shape_are_refused(good, tmp_path, attr, value, match):
    def edit(f):
        f.attrs[attr] = value

    with pytest.raises(DatasetError, match=match):
        load_recording(_copy_with(good, tmp_path, edit))


def test_a_huge_declared_shape_is_refused_before_allocation(good, tmp_path):
    def edit(f):
        del f["samples"]
        f.create_dataset("samples", shape=(10**9, 4), dtype="<f8", chunks=(1024, 4))

    with pytest.raises(DatasetError, match="samples"):
        load_recording(_copy_with(good, tmp_path, edit))


def test_negative_sequence_lengths_are_refused(good, tmp_path):
    def negative(f):
        lengths = f["lengths"][()]
        lengths[0], lengths[1] = -lengths[1], lengths[0] + 2 * lengths[1]
        f["lengths"][...] = lengths

    with pytest.raises(DatasetError, match="disagree"):
        load_recording(_copy_with(good, tmp_path, negative))


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(offset=st.integers(0, 10**6), byte=st.integers(1, 255))
def test_a_flipped_byte_gives_a_clear_error_or_a_valid_recording(good, tmp_path, offset, byte):
    data = bytearray(good.read_bytes())
    data[offset % len(data)] ^= byte
    path = tmp_path / "flipped.h5"
    path.write_bytes(bytes(data))
    try:
        rec = load_recording(path)
    except DatasetError:
        return
    assert all(np.all((s >= 0) & (s <= 1)) for s in rec.sequences)

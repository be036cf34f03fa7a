"""Hostile and malformed scene files: each gives a clear SceneError, fast, never another error.

A corpus of files crafted the way issue 20's probes did (alias bombs, devices, FIFOs, Latin-1,
duplicate keys, deep nesting, huge numbers, huge brick counts), then hypothesis properties:
``load_scene`` on arbitrary bytes, mutated scenes and every truncation of a scene file gives a
SceneError or a valid Scene, and the grid overlap test agrees with the direct K x K one.
"""

from __future__ import annotations

import os
import threading
import time
import tracemalloc

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipation.errors import SceneError
from anticipation.world.scene import (
    LABELS,
    MAX_BRICKS,
    MAX_SCENE_BYTES,
    OVERLAP_TOL_M,
    Brick,
    Pose,
    Scene,
    brick_polygons,
    dump_scene,
    load_scene,
    penetration_depth,
    scene_from_dict,
    shipped_scene_paths,
    validate_scene,
)

HEAD = "name: s\nrobot: {x: 0.0, y: 0.0, heading_deg: 0.0}\n"
GOOD = HEAD + "bricks:\n  - {x: 1.0, y: 0.0, yaw_deg: 0.0, size: [0.24, 0.115, 0.071]}\n"
MAX_MESSAGE = 600  # characters: no value is ever quoted in full


def _load(path, seconds: float = 20.0):
    """``load_scene(path)`` in a thread: the result or exception, failing if it hangs."""
    out: list = []

    def run():
        try:
            out.append(load_scene(path))
        except BaseException as exc:  # noqa: BLE001 - the test inspects it
            out.append(exc)

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(seconds)
    assert out, f"load_scene({path}) still running after {seconds} s"
    return out[0]


def _refused(path, *fragments: str) -> str:
    result = _load(path)
    assert isinstance(result, SceneError), f"expected a SceneError, got {result!r}"
    message = str(result)
    assert len(message) < MAX_MESSAGE, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def _from_text(text: str) -> Scene:
    return scene_from_dict(yaml.safe_load(text), "<text>")


def _file(tmp_path, text: str | bytes, name: str = "s.yaml"):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


# ---- what is read ---------------------------------------------------------------------------


def test_only_regular_files_are_read(tmp_path):
    _refused(tmp_path, str(tmp_path), "is a directory; allowed: a regular scene file")
    if hasattr(os, "mkfifo"):
        os.mkfifo(tmp_path / "fifo.yaml")  # opening it for reading would block forever
        _refused(tmp_path / "fifo.yaml", "is a FIFO")
    if os.path.exists("/dev/zero"):  # endless: read forever before the fix
        _refused("/dev/zero", "/dev/zero: is a character device")
        (tmp_path / "link.yaml").symlink_to("/dev/zero")
        _refused(tmp_path / "link.yaml", "is a character device")
    _refused(tmp_path / "missing.yaml", "cannot read the scene file")


def test_size_cap(tmp_path):
    padded = GOOD + "#" * (MAX_SCENE_BYTES - len(GOOD) - 1) + "\n"
    assert isinstance(_load(_file(tmp_path, padded)), Scene)  # exactly at the cap: fine
    _refused(_file(tmp_path, padded + "\n"), f"larger than {MAX_SCENE_BYTES} bytes", "1 MiB")


def test_latin1_is_refused_with_the_offset(tmp_path):
    data = (GOOD + "description: caf\xe9\n").encode("latin-1")
    _refused(_file(tmp_path, data), "is not UTF-8 text (byte 0xe9 at offset", "UTF-8 encoded")


# ---- YAML within bounds ---------------------------------------------------------------------


def test_billion_laughs_fails_fast(tmp_path):
    levels = [f"&l0 [{', '.join(['lol'] * 9)}]"]
    levels += [f"&l{k} [{', '.join([f'*l{k - 1}'] * 9)}]" for k in range(1, 8)]
    text = f"name: lol\nbricks: []\ndescription: [{', '.join(levels)}]\n"
    text += f"robot: [{', '.join(['*l7'] * 9)}]\n"  # 9**9 'lol's once expanded
    assert len(text) < 500
    _refused(_file(tmp_path, text), "line 3: YAML alias *l0", "without aliases")


def test_a_shared_structure_built_in_code_is_quoted_short():
    value: list = ["lol"] * 9
    for _ in range(8):
        value = [value] * 9
    start = time.perf_counter()
    with pytest.raises(SceneError, match="field 'robot' = .* is not a mapping") as info:
        scene_from_dict({"name": "x", "robot": value, "bricks": []})
    assert len(str(info.value)) < MAX_MESSAGE and time.perf_counter() - start < 5


def test_shipped_scenes_need_no_aliases_or_anchors():
    for path in shipped_scene_paths():
        for event in yaml.parse(path.read_text(encoding="utf-8"), Loader=yaml.SafeLoader):
            assert not isinstance(event, yaml.AliasEvent), path
            assert getattr(event, "anchor", None) is None, path


def test_duplicate_keys_name_the_key_and_line(tmp_path):
    _refused(_file(tmp_path, GOOD + "name: t\n"), "line 5: duplicate key 'name' (first at line 1)")
    nested = HEAD + "bricks: [{x: 1.0, y: 0.0, x: 2.0, yaw_deg: 0.0}]\n"
    _refused(_file(tmp_path, nested), "line 3: duplicate key 'x'")


@pytest.mark.parametrize(
    "nested",
    [
        "[" * 5000 + "]" * 5000,
        "{a: " * 5000 + "1" + "}" * 5000,
        "".join(f"\n{'  ' * (k + 1)}a:" for k in range(500)) + " 1",  # 250 KB
    ],
    ids=["flow-lists", "flow-maps", "block-maps"],
)
def test_deep_nesting_is_a_scene_error(tmp_path, nested):
    # before: RecursionError from the composer
    _refused(_file(tmp_path, HEAD + "bricks: " + nested + "\n"), "s.yaml")


def test_tags_never_execute(tmp_path):
    canary = tmp_path / "canary"
    for tag in ("python/object/apply:builtins.open", "python/object/new:builtins.open"):
        text = HEAD + f"bricks: !!{tag} ['{canary}', 'w']\n"
        _refused(_file(tmp_path, text), "could not determine a constructor")
    assert not canary.exists()


def test_other_malformed_documents(tmp_path):
    _refused(_file(tmp_path, ""), "'<document>' = None is not a mapping")
    _refused(_file(tmp_path, GOOD + "---\n" + GOOD), "expected a single document")
    _refused(_file(tmp_path, GOOD + 'description: "a\0b"\n'), "not valid YAML")
    _refused(_file(tmp_path, GOOD + "k" * 100_000 + ": 1\n"), "not valid YAML")
    _refused(_file(tmp_path, GOOD + "? " + "k" * 100_000 + "\n: 1\n"), "is an unknown key")


# ---- numbers and counts ---------------------------------------------------------------------

NUMBERS = [
    ("robot: {x: " + "9" * 400 + ", y: 0.0, heading_deg: 0.0}", "'robot.x' = ", "-10000 to 10000"),
    ("robot: {x: 1.0e+160, y: 0.0, heading_deg: 0.0}", "'robot.x' = 1e+160 is out of range", "(m)"),
    ("robot: {x: 0.0, y: 0.0, heading_deg: -.inf}", "'robot.heading_deg' = -inf", "finite"),
    ("robot: {x: 0.0, y: .nan, heading_deg: 0.0}", "'robot.y' = nan is not finite", "(m)"),
    ("robot: {x: 0.0, y: 0.0, heading_deg: 1.0e+9}", "'robot.heading_deg'", "-36000 to 36000"),
    ("robot: {x: " + "9" * 5000 + ", y: 0, heading_deg: 0}", "a number of 5000 characters", ""),
    ("robot: {x: 1" + ":1" * 50_000 + ", y: 0, heading_deg: 0}", "characters", "line 2"),
]


@pytest.mark.parametrize(("robot", "fragment", "allowed"), NUMBERS)
def test_numbers_out_of_range_name_the_field_and_range(tmp_path, robot, fragment, allowed):
    _refused(_file(tmp_path, "name: s\n" + robot + "\nbricks: []\n"), fragment, allowed)


def test_huge_brick_sizes_cannot_hide_the_robot(tmp_path):
    # before: a 1e160 m brick overflowed the overlap test and the robot stood inside it
    brick = "bricks: [{x: 2.0, y: 0.0, yaw_deg: 0.0, size: [1.0e+160, 1.0, 1.0]}]\n"
    _refused(_file(tmp_path, HEAD + brick), "'bricks[0].size'", "from 0.001 to 10")
    huge = Scene("x", Pose(0.0, 0.0, 0.0), (Brick(2.0, 0.0, 0.0, (1e160, 1.0, 1.0)),))
    with pytest.raises(SceneError, match=r"field 'bricks\[0\]' = .* is out of range"):
        validate_scene(huge)


def test_a_million_bricks_are_refused_at_once():
    d = yaml.safe_load(GOOD)
    d["bricks"] *= 10**6
    start = time.perf_counter()
    with pytest.raises(SceneError, match=f"has 1000000 bricks; allowed: at most {MAX_BRICKS}"):
        scene_from_dict(d)
    with pytest.raises(SceneError, match="has 1000000 bricks"):
        validate_scene(Scene("x", Pose(0.0, 0.0, 0.0), (Brick(1.0, 0.0, 0.0),) * 10**6))
    assert time.perf_counter() - start < 5


def test_3000_bricks_validate_in_linear_memory(tmp_path):
    bricks = "".join(
        f"  - {{x: {2.0 + 0.3 * (k % 60):.1f}, y: {2.0 + 0.2 * (k // 60):.1f}, yaw_deg: 0.0}}\n"
        for k in range(3000)
    )
    start = time.perf_counter()
    scene = _load(_file(tmp_path, HEAD + "bricks:\n" + bricks))
    assert isinstance(scene, Scene) and len(scene.bricks) == 3000
    assert time.perf_counter() - start < 30  # generous: shared CPUs; about 1 s alone
    tracemalloc.start()
    try:
        validate_scene(scene)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32 * 2**20  # the K x K test took 549 MiB
    piled = Scene("x", Pose(0.0, 0.0, 0.0), (Brick(5.0, 5.0, 0.0),) * 3000)
    with pytest.raises(SceneError, match=r"overlaps bricks\["):
        validate_scene(piled)


def test_not_center_is_a_label():
    # ``judge center`` answers "center" or "not_center": both may be a scene's ground truth
    assert {"center", "not_center"} <= set(LABELS)
    assert _from_text(GOOD + "label: not_center\n").label == "not_center"


# ---- properties -----------------------------------------------------------------------------


def _clean(run) -> None:
    """``run()`` returns a Scene or raises a short SceneError; anything else fails the test."""
    try:
        assert isinstance(run(), Scene)
    except SceneError as exc:
        assert len(str(exc)) < MAX_MESSAGE


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes(tmp_path_factory, data):
    path = tmp_path_factory.getbasetemp() / "fuzz-bytes.yaml"
    path.write_bytes(data)
    _clean(lambda: load_scene(path))


scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**400), 10**400)
    | st.floats()
    | st.text(max_size=12)
    | st.sampled_from(["name", "robot", "bricks", "x", "y", "yaw_deg", "size", "border", "oval"])
)
values = st.recursive(
    scalars,
    lambda c: st.lists(c, max_size=4) | st.dictionaries(scalars, c, max_size=4),
    max_leaves=12,
)


@settings(max_examples=50, deadline=None)
@given(values)
def test_arbitrary_structures(value):
    _clean(lambda: scene_from_dict(value, "<fuzz>"))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 4), st.integers(0, 10**6), values), max_size=4))
def test_mutated_scenes_in_files(tmp_path_factory, edits):
    d = yaml.safe_load(GOOD)
    for depth, pick, value in edits:  # replace something ``depth`` levels down
        node = d
        for _ in range(depth):
            inner = list(node.items()) if isinstance(node, dict) else list(enumerate(node))
            inner = [(k, v) for k, v in inner if isinstance(v, dict | list) and v]
            if not inner:
                break
            node = inner[pick % len(inner)][1]
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        if keys:
            node[keys[pick % len(keys)]] = value
    try:
        text = yaml.safe_dump(d)
    except yaml.YAMLError:
        return
    path = tmp_path_factory.getbasetemp() / "fuzz-mutated.yaml"
    path.write_text(text, encoding="utf-8")
    _clean(lambda: scene_from_dict(d, "<fuzz>"))
    _clean(lambda: load_scene(path))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 10**6), st.binary(max_size=3)), min_size=1, max_size=6))
def test_byte_edited_scene_files(tmp_path_factory, edits):
    data = bytearray(GOOD.encode())
    for position, new in edits:  # overwrite, insert or delete at ``position``
        at = position % (len(data) + 1)
        data[at : at + (position // 7) % 3] = new
    path = tmp_path_factory.getbasetemp() / "fuzz-edited.yaml"
    path.write_bytes(bytes(data))
    _clean(lambda: load_scene(path))


def test_every_truncation_of_a_scene_file(tmp_path):
    text = dump_scene(_from_text(GOOD + "border: {shape: oval, a: 3.0, b: 2.0}\n"))
    path = tmp_path / "cut.yaml"
    for n in range(len(text)):
        path.write_text(text[:n], encoding="utf-8")
        _clean(lambda: load_scene(path))


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(1.0, 2.5), st.floats(1.0, 2.5), st.floats(-4.0, 4.0), st.floats(0.01, 0.5)
        ),
        min_size=2,
        max_size=12,
    )
)
def test_grid_overlap_test_agrees_with_the_direct_one(rows):
    bricks = tuple(Brick(x, y, yaw, (size, size / 2, 0.1)) for x, y, yaw, size in rows)
    polys = brick_polygons(bricks)
    depth = penetration_depth(polys[:, None], polys[None, :])
    expected = bool((depth[np.triu_indices(len(bricks), 1)] > OVERLAP_TOL_M).any())
    try:
        validate_scene(Scene("x", Pose(0.0, 0.0, 0.0), bricks))
        found = False
    except SceneError as exc:
        found = "overlaps bricks[" in str(exc)
    assert found == expected

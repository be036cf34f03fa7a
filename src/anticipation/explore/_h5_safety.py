"""Reading untrusted HDF5 files: only what lies inside the named file, only declared sizes that fit.

A dataset file may come from anywhere (a colleague, a download, a crafted probe), so
:func:`~anticipation.explore.dataset.load_dataset` reads it through these helpers, which check
each object *before* any of its bytes are read or any memory is allocated for it:

* **No reads outside the file.** HDF5 can make a dataset's bytes come from another file: external
  storage (raw bytes of any file, e.g. ``/etc/passwd``), external links, soft links (which may
  point anywhere inside or outside), virtual datasets (a mapping over other files), and filter
  plugins loaded from disk. Only hard links, in-file storage and the deflate, shuffle and
  Fletcher-32 filters are accepted.
* **Declared sizes fit.** A crafted header can declare terabytes that are not stored (unwritten
  chunks read as the fill value). Each field's element count and bytes are bounded, and the bytes
  a field declares must be backed by what it stores: deflate expands at most ~1032×
  (:data:`MAX_EXPANSION`).
* **Attributes have the type they should.** Wrong types give a :class:`DatasetError` naming the
  file, the attribute and the expected type, never an ``AttributeError`` later.
* **Corruption is a clear error.** A flipped byte in a compressed chunk (HDF5's "filter returned
  failure"), a truncated file and similar problems while reading become :class:`DatasetError`
  naming the file and the field.
* **Never a hang.** Corruptions that make HDF5 itself loop forever or crash (a flipped bit in
  the heap of the string attributes) cannot be caught here, in the reading process: the loader
  first lets a child process read all the metadata under a time limit
  (:mod:`anticipation.explore._h5_preflight`).

Values quoted in messages are shortened with :mod:`reprlib`, so no message can carry a large or
hostile value.
"""

from __future__ import annotations

import reprlib
from typing import Any

import h5py
import numpy as np

from anticipation.errors import DatasetError

MAX_FIELD_BYTES = 16 << 30
"""Largest array one field may declare (bytes): far above the paper's datasets (~100 MB)."""
MAX_EXPANSION = 1100
"""Most bytes a field may declare per stored byte (deflate's limit is 1032:1)."""
EXPANSION_SLACK = 1 << 16
"""Declared bytes always allowed on top of the expansion bound (headers of tiny fields)."""
MAX_NDIM = 4
ALLOWED_FILTERS = {
    h5py.h5z.FILTER_DEFLATE: "deflate",
    h5py.h5z.FILTER_SHUFFLE: "shuffle",
    h5py.h5z.FILTER_FLETCHER32: "fletcher32",
}
"""HDF5 filters a dataset may use; any other would be a plugin loaded from disk."""
MAX_MESSAGE_ERROR = 200
"""Characters of an underlying library error quoted in a message."""

_short = reprlib.Repr()
_short.maxstring = 60
_short.maxother = 60
_short.maxlist = _short.maxtuple = _short.maxdict = 6
_short.maxlevel = 2


def short(value: Any) -> str:
    """``repr(value)`` shortened for messages (strings to 60 characters, containers to 6 items)."""
    return _short.repr(value)


def _fail(source: str, fieldname: str, problem: str) -> DatasetError:
    return DatasetError(f"{source}: field '{fieldname}' {problem}")


def describe_error(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}"
    return text if len(text) <= MAX_MESSAGE_ERROR else text[: MAX_MESSAGE_ERROR - 1] + "…"


def get_object(f: h5py.File, source: str, path: str) -> h5py.Group | h5py.Dataset | None:
    """The object at ``path`` (``"a/b"``) of ``f``, or ``None`` if absent.

    Every link on the way must be a hard link: soft and external links could lead outside the
    file (or anywhere inside it).
    """
    node: Any = f
    walked = []
    for part in path.split("/"):
        walked.append(part)
        here = "/".join(walked)
        if not isinstance(node, h5py.Group):
            raise _fail(source, here, "lies under an array; expected a group on the way")
        try:
            link = node.get(part, getlink=True)
        except (KeyError, OSError, RuntimeError, ValueError, TypeError) as exc:
            raise _fail(source, here, f"cannot be looked up ({describe_error(exc)})") from None
        if link is None:
            return None
        if not isinstance(link, h5py.HardLink):
            raise _fail(
                source,
                here,
                f"is a {type(link).__name__}; only hard links are read (soft and external "
                "links may point outside the file)",
            )
        try:
            node = node[part]
        except (KeyError, OSError, RuntimeError, ValueError, TypeError) as exc:
            raise _fail(source, here, f"cannot be opened ({describe_error(exc)})") from None
    return node


def check_storage(dset: h5py.Dataset, source: str, name: str) -> None:
    """Refuse external storage, virtual datasets and filters other than :data:`ALLOWED_FILTERS`."""
    try:
        plist = dset.id.get_create_plist()
        n_external = plist.get_external_count()
        virtual = bool(dset.is_virtual)
        filters = [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]
    except (OSError, RuntimeError, ValueError) as exc:
        raise _fail(
            source, name, f"has an unreadable storage layout ({describe_error(exc)})"
        ) from None
    if n_external:
        raise _fail(
            source,
            name,
            f"uses HDF5 external storage ({n_external} external file(s)); refused: a field's "
            "data must lie inside the dataset file itself",
        )
    if virtual:
        raise _fail(
            source,
            name,
            "is an HDF5 virtual dataset (a view onto other files); refused: a field's data must "
            "lie inside the dataset file itself",
        )
    bad = [code for code in filters if code not in ALLOWED_FILTERS]
    if bad:
        raise _fail(
            source,
            name,
            f"uses HDF5 filter(s) {short(bad)}; allowed: {sorted(ALLOWED_FILTERS.values())}",
        )


def check_declared_size(
    dset: h5py.Dataset, source: str, name: str, max_rows: int, max_row_items: int
) -> None:
    """Refuse a declared shape beyond the limits before anything is allocated for it.

    Args:
        dset: the open dataset.
        source: the file's name for messages.
        name: the field's name for messages.
        max_rows: most entries along the first axis (frames or patterns).
        max_row_items: most elements per entry (product of the other axes).
    """
    shape = tuple(int(s) for s in (dset.shape or ()))
    if len(shape) == 0 or len(shape) > MAX_NDIM:
        raise _fail(source, name, f"has shape {short(shape)}; expected 1 to {MAX_NDIM} axes")
    rows = shape[0]
    per_row = int(np.prod(shape[1:], dtype=object)) if len(shape) > 1 else 1
    if rows > max_rows or per_row > max_row_items:
        raise _fail(
            source,
            name,
            f"declares shape {short(shape)}; allowed: at most {max_rows} entries of at most "
            f"{max_row_items} values each",
        )
    nbytes = rows * per_row * int(dset.dtype.itemsize)
    if nbytes > MAX_FIELD_BYTES:
        raise _fail(
            source,
            name,
            f"declares {nbytes / 2**30:.1f} GiB (shape {short(shape)}); allowed: at most "
            f"{MAX_FIELD_BYTES / 2**30:.0f} GiB per field",
        )
    try:
        stored = int(dset.id.get_storage_size())
    except (OSError, RuntimeError, ValueError) as exc:
        raise _fail(
            source, name, f"has an unreadable storage size ({describe_error(exc)})"
        ) from None
    if nbytes > MAX_EXPANSION * stored + EXPANSION_SLACK:
        raise _fail(
            source,
            name,
            f"declares {nbytes} bytes (shape {short(shape)}) but stores only {stored}; allowed: "
            f"at most {MAX_EXPANSION}x the stored bytes (the file is truncated or crafted)",
        )


def read_dataset(
    f: h5py.File,
    source: str,
    path: str,
    dtype: np.dtype | type,
    label: str,
    max_rows: int,
    max_row_items: int,
) -> np.ndarray | None:
    """Read the array at ``path`` after the link, storage, dtype and size checks.

    Args:
        f: the open file.
        source: the file's name for messages.
        path: the field's HDF5 path, e.g. ``"patterns/src"``.
        dtype: the dtype the field must have (checked before reading).
        label: the field's name in dtype messages (as :func:`dataset.validate` names it).
        max_rows: most entries along the first axis (:func:`check_declared_size`).
        max_row_items: most values per entry (:func:`check_declared_size`).

    Returns:
        The array, or ``None`` when ``path`` does not exist.
    """
    obj = get_object(f, source, path)
    if obj is None:
        return None
    if not isinstance(obj, h5py.Dataset):
        raise _fail(source, path, f"is a {type(obj).__name__}; expected an array")
    check_storage(obj, source, path)
    want = np.dtype(dtype)
    try:
        got = obj.dtype
    except (OSError, RuntimeError, ValueError, TypeError) as exc:
        raise _fail(source, path, f"has an unreadable dtype ({describe_error(exc)})") from None
    if got != want:
        raise _fail(source, label, f"has dtype {str(got)[:60]}; expected {want}")
    check_declared_size(obj, source, path, max_rows, max_row_items)
    try:
        arr = obj[()]
    except MemoryError:
        raise _fail(source, path, "does not fit in memory") from None
    except (OSError, RuntimeError, ValueError, TypeError, KeyError) as exc:
        raise _fail(
            source,
            path,
            f"cannot be read ({describe_error(exc)}); the file is corrupted (e.g. a damaged "
            "compressed chunk) or truncated",
        ) from None
    return np.asarray(arr)


def read_attr(
    obj: h5py.Group | h5py.Dataset, source: str, name: str, expected: type | tuple[type, ...]
) -> Any:
    """The scalar attribute ``name`` of ``obj``, checked to be of type ``expected``.

    ``str`` attributes may be stored as UTF-8 bytes (fixed-length strings from C writers);
    NumPy scalars become Python ones. A missing attribute is ``None``.

    Raises:
        DatasetError: an attribute that is not a scalar, cannot be read, or has another type.
    """
    try:
        if name not in obj.attrs:
            return None
        attr_id = h5py.h5a.open(obj.id, name.encode())
        if attr_id.shape != ():
            raise _fail(
                source, name, f"is an attribute of shape {short(attr_id.shape)}; expected a scalar"
            )
        value = obj.attrs[name]
    except DatasetError:
        raise
    except (OSError, RuntimeError, ValueError, TypeError, KeyError) as exc:
        raise _fail(source, name, f"is an unreadable attribute ({describe_error(exc)})") from None
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bytes) and str in _as_tuple(expected):
        try:
            value = value.decode("utf-8")
        except UnicodeDecodeError:
            raise _fail(source, name, "is not UTF-8 text; expected a str") from None
    types = _as_tuple(expected)
    if isinstance(value, bool) and bool not in types or not isinstance(value, types):
        names = " or ".join(t.__name__ for t in types)
        raise _fail(
            source, name, f"is a {type(value).__name__} ({short(value)}); expected a {names}"
        )
    return value


def _as_tuple(expected: type | tuple[type, ...]) -> tuple[type, ...]:
    return expected if isinstance(expected, tuple) else (expected,)

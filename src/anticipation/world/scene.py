"""Scenes: what the Pioneer world contains (bricks, an optional oval border, the robot's pose).

World frame (docs/scenes.md): x forward at heading 0, y left, z up; metres; angles in radians in
code and degrees in files.

The YAML format (docs/scenes.md, "Format")::

    name: dead-end-a                 # free text (required)
    description: P1 Fig. 11, ...     # free text (optional)
    label: dead_end                  # optional: dead_end | passage | center | not_center | none
    distance_m: 0.45                 # optional: robot's front to the obstacle ahead (m)
    robot: {x: 0.0, y: 0.0, heading_deg: 0.0}      # required
    bricks:                                         # required (may be empty)
      - {x: 0.6, y: 0.0, yaw_deg: 90.0, size: [0.24, 0.115, 0.071]}   # size optional: NF lying
    border: {shape: oval, a: 1.6, b: 1.1}           # optional

Validation (:func:`validate_scene`, run by every loader and by :func:`save_scene`) rejects
unknown keys, missing fields, wrong types, non-finite numbers, numbers out of their range
(positions within :data:`COORD_LIMIT_M`, sizes in :data:`SIZE_RANGE_M`, angles within
:data:`ANGLE_LIMIT_DEG`), more than :data:`MAX_BRICKS` bricks, overlapping bricks, a robot whose
footprint overlaps a brick, and a robot whose footprint is not inside the border. Every
:class:`~anticipation.errors.SceneError` names the source (file), the field and the allowed
values; a value quoted in a message is cut to at most 120 characters.

Files are read defensively (``_scene_limits``): regular files only, at most
:data:`MAX_SCENE_BYTES`, strict UTF-8, safe YAML without aliases or duplicate keys, nesting and
node count bounded. Overlaps are found on a grid, in memory linear in the number of bricks.

Overlap is decided exactly for the convex footprints (separating-axis theorem): two footprints
overlap when they share interior area deeper than :data:`OVERLAP_TOL_M` (1 nm); touching is
allowed, so bricks may be placed side by side.

Round trip: ``load_scene(save_scene(s, p)) == s`` for every scene whose angles came from degrees
(any scene loaded from a file or built from degrees with :func:`math.radians`), and
``scene_to_dict(scene_from_dict(d)) == d`` for a dict in canonical form (floats, all brick sizes
given). The file stores each angle as the shortest decimal degree value whose
:func:`math.radians` is exactly the angle in code; an angle in radians that is not the image of
any float number of degrees (float64 cannot represent every such angle) is written as the
nearest one, 1 ulp away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from anticipation._atomic import write_text_atomic
from anticipation.errors import SceneError
from anticipation.world._scene_limits import (
    ANGLE_LIMIT_DEG,
    COORD_LIMIT_M,
    MAX_BRICKS,
    MAX_SCENE_BYTES,  # noqa: F401  (re-exported: documented in the module docstring)
    SIZE_RANGE_M,
    brick_overlap_candidates,
    parse_scene_yaml,
    read_scene_text,
    short,
)
from anticipation.world.footprint import robot_polygon

NF_BRICK = (0.240, 0.115, 0.071)
"""German NF brick (Normalformat): length, width, height in metres."""

NF_ORIENTATIONS = {
    "lying": (0.240, 0.115, 0.071),
    "on_edge": (0.240, 0.071, 0.115),
    "on_end": (0.115, 0.071, 0.240),
}
"""An NF brick's ``size`` (length along yaw, width across, height) in its three resting poses."""

LABELS = ("dead_end", "passage", "center", "not_center", "none")
"""Allowed values of a scene's ``label`` (the verdicts of ``judge deadend`` and ``judge center``).
"""

BORDER_SHAPES = ("oval",)
"""Allowed values of ``border.shape``."""

OVERLAP_TOL_M = 1e-9
"""Penetration depth (m) above which two footprints count as overlapping (touching is allowed)."""

SCENES_DIR = Path(__file__).resolve().parent / "scenes"
"""Directory of the shipped scene files (package data)."""

GROUPS = ("p1-train", "p1-distance", "p1-deadend", "p2-circle")
"""Sub-directories of :data:`SCENES_DIR`, one per paper figure."""

_TOP_REQUIRED = ("name", "robot", "bricks")
_TOP_OPTIONAL = ("description", "label", "distance_m", "border")
_ROBOT_KEYS = ("x", "y", "heading_deg")
_BRICK_REQUIRED = ("x", "y", "yaw_deg")
_BRICK_OPTIONAL = ("size",)
_BORDER_KEYS = ("shape", "a", "b")


@dataclass(frozen=True)
class Pose:
    """Robot pose: rotation-axis position ``(x, y)`` (m) and ``heading`` (rad from +x, CCW)."""

    x: float
    y: float
    heading: float


@dataclass(frozen=True)
class Brick:
    """A box on the floor: centre ``(x, y)`` (m), ``yaw`` (rad), ``size`` (l, w, h; m).

    A lying NF brick is ``(0.24, 0.115, 0.071)``, on edge ``(0.24, 0.071, 0.115)``, on end
    ``(0.115, 0.071, 0.24)`` (length along the yaw direction, width across it, height up).
    """

    x: float
    y: float
    yaw: float
    size: tuple[float, float, float] = NF_BRICK

    def corners(self) -> list[tuple[float, float]]:
        """The footprint's four corners (counter-clockwise) in world coordinates."""
        hl, hw = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return [
            (self.x + c * dx - s * dy, self.y + s * dx + c * dy)
            for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
        ]


@dataclass(frozen=True)
class Border:
    """An oval arena border: an ellipse centred at the origin, semi-axes ``a`` (x) and ``b`` (y)."""

    a: float
    b: float
    shape: str = "oval"


@dataclass(frozen=True)
class Scene:
    """A whole scene.

    Attributes:
        name: free text.
        robot: the robot's pose.
        bricks: the obstacles.
        border: the arena border, if any (only the training arenas have one).
        label: optional ground truth, one of :data:`LABELS` or ``None``.
        distance_m: optional ground truth, from the robot's front to the obstacle ahead (m).
        description: free text, e.g. the source figure.
    """

    name: str
    robot: Pose
    bricks: tuple[Brick, ...] = field(default_factory=tuple)
    border: Border | None = None
    label: str | None = None
    distance_m: float | None = None
    description: str = ""


# --------------------------------------------------------------------------------------------
# Convex-polygon geometry (exact, vectorised); shared with ``robot.py``.
# --------------------------------------------------------------------------------------------


def brick_polygons(bricks: tuple[Brick, ...] | list[Brick]) -> np.ndarray:
    """Footprints of ``bricks`` as a float64 array ``(K, 4, 2)`` (corners counter-clockwise, m)."""
    if len(bricks) == 0:
        return np.zeros((0, 4, 2))
    arr = np.array([(b.x, b.y, b.yaw, b.size[0], b.size[1]) for b in bricks], dtype=float)
    return rectangles(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3], arr[:, 4])


def rectangles(
    x: np.ndarray, y: np.ndarray, yaw: np.ndarray, length: np.ndarray, width: np.ndarray
) -> np.ndarray:
    """Corners ``(K, 4, 2)`` of rectangles centred at ``(x, y)`` with ``yaw`` (rad).

    The corner order is front-left, rear-left, rear-right, front-right (counter-clockwise),
    "front" being the ``+length/2`` end along ``yaw``.
    """
    c, s = np.cos(yaw), np.sin(yaw)
    hl = np.asarray(length, dtype=float) / 2
    hw = np.asarray(width, dtype=float) / 2
    dx = np.stack([hl, -hl, -hl, hl], axis=-1)
    dy = np.stack([hw, hw, -hw, -hw], axis=-1)
    px = np.asarray(x, dtype=float)[..., None] + c[..., None] * dx - s[..., None] * dy
    py = np.asarray(y, dtype=float)[..., None] + s[..., None] * dx + c[..., None] * dy
    return np.stack([px, py], axis=-1)


def penetration_depth(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Separating-axis overlap of convex polygons ``p (..., n, 2)`` and ``q (..., m, 2)``.

    Returns the smallest overlap of the two polygons' projections over all edge normals of
    both (m). A value ``> 0`` means the polygons share interior (the value is then the
    minimum translation distance); ``<= 0`` means they are disjoint or touching (its magnitude
    is then a lower bound on their distance). Shapes broadcast over the leading axes.
    """
    lead = np.broadcast_shapes(p.shape[:-2], q.shape[:-2])
    p = np.broadcast_to(p, lead + p.shape[-2:])
    q = np.broadcast_to(q, lead + q.shape[-2:])
    axes = np.concatenate([_edge_normals(p), _edge_normals(q)], axis=-2)  # (..., n+m, 2)
    proj_p = np.einsum("...ad,...vd->...av", axes, p)
    proj_q = np.einsum("...ad,...vd->...av", axes, q)
    overlap = np.minimum(proj_p.max(-1), proj_q.max(-1)) - np.maximum(
        proj_p.min(-1), proj_q.min(-1)
    )
    return overlap.min(-1)


def _edge_normals(poly: np.ndarray) -> np.ndarray:
    """Unit normals of each edge of ``poly (..., n, 2)``, shape ``(..., n, 2)``."""
    edges = np.roll(poly, -1, axis=-2) - poly
    normals = np.stack([edges[..., 1], -edges[..., 0]], axis=-1)
    return normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def polygon_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Euclidean distance (m) between disjoint convex polygons ``p (..., n, 2)``, ``q (..., m, 2)``.

    The minimum over the vertex-to-edge distances in both directions, exact for disjoint
    convex polygons (0 when they touch or overlap: check :func:`penetration_depth` first).
    """
    d1 = _vertex_edge_distance(p, q)
    d2 = _vertex_edge_distance(q, p)
    dist = np.minimum(d1, d2)
    return np.where(penetration_depth(p, q) > 0, 0.0, dist)


def _vertex_edge_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Smallest distance from a vertex of ``p`` to an edge of ``q``."""
    a = q[..., None, :, :]  # (..., 1, m, 2) edge starts
    b = np.roll(q, -1, axis=-2)[..., None, :, :]
    v = p[..., :, None, :]  # (..., n, 1, 2)
    ab = b - a
    t = np.clip(((v - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(v - closest, axis=-1).min(axis=(-2, -1))


def inside_ellipse(points: np.ndarray, a: float, b: float) -> np.ndarray:
    """Whether ``points (..., 2)`` lie inside or on the ellipse ``(x/a)^2 + (y/b)^2 <= 1``."""
    return (points[..., 0] / a) ** 2 + (points[..., 1] / b) ** 2 <= 1.0


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _fail(source: str, field_name: str, problem: str, allowed: str) -> SceneError:
    return SceneError(f"{source}: field '{field_name}' {problem}; allowed: {allowed}")


_XY = (-COORD_LIMIT_M, COORD_LIMIT_M, "m")
_ANGLE = (-ANGLE_LIMIT_DEG, ANGLE_LIMIT_DEG, "deg")
_LENGTH = (0.0, COORD_LIMIT_M, "m")


def _number(
    value: Any,
    source: str,
    field_name: str,
    allowed: str,
    bounds: tuple[float, float, str] | None = None,
) -> float:
    """``value`` as a finite float (within ``bounds = (lo, hi, unit)`` if given)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(source, field_name, f"= {short(value)} is not a number", allowed)
    try:
        number = float(value)
    except OverflowError:  # an int beyond the float range
        allowed = _range_text(bounds) if bounds else allowed
        raise _fail(source, field_name, f"= {short(value)} is out of range", allowed) from None
    if not math.isfinite(number):
        raise _fail(source, field_name, f"= {short(value)} is not finite", allowed)
    if bounds is not None and not bounds[0] <= number <= bounds[1]:
        raise _fail(source, field_name, f"= {short(value)} is out of range", _range_text(bounds))
    return number


def _range_text(bounds: tuple[float, float, str]) -> str:
    lo, hi, unit = bounds
    return f"a number from {lo:g} to {hi:g} ({unit})"


def _key(key: Any) -> str:
    return key if isinstance(key, str) and len(key) <= 60 else short(key)


def _mapping(value: Any, source: str, field_name: str, required, optional=()) -> dict:
    keys = ", ".join(required) + (f" (optional: {', '.join(optional)})" if optional else "")
    if not isinstance(value, dict):
        raise _fail(
            source,
            field_name or "<document>",
            f"= {short(value)} is not a mapping",
            f"a mapping of keys {keys}",
        )
    prefix = f"{field_name}." if field_name else ""
    for key in value:
        if key not in required and key not in optional:
            raise _fail(source, f"{prefix}{_key(key)}", "is an unknown key", f"keys {keys}")
    for key in required:
        if key not in value:
            raise _fail(source, f"{prefix}{key}", "is missing", f"keys {keys}")
    return value


def _angle_from_deg(deg: float) -> float:
    return math.radians(deg)


def _angle_to_deg(rad: float) -> float:
    """The shortest float number of degrees ``d`` with ``math.radians(d) == rad`` (see module)."""
    d0 = math.degrees(rad)
    best = None
    candidates = [d0]
    lo = hi = d0
    for _ in range(8):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        candidates += [lo, hi]
    for d in candidates:
        if math.radians(d) == rad and (best is None or len(repr(d)) < len(repr(best))):
            best = d
    return d0 if best is None else best


def scene_from_dict(d: Any, source: str = "<dict>") -> Scene:
    """Build and validate a :class:`Scene` from the YAML mapping ``d``.

    Args:
        d: the parsed YAML document (see the module docstring for the format).
        source: what to name in error messages (the file path, or ``"<dict>"``).

    Raises:
        SceneError: on any violation of the format or of the geometry (see :func:`validate_scene`).
    """
    d = _mapping(d, source, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    name = d["name"]
    if not isinstance(name, str):
        raise _fail(source, "name", f"= {short(name)} is not a string", "free text")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise _fail(source, "description", f"= {short(description)} is not a string", "free text")
    label = d.get("label")
    if label is not None and not (isinstance(label, str) and label in LABELS):
        raise _fail(source, "label", f"= {short(label)} is not a known label", ", ".join(LABELS))
    distance_m = d.get("distance_m")
    if distance_m is not None:
        distance_m = _number(distance_m, source, "distance_m", "a finite number >= 0 (m)")
        if distance_m < 0:
            raise _fail(source, "distance_m", f"= {distance_m!r} is negative", "a number >= 0 (m)")
        if distance_m > COORD_LIMIT_M:
            raise _fail(
                source, "distance_m", f"= {distance_m!r} is out of range", _range_text(_LENGTH)
            )

    r = _mapping(d["robot"], source, "robot", _ROBOT_KEYS)
    robot = Pose(
        _number(r["x"], source, "robot.x", "a finite number (m)", _XY),
        _number(r["y"], source, "robot.y", "a finite number (m)", _XY),
        _angle_from_deg(
            _number(r["heading_deg"], source, "robot.heading_deg", "a finite number (deg)", _ANGLE)
        ),
    )

    raw_bricks = d["bricks"]
    if not isinstance(raw_bricks, list):
        raise _fail(source, "bricks", f"= {short(raw_bricks)} is not a list", "a list of bricks")
    _check_count(len(raw_bricks), source)
    bricks = []
    size_allowed = "three finite numbers > 0 [length, width, height] (m)"
    for i, rb in enumerate(raw_bricks):
        f = f"bricks[{i}]"
        rb = _mapping(rb, source, f, _BRICK_REQUIRED, _BRICK_OPTIONAL)
        size = rb.get("size", list(NF_BRICK))
        if not isinstance(size, list | tuple) or len(size) != 3:
            raise _fail(source, f"{f}.size", f"= {short(size)} is not a list of 3", size_allowed)
        size = tuple(_number(s, source, f"{f}.size", size_allowed) for s in size)
        if min(size) <= 0:
            raise _fail(source, f"{f}.size", f"= {list(size)!r} has a size <= 0", size_allowed)
        if not SIZE_RANGE_M[0] <= min(size) <= max(size) <= SIZE_RANGE_M[1]:
            raise _fail(
                source,
                f"{f}.size",
                f"= {short(list(size))} is out of range",
                f"three numbers from {SIZE_RANGE_M[0]:g} to {SIZE_RANGE_M[1]:g} "
                "[length, width, height] (m)",
            )
        bricks.append(
            Brick(
                _number(rb["x"], source, f"{f}.x", "a finite number (m)", _XY),
                _number(rb["y"], source, f"{f}.y", "a finite number (m)", _XY),
                _angle_from_deg(
                    _number(rb["yaw_deg"], source, f"{f}.yaw_deg", "a finite number (deg)", _ANGLE)
                ),
                size,
            )
        )

    border = None
    if d.get("border") is not None:
        rb = _mapping(d["border"], source, "border", _BORDER_KEYS)
        shape = rb["shape"]
        if not (isinstance(shape, str) and shape in BORDER_SHAPES):
            raise _fail(
                source, "border.shape", f"= {short(shape)} is unknown", ", ".join(BORDER_SHAPES)
            )
        semi = []
        for key in ("a", "b"):
            v = _number(rb[key], source, f"border.{key}", "a finite number > 0 (m)", _LENGTH)
            if v <= 0:
                raise _fail(source, f"border.{key}", f"= {v!r} is not > 0", "a number > 0 (m)")
            semi.append(v)
        border = Border(semi[0], semi[1], shape)

    scene = Scene(
        name=name,
        robot=robot,
        bricks=tuple(bricks),
        border=border,
        label=label,
        distance_m=distance_m,
        description=description,
    )
    validate_scene(scene, source)
    return scene


def _check_count(n: int, source: str) -> None:
    if n > MAX_BRICKS:
        raise _fail(source, "bricks", f"has {n} bricks", f"at most {MAX_BRICKS} bricks")


def _check_ranges(scene: Scene, source: str) -> None:
    """Every number of ``scene`` finite and within the bounds that files obey.

    Scenes built in code get the same bounds: huge sizes would overflow the overlap test.
    """
    rows = [("robot", scene.robot.x, scene.robot.y, scene.robot.heading, (0.0, 0.0, 0.0))]
    rows += [(f"bricks[{i}]", b.x, b.y, b.yaw, b.size) for i, b in enumerate(scene.bricks)]
    values = np.array([(x, y, yaw, *size) for _, x, y, yaw, size in rows], dtype=float)
    size_lo, size_hi = SIZE_RANGE_M
    lim = [COORD_LIMIT_M, COORD_LIMIT_M, math.radians(ANGLE_LIMIT_DEG)]
    ok = np.isfinite(values).all(axis=1) & (np.abs(values[:, :3]) <= lim).all(axis=1)
    ok[1:] &= ((values[1:, 3:] >= size_lo) & (values[1:, 3:] <= size_hi)).all(axis=1)
    bad = np.flatnonzero(~ok)
    if bad.size:
        what, x, y, angle, size = rows[int(bad[0])]
        ranges = f"x, y within +-{COORD_LIMIT_M:g} m, angle within +-{ANGLE_LIMIT_DEG:g} deg"
        if what != "robot":
            ranges += f", size from {size_lo:g} to {size_hi:g} m"
        raise _fail(
            source,
            what,
            f"= (x {short(x)}, y {short(y)}, angle {short(angle)} rad, size {short(size)}) "
            "is out of range",
            f"finite numbers: {ranges}",
        )
    if scene.border is not None:
        for key in ("a", "b"):
            v = float(getattr(scene.border, key))
            if not 0 < v <= COORD_LIMIT_M:
                raise _fail(
                    source, f"border.{key}", f"= {short(v)} is out of range", _range_text(_LENGTH)
                )


def validate_scene(scene: Scene, source: str = "<scene>") -> None:
    """Check the numbers and the geometry of ``scene``: in range, no overlaps, robot inside.

    Overlapping bricks are found on a grid (``_scene_limits.brick_overlap_candidates``), in
    memory linear in the number of bricks; of several overlapping pairs, the first one the
    grid scan meets is named (the same scene always names the same pair).

    Args:
        scene: the scene to check.
        source: what to name in error messages.

    Raises:
        SceneError: more than :data:`MAX_BRICKS` bricks, a number out of range, two bricks
            overlap, the robot's footprint overlaps a brick, or a corner of the robot's
            footprint lies outside the border.
    """
    _check_count(len(scene.bricks), source)
    _check_ranges(scene, source)
    polys = brick_polygons(scene.bricks)
    k = len(polys)
    rects = np.array([(b.x, b.y, b.yaw, b.size[0] / 2, b.size[1] / 2) for b in scene.bricks])
    for i, j in brick_overlap_candidates(rects.reshape(-1, 5), polys):
        depth = penetration_depth(polys[i], polys[j])
        bad = np.flatnonzero(depth > OVERLAP_TOL_M)
        if bad.size:
            best = bad[np.argmin(i[bad] * k + j[bad])]
            raise _fail(
                source,
                f"bricks[{int(j[best])}]",
                f"overlaps bricks[{int(i[best])}] by {float(depth[best]):.4g} m",
                "bricks that touch at most (move one of them apart)",
            )
    rp = robot_polygon(scene.robot)
    if k:
        depth = penetration_depth(np.broadcast_to(rp, polys.shape), polys)
        bad = np.nonzero(depth > OVERLAP_TOL_M)[0]
        if bad.size:
            b = int(bad[0])
            raise _fail(
                source,
                "robot",
                f"footprint overlaps bricks[{b}] by {depth[b]:.4g} m",
                "a pose whose 0.626 x 0.505 m footprint is clear of every brick",
            )
    if scene.border is not None:
        a, b = scene.border.a, scene.border.b
        if not inside_ellipse(rp, a, b).all():
            raise _fail(
                source,
                "robot",
                f"footprint at ({scene.robot.x:g}, {scene.robot.y:g}) leaves the border",
                f"a pose whose footprint lies inside the ellipse (x/{a:g})^2 + (y/{b:g})^2 <= 1",
            )


# --------------------------------------------------------------------------------------------
# Dict / YAML I/O
# --------------------------------------------------------------------------------------------


def scene_to_dict(scene: Scene) -> dict:
    """The canonical YAML mapping of ``scene`` (inverse of :func:`scene_from_dict`).

    Optional fields that are unset (``None``, empty description) are left out.
    """
    d: dict[str, Any] = {"name": scene.name}
    if scene.description:
        d["description"] = scene.description
    if scene.label is not None:
        d["label"] = scene.label
    if scene.distance_m is not None:
        d["distance_m"] = float(scene.distance_m)
    d["robot"] = {
        "x": float(scene.robot.x),
        "y": float(scene.robot.y),
        "heading_deg": _angle_to_deg(float(scene.robot.heading)),
    }
    d["bricks"] = [
        {
            "x": float(b.x),
            "y": float(b.y),
            "yaw_deg": _angle_to_deg(float(b.yaw)),
            "size": [float(s) for s in b.size],
        }
        for b in scene.bricks
    ]
    if scene.border is not None:
        d["border"] = {
            "shape": scene.border.shape,
            "a": float(scene.border.a),
            "b": float(scene.border.b),
        }
    return d


def _flow(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=math.inf, sort_keys=False).strip()


def _block_scalar(key: str, value: Any) -> str:
    """``key: value`` as YAML; readable Unicode where it survives loading, escapes otherwise."""
    for allow_unicode in (True, False):
        text = yaml.safe_dump({key: value}, sort_keys=False, width=96, allow_unicode=allow_unicode)
        if yaml.safe_load(text) == {key: value}:
            break
    return text.rstrip("\n").removesuffix("\n...")


def dump_scene(scene: Scene) -> str:
    """The YAML text of ``scene``: one line per brick, block style for the rest."""
    d = scene_to_dict(scene)
    lines = []
    for key, value in d.items():
        if key == "bricks":
            if value:
                lines.append("bricks:")
                lines += [f"  - {_flow(b)}" for b in value]
            else:
                lines.append("bricks: []")
        elif isinstance(value, dict):
            lines.append(f"{key}: {_flow(value)}")
        else:
            lines.append(_block_scalar(key, value))
    return "\n".join(lines) + "\n"


def save_scene(scene: Scene, path: str | Path) -> Path:
    """Validate ``scene`` and write it to ``path`` as YAML, atomically.

    Returns:
        The path written.

    Raises:
        SceneError: the scene is invalid (nothing is written then).
    """
    path = Path(path)
    validate_scene(scene, str(path))
    text = dump_scene(scene)
    if scene_from_dict(yaml.safe_load(text), str(path)) != scene:  # pragma: no cover - guard
        raise SceneError(f"{path}: the scene does not survive a YAML round trip; please report")
    return write_text_atomic(path, text)


def load_scene(path: str | Path) -> Scene:
    """Load and validate the scene file at ``path``.

    Only a regular file of at most :data:`MAX_SCENE_BYTES` is read, as UTF-8; its YAML is
    loaded safely, without aliases or duplicate keys (see ``_scene_limits``).

    Raises:
        SceneError: the file is missing, unreadable, not a regular file, too large, not UTF-8,
            not YAML within the limits, or describes an invalid scene.
    """
    path = Path(path)
    text = read_scene_text(path)
    return scene_from_dict(parse_scene_yaml(text, str(path)), str(path))


def shipped_scene_paths(group: str | None = None) -> list[Path]:
    """Paths of the scene files shipped with the package, sorted.

    Args:
        group: one of :data:`GROUPS` (a sub-directory of ``world/scenes``), or ``None`` for all.

    Raises:
        SceneError: ``group`` is not a known group.
    """
    if group is None:
        return sorted(SCENES_DIR.glob("*/*.yaml"))
    if group not in GROUPS:
        raise SceneError(f"shipped scenes: unknown group {group!r}; allowed: {', '.join(GROUPS)}")
    return sorted((SCENES_DIR / group).glob("*.yaml"))


def load_shipped(name: str) -> Scene:
    """Load a shipped scene by ``"group/stem"`` (e.g. ``"p2-circle/circle"``) or by a unique stem.

    A trailing ``.yaml`` is accepted.

    Raises:
        SceneError: no shipped scene, or more than one, has that name.
    """
    key = name.removesuffix(".yaml")
    paths = shipped_scene_paths()
    names = {f"{p.parent.name}/{p.stem}": p for p in paths}
    if key in names:
        return load_scene(names[key])
    matches = [p for p in paths if p.stem == key]
    if len(matches) == 1:
        return load_scene(matches[0])
    problem = "is ambiguous" if matches else "is not a shipped scene"
    raise SceneError(f"shipped scenes: {name!r} {problem}; allowed: {', '.join(sorted(names))}")


def p2_circle_scene() -> Scene:
    """P2 Fig. 1: the shipped circle of 15 bricks (inner diameter 1.80 m), robot at the centre."""
    return load_shipped("p2-circle/circle")

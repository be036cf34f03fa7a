"""The papers' random-exploration protocols, run in the simulated Pioneer world.

The forward models learn only from the robot's own exploration (P1 §3.1, P2 §2.2); each protocol
here is a small object whose defaults are the paper's parameters and whose :meth:`run` drives a
:class:`~anticipation.world.pioneer.PioneerWorld`, senses each image the robot takes and returns
a :class:`~anticipation.explore.dataset.Dataset`.

=============  =========  ======================================================================
protocol       paper      what it does
=============  =========  ======================================================================
``p1``         P1 §3.1    constant-velocity sequences of at most five 2 s intervals in the four
                          training arenas, velocities from :func:`p1_velocity_set`; no image at
                          the start of a sequence; zero-velocity patterns from the first image
``p2-train``   P2 §2.2    series of up to six images 2 s apart after a 1 s acceleration phase in
                          the 15-brick circle, velocities from :func:`p2_velocity_set`, near an
                          obstacle only forward or backward, otherwise balanced by favouring the
                          rarer pairs; intervals whose speed deviated > 10 mm/s are discarded
``p2-test``    P2 §2.3    series of eight intervals from standstill with a new command each
                          interval (|Δv| < 80 mm/s per wheel), the first interval discarded, the
                          obstacle reflexes of §2.3, a deviating series discarded whole
=============  =========  ======================================================================

Decisions come from the robot's own senses, never from ground truth: P1's "too close" rule
reads the retina image (:func:`retina_clearance`), P2's rules read the ten sector distances
(:func:`sector_clearance`). Ground truth is used only (a) to put the robot down at a clear random
spot at the start of each chunk, as an experimenter would, and (b) for bookkeeping: the
simulator stops the robot where it touches a brick or the arena border (a *contact*); that
interval is discarded, the sequence ends, and the event is recorded in the metadata. After a
contact the robot's bumper tells it which side touched (front when it was driving forward,
rear when backward), and the next sequence moves away from it.

Measured wheel speeds (the dataset's ``executed``) are the world's noisy executed speeds scaled
by the share of the interval the robot actually moved (a wheel stalled at a contact reads less),
which is what P2's 10 mm/s deviation rules test.

Collection is split into chunks with their own child seeds (``SeedSequence(seed).spawn``): the
result depends only on the seed and the parameters, and an interrupted run resumes from a
checkpoint directory beside the output (``OUT.partial/``, removed on success). The output file
itself appears atomically, so an interruption never leaves a half-written dataset.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from tqdm.auto import tqdm

from anticipation import __version__
from anticipation._atomic import atomic_path, write_text_atomic
from anticipation.errors import ConfigError
from anticipation.explore.dataset import Dataset, new_metadata, save_dataset

SCALES = ("tiny", "quick", "paper")
"""``tiny``: the end-to-end test (a few hundred patterns, seconds); ``quick``: minutes on
2 cores; ``paper``: the papers' amounts."""

SPEED_STEP_MM_S = 20.0
"""Velocity grid step (mm/s): P1 §3.1 and P2 §2.2 use multiples of 20 mm/s."""


# ============================================================================ velocity sets
def p1_velocity_set() -> np.ndarray:
    """P1 §3.1's velocity pairs ``(v_L, v_R) = (20 i, 20 j)`` mm/s, float64 ``(38, 2)``.

    ``i, j`` in ``-3..3`` with ``|i| + |j| > 0`` and ``(i j >= 0 or (|i| < 3 and |j| < 3))``:
    the last condition drops fast turns (opposite signs with one wheel at ±60 mm/s), for which
    P1's MLP failed (P1 §3.3). 48 non-zero pairs minus 10 fast turns = 38.
    """
    out = [
        (SPEED_STEP_MM_S * i, SPEED_STEP_MM_S * j)
        for i in range(-3, 4)
        for j in range(-3, 4)
        if abs(i) + abs(j) > 0 and (i * j >= 0 or (abs(i) < 3 and abs(j) < 3))
    ]
    return np.array(out, dtype=np.float64)


def p2_velocity_set() -> np.ndarray:
    """P2 §2.2's pairs: each wheel in ``-60..60`` mm/s in steps of 20, without (0, 0): ``(48, 2)``."""
    out = [
        (SPEED_STEP_MM_S * i, SPEED_STEP_MM_S * j)
        for i in range(-3, 4)
        for j in range(-3, 4)
        if (i, j) != (0, 0)
    ]
    return np.array(out, dtype=np.float64)


def movement_class(v: np.ndarray) -> np.ndarray:
    """Class of each velocity pair ``(..., 2)``: 1 forward, -1 backward, 0 rotation (P2 §2.2).

    Forward: ``v_L v_R >= 0`` and ``v_L + v_R > 0``; backward: ``v_L v_R >= 0`` and
    ``v_L + v_R < 0``; rotation: ``v_L v_R < 0``. ``(0, 0)`` is class 0 too (not moving).
    """
    v = np.asarray(v, dtype=np.float64)
    prod, total = v[..., 0] * v[..., 1], v[..., 0] + v[..., 1]
    return np.where(prod >= 0, np.sign(total), 0).astype(np.int64)


# ============================================================================ clearances
@dataclass(frozen=True)
class Clearance:
    """Distances (px) from the robot's centre to the nearest obstacle, by direction.

    Attributes:
        front: nearest obstacle within ±54° of the heading (P1: the three frontal sectors).
        side: nearest obstacle at 54°..126° left or right.
        rear: nearest obstacle beyond ±126°.
        nearest: the overall nearest distance.
        nearest_bearing_deg: its bearing (deg, robot frame, + = left, 0 = ahead).
    """

    front: float
    side: float
    rear: float
    nearest: float
    nearest_bearing_deg: float


@functools.lru_cache(maxsize=16)
def _retina_geometry(h: int, w: int, row: float, col: float) -> tuple[np.ndarray, np.ndarray]:
    rr, cc = np.mgrid[0:h, 0:w].astype(float)
    fwd, left = row - rr, cc - col  # image up = robot forward; image right = robot left
    return np.hypot(fwd, left), np.degrees(np.arctan2(left, fwd))


def retina_clearance(
    frame: np.ndarray, center: tuple[float, float], threshold: float = 0.5
) -> Clearance:
    """P1's view of how close obstacles are, from one retina image (P1 §2, §4.2).

    ``front`` is the minimum of :func:`anticipation.sensing.retina.frontal_sectors` (left,
    front and right 36° sectors, as P1's judgments measure it); ``side``, ``rear`` and
    ``nearest`` use the same pixel distances in the other directions (image up = forward,
    image right = robot left; see :mod:`anticipation.sensing.retina`). Directions without an
    obstacle pixel read ``inf``.

    Args:
        frame: float ``(H, W)`` retina image in [0, 1], 1 = obstacle.
        center: ``(row, col)`` of the robot's centre (``Retina.robot_center``).
        threshold: obstacle threshold, default 0.5 (P1 §4.2's sectors use the same).
    """
    from anticipation.sensing.retina import frontal_sectors

    frame = np.asarray(frame)
    dist, bearing = _retina_geometry(*frame.shape, float(center[0]), float(center[1]))
    obstacle = frame >= threshold
    if not obstacle.any():
        return Clearance(math.inf, math.inf, math.inf, math.inf, 0.0)
    front = float(np.min(frontal_sectors(frame, center, threshold)))
    absb = np.abs(bearing)
    d = np.where(obstacle, dist, np.inf)
    # a sector without obstacle reports its farthest pixel: treat as free
    if not (obstacle & (absb < 54.0)).any():
        front = math.inf
    side = float(np.min(np.where((absb >= 54.0) & (absb <= 126.0), d, np.inf)))
    rear = float(np.min(np.where(absb > 126.0, d, np.inf)))
    k = int(np.argmin(d))
    return Clearance(front, side, rear, float(d.flat[k]), float(bearing.flat[k]))


def sector_clearance(sectors: np.ndarray, bearings_deg: np.ndarray) -> Clearance:
    """P2's view of how close obstacles are, from the ten sector distances (P2 §2.4).

    Args:
        sectors: float ``(10,)`` distances (camera px) per 36° sector.
        bearings_deg: ``(10,)`` centre bearing of each sector (deg, + = left), e.g.
            ``SectorSensor.sector_bearings_deg()`` (sector 0 ahead, clockwise).

    Returns:
        A :class:`Clearance`; ``front`` covers the sectors centred within ±54° (0, ±36°),
        ``side`` those at ±72° and ±108°, ``rear`` the others (±144°, 180°).
    """
    s = np.asarray(sectors, dtype=np.float64)
    b = (np.asarray(bearings_deg, dtype=np.float64) + 180.0) % 360.0 - 180.0
    absb = np.abs(b)
    front = float(s[absb < 54.0].min())
    side = float(s[(absb >= 54.0) & (absb <= 126.0)].min())
    rear = float(s[absb > 126.0].min())
    k = int(np.argmin(s))
    return Clearance(front, side, rear, float(s[k]), float(b[k]))


# ============================================================================ world & senses
WorldFactory = Callable[[Any, int], Any]
"""``(scene, seed) -> world`` with ``reset(pose)``, ``step(vl, vr, dt) -> MoveResult``,
``observe() -> uint8 (H, W, 3)`` and ``pose`` (see ``anticipation.world.pioneer``)."""


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, float | int | str | bool) or value is None:
        return value
    return repr(value)


def describe(obj: Any) -> dict[str, Any]:
    """Public scalar parameters of a camera or sensor, for the dataset metadata."""
    out: dict[str, Any] = {"class": f"{type(obj).__module__}.{type(obj).__qualname__}"}
    for key, value in sorted(vars(obj).items()):
        if key.startswith("_"):
            continue
        if isinstance(value, float | int | str | bool | tuple | list) or value is None:
            out[key] = _jsonable(value)
        elif hasattr(value, "__dict__") and key == "camera":
            out[key] = describe(value)
    return out


def _measured(res: Any, dt: float, window_s: float | None = None) -> np.ndarray:
    """Measured wheel speeds of an interval: executed speeds times the share of time moved.

    With ``window_s``, only the last ``window_s`` seconds count (P2 §2.3 monitors the last
    0.7 s).
    """
    ex = np.asarray(res.executed, dtype=np.float64)
    moved = dt if not res.contact else float(res.t_contact)
    if window_s is None:
        return ex * (moved / dt)
    start = dt - window_s
    return ex * float(np.clip((moved - start) / window_s, 0.0, 1.0))


def _random_clear_pose(scene: Any, rng: np.random.Generator, margin_m: float) -> Any:
    """A uniformly random pose whose footprint is clear of bricks by ``margin_m`` and inside.

    Inside means: inside the border when the scene has one, else within the disc around the
    scene's robot pose that reaches the nearest brick (P2's circle of bricks).
    """
    from anticipation.world.robot import brick_clearance, overlap
    from anticipation.world.scene import Pose

    if scene.border is not None:
        ax, by = scene.border.a, scene.border.b
        cx, cy, radius = 0.0, 0.0, None
    else:
        cx, cy = scene.robot.x, scene.robot.y
        corners = np.array([c for b in scene.bricks for c in b.corners()]).reshape(-1, 2)
        radius = float(np.hypot(corners[:, 0] - cx, corners[:, 1] - cy).min())
        ax = by = radius
    for _ in range(10_000):
        x, y = rng.uniform(-ax, ax), rng.uniform(-by, by)
        if radius is None:
            if (x / ax) ** 2 + (y / by) ** 2 > 1:
                continue
        elif math.hypot(x, y) > radius:
            continue
        pose = Pose(cx + x, cy + y, rng.uniform(-math.pi, math.pi))
        if overlap(scene, pose) is None and brick_clearance(scene, pose) >= margin_m:
            return pose
    raise ConfigError(
        f"scene {scene.name!r}: found no clear start pose with margin {margin_m} m; the scene "
        "leaves the robot no room"
    )


def default_world_factory(camera: Any, noise_mm_s: float) -> WorldFactory:
    """A factory of :class:`~anticipation.world.pioneer.PioneerWorld` with ``camera``."""

    def make(scene: Any, seed: int) -> Any:
        from anticipation.world.pioneer import PioneerWorld

        return PioneerWorld(scene, camera=camera, seed=seed, speed_noise_mm_s=noise_mm_s)

    return make


# ============================================================================ chunk records
@dataclass
class _Chunk:
    """What one chunk collected (frames local to the chunk, sequences numbered locally)."""

    frames: list[np.ndarray] = field(default_factory=list)
    poses: list[tuple[float, float, float]] = field(default_factory=list)
    rgb: list[np.ndarray] = field(default_factory=list)
    rows: list[tuple] = field(default_factory=list)  # (src, dst, cmd, executed, seq, step)
    contacts: list[dict] = field(default_factory=list)
    discarded: int = 0
    intervals: int = 0
    sequences: int = 0
    lengths: list[int] = field(default_factory=list)

    def add_frame(self, frame: np.ndarray, pose: Any, rgb: np.ndarray | None) -> int:
        self.frames.append(np.asarray(frame, dtype=np.float32))
        self.poses.append((float(pose.x), float(pose.y), float(pose.heading)))
        if rgb is not None:
            self.rgb.append(np.asarray(rgb, dtype=np.uint8))
        return len(self.frames) - 1

    def to_arrays(self, frame_shape: tuple[int, ...]) -> dict[str, np.ndarray]:
        rows = self.rows
        return {
            "frames": np.asarray(self.frames, np.float32).reshape(-1, *frame_shape),
            "frame_pose": np.asarray(self.poses, np.float64).reshape(-1, 3),
            "rgb": np.asarray(self.rgb, np.uint8) if self.rgb else np.zeros((0,), np.uint8),
            "src": np.asarray([r[0] for r in rows], np.int64),
            "dst": np.asarray([r[1] for r in rows], np.int64),
            "commands": np.asarray([r[2] for r in rows], np.float32).reshape(-1, 2),
            "executed": np.asarray([r[3] for r in rows], np.float32).reshape(-1, 2),
            "sequence": np.asarray([r[4] for r in rows], np.int64),
            "step": np.asarray([r[5] for r in rows], np.int64),
            "lengths": np.asarray(self.lengths, np.int64),
            "counts": np.array([self.discarded, self.intervals, self.sequences], np.int64),
            "contacts": np.frombuffer(json.dumps(self.contacts).encode(), dtype=np.uint8),
        }


# ============================================================================ base protocol
class _Protocol:
    """Shared machinery: chunks, seeds, checkpoints, progress, metadata.

    Subclasses set :attr:`name`, :attr:`kind`, :attr:`unit` and implement ``_plan`` (the list
    of chunks: ``(scene, amount)``) and ``_run_chunk``.
    """

    name: ClassVar[str]
    kind: ClassVar[str]
    unit: ClassVar[str]
    scale_sizes: ClassVar[dict[str, dict[str, Any]]]

    @classmethod
    def for_scale(cls, scale: str, **overrides: Any) -> _Protocol:
        """The protocol with the amounts of ``scale`` (tiny | quick | paper) and overrides."""
        if scale not in SCALES:
            raise ConfigError(f"{cls.__name__}: scale {scale!r}; allowed: one of {SCALES}")
        return cls(**{**cls.scale_sizes[scale], **overrides, "scale": scale})

    # --------------------------------------------------------------- parameters
    def params(self) -> dict[str, Any]:
        """The protocol's parameters (JSON-able), as recorded in the metadata."""
        return {
            f.name: _jsonable(getattr(self, f.name))
            for f in dataclasses.fields(self)  # type: ignore[arg-type]
            if f.name not in ("camera", "sensor")
        }

    def _scenes(self) -> list[Any]:
        from anticipation.world.scene import load_scene, load_shipped, shipped_scene_paths

        out = []
        for name in self.scenes:  # type: ignore[attr-defined]
            if "/" not in name and not name.endswith(".yaml"):
                paths = shipped_scene_paths(name)
                out.extend(load_scene(p) for p in paths)
            elif Path(name).suffix == ".yaml" and Path(name).exists():
                out.append(load_scene(name))
            else:
                out.append(load_shipped(name))
        if not out:
            raise ConfigError(f"{type(self).__name__}: 'scenes' = {self.scenes!r} names no scene")  # type: ignore[attr-defined]
        return out

    def _camera_and_sensor(self) -> tuple[Any, Any]:
        from anticipation.world.omnicam import OmniCamera

        camera = self.camera if self.camera is not None else OmniCamera()  # type: ignore[attr-defined]
        sensor = self.sensor  # type: ignore[attr-defined]
        if sensor is None:
            if self.kind == "retina":
                from anticipation.sensing.retina import Retina

                sensor = Retina(camera)
            else:
                from anticipation.sensing.sectors import SectorSensor

                sensor = SectorSensor(camera)
        return camera, sensor

    # --------------------------------------------------------------- running
    def run(
        self,
        seed: int | np.random.Generator | None = 0,
        *,
        progress: bool = True,
        checkpoint_dir: str | os.PathLike | None = None,
        world_factory: WorldFactory | None = None,
    ) -> Dataset:
        """Collect the data in memory and return it as a :class:`Dataset`.

        Args:
            seed: the one seed of all randomness (start poses, velocities, speed noise, camera
                noise); a Generator is consumed once to draw the root entropy.
            progress: show a tqdm bar (in the protocol's unit: intervals, patterns or series).
            checkpoint_dir: directory for finished chunks; a later call with the same
                parameters and seed resumes from it. ``None``: no checkpoints.
            world_factory: ``(scene, seed) -> world`` replacing the default
                :class:`~anticipation.world.pioneer.PioneerWorld` (tests, other simulators).
        """
        if isinstance(seed, np.random.Generator):
            entropy = int(seed.integers(0, 2**63 - 1))
        elif seed is None:
            entropy = int(np.random.SeedSequence().entropy % (2**63 - 1))
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool) and seed >= 0:
            entropy = int(seed)
        else:
            raise ConfigError(f"{self.name}: seed {seed!r}; allowed: an int >= 0, a Generator or None")
        camera, sensor = self._camera_and_sensor()
        factory = world_factory or default_world_factory(camera, self.speed_noise_mm_s)  # type: ignore[attr-defined]
        scenes = self._scenes()
        plan = self._plan(scenes)
        children = np.random.SeedSequence(entropy).spawn(len(plan))
        key = self._fingerprint(entropy, camera, sensor)
        ckpt = Path(checkpoint_dir) if checkpoint_dir is not None else None
        if ckpt is not None:
            _prepare_checkpoint(ckpt, key)
        chunks: list[dict[str, np.ndarray]] = []
        total = sum(a for _, a in plan)
        bar = tqdm(total=total, disable=not progress or None, desc=self.name, unit=self.unit)
        try:
            for k, ((scene_idx, amount), child) in enumerate(zip(plan, children, strict=True)):
                path = None if ckpt is None else ckpt / f"chunk-{k:04d}.npz"
                if path is not None and path.exists():
                    with np.load(path) as z:
                        arrays = {n: z[n] for n in z.files}
                else:
                    rng = np.random.default_rng(child)
                    world = factory(scenes[scene_idx], int(rng.integers(0, 2**63 - 1)))
                    start = _random_clear_pose(scenes[scene_idx], rng, self.start_margin_m)  # type: ignore[attr-defined]
                    world.reset(start)
                    rec = self._run_chunk(world, sensor, rng, amount)
                    arrays = rec.to_arrays(self._frame_shape(sensor))
                    arrays["scene"] = np.array([scene_idx], np.int64)
                    if path is not None:
                        with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
                            np.savez(fh, **arrays)
                chunks.append(arrays)
                bar.update(amount)
        finally:
            bar.close()
        return self._assemble(chunks, scenes, entropy, camera, sensor, seed)

    def collect(
        self,
        out_path: str | os.PathLike,
        seed: int | np.random.Generator | None = 0,
        *,
        progress: bool = True,
        world_factory: WorldFactory | None = None,
        resume: bool = True,
    ) -> Path:
        """Collect and write the dataset to ``out_path`` (HDF5, atomically).

        Finished chunks are kept in ``OUT.partial/`` while the run lasts so that an interrupted
        run resumes (``resume=True``) where it stopped; the directory is removed on success.
        """
        out_path = Path(out_path)
        ckpt = out_path.with_name(out_path.name + ".partial") if resume else None
        ds = self.run(seed, progress=progress, checkpoint_dir=ckpt, world_factory=world_factory)
        save_dataset(ds, out_path)
        if ckpt is not None:
            shutil.rmtree(ckpt, ignore_errors=True)
        return out_path

    # --------------------------------------------------------------- helpers
    def _frame_shape(self, sensor: Any) -> tuple[int, ...]:
        if self.kind == "retina":
            n = int(getattr(sensor, "size", 40))
            return (n, n)
        return (10,)

    def _fingerprint(self, entropy: int, camera: Any, sensor: Any) -> str:
        blob = json.dumps(
            {
                "protocol": self.name,
                "params": self.params(),
                "seed": entropy,
                "camera": describe(camera),
                "sensor": describe(sensor),
                "version": __version__,
            },
            sort_keys=True,
        )
        return hashlib.sha256(blob.encode()).hexdigest()

    def _assemble(
        self,
        chunks: list[dict[str, np.ndarray]],
        scenes: list[Any],
        entropy: int,
        camera: Any,
        sensor: Any,
        seed: Any,
    ) -> Dataset:
        frames, poses, rgbs = [], [], []
        cols: dict[str, list[np.ndarray]] = {
            k: [] for k in ("src", "dst", "commands", "executed", "sequence", "step")
        }
        contacts, lengths, per_scene = [], [], {}
        f_off = s_off = 0
        discarded = intervals = sequences = 0
        for arrays in chunks:
            n_seq = int(arrays["counts"][2])
            frames.append(arrays["frames"])
            poses.append(arrays["frame_pose"])
            if arrays["rgb"].size:
                rgbs.append(arrays["rgb"])
            cols["src"].append(arrays["src"] + f_off)
            cols["dst"].append(arrays["dst"] + f_off)
            cols["sequence"].append(arrays["sequence"] + s_off)
            for k in ("commands", "executed", "step"):
                cols[k].append(arrays[k])
            for c in json.loads(bytes(arrays["contacts"]).decode() or "[]"):
                c["sequence"] += s_off
                c["scene"] = scenes[int(arrays["scene"][0])].name
                contacts.append(c)
            lengths.extend(arrays["lengths"].tolist())
            name = scenes[int(arrays["scene"][0])].name
            per_scene[name] = per_scene.get(name, 0) + int(arrays["src"].size)
            discarded += int(arrays["counts"][0])
            intervals += int(arrays["counts"][1])
            sequences += n_seq
            f_off += arrays["frames"].shape[0]
            s_off += n_seq
        commands = np.concatenate(cols["commands"])
        src, dst = np.concatenate(cols["src"]), np.concatenate(cols["dst"])
        zero = np.all(commands == 0, axis=1) & (src == dst)
        meta = new_metadata(
            self.name,
            int(entropy) if not isinstance(seed, int) else int(seed),
            kind=self.kind,
            paper_section=self.paper_section,  # type: ignore[attr-defined]
            params=self.params(),
            scenes=[s.name for s in scenes],
            camera=describe(camera),
            sensor=describe(sensor),
            stats={
                "patterns": int(src.size),
                "patterns_per_scene": per_scene,
                "zero_velocity_patterns": int(zero.sum()),
                "zero_velocity_share": float(zero.mean()) if src.size else 0.0,
                "intervals_driven": intervals,
                "sequences": sequences,
                "discarded": discarded,
                "contacts": len(contacts),
                "contacts_with_border": sum(c["with"] == "border" for c in contacts),
                "sequence_lengths": np.bincount(np.asarray(lengths, np.int64)).tolist()
                if lengths
                else [],
            },
            contacts=contacts,
        )
        return Dataset(
            frames=np.concatenate(frames),
            frame_pose=np.concatenate(poses),
            src=src,
            dst=dst,
            commands=commands,
            executed=np.concatenate(cols["executed"]),
            sequence=np.concatenate(cols["sequence"]),
            step=np.concatenate(cols["step"]),
            metadata=meta,
            rgb=np.concatenate(rgbs) if rgbs else None,
        )

    def _sense(self, world: Any, sensor: Any, rec: _Chunk) -> tuple[int, np.ndarray]:
        rgb = world.observe()
        frame = np.asarray(sensor.process(rgb), dtype=np.float32)
        idx = rec.add_frame(frame, world.pose, rgb if self.keep_rgb else None)  # type: ignore[attr-defined]
        return idx, frame

    def _plan(self, scenes: list[Any]) -> list[tuple[int, int]]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _run_chunk(self, world, sensor, rng, amount) -> _Chunk:  # pragma: no cover - abstract
        raise NotImplementedError


def _prepare_checkpoint(path: Path, key: str) -> None:
    """Create ``path`` for chunks of the run ``key``; drop chunks of a different run."""
    tag = path / "run.json"
    if path.exists():
        try:
            same = json.loads(tag.read_text("utf-8")).get("key") == key
        except (OSError, ValueError):
            same = False
        if not same:
            shutil.rmtree(path)
    path.mkdir(parents=True, exist_ok=True)
    if not tag.exists():
        write_text_atomic(tag, json.dumps({"key": key}))


def _split(total: int, parts: int) -> list[int]:
    base, extra = divmod(total, parts)
    return [base + (i < extra) for i in range(parts)]


def _chunked(per_scene: list[int], chunk: int) -> list[tuple[int, int]]:
    plan = []
    for s, amount in enumerate(per_scene):
        n = max(1, math.ceil(amount / chunk))
        plan.extend((s, a) for a in _split(amount, n) if a > 0)
    return plan


def _check(cls: str, name: str, value: Any, low: float, high: float, kind: type = float) -> None:
    ok = (
        not isinstance(value, bool)
        and isinstance(value, int | float if kind is float else int)
        and math.isfinite(value)
        and low <= value <= high
    )
    if not ok:
        what = "an int" if kind is int else "a number"
        raise ConfigError(
            f"{cls}: parameter {name!r} = {value!r}; allowed: {what} in [{low:g}, {high:g}]"
        )

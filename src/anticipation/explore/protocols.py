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
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from tqdm.auto import tqdm

from anticipation import __version__
from anticipation._atomic import atomic_path, write_text_atomic
from anticipation._json import jsonable as _jsonable
from anticipation.errors import ConfigError, ExperimentError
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
    """P2 §2.2's pairs: each wheel in ``-60..60`` mm/s, steps of 20, without (0, 0): ``(48, 2)``."""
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
        side: nearest obstacle at 54°..126° left or right (``min(left, right)``).
        rear: nearest obstacle beyond ±126°.
        nearest: the overall nearest distance.
        nearest_bearing_deg: its bearing (deg, robot frame, + = left, 0 = ahead).
        left: nearest obstacle at 54°..126° on the robot's left.
        right: nearest obstacle at 54°..126° on the robot's right.
    """

    front: float
    side: float
    rear: float
    nearest: float
    nearest_bearing_deg: float
    left: float = math.inf
    right: float = math.inf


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
    lateral = (absb >= 54.0) & (absb <= 126.0)
    left = float(np.min(np.where(lateral & (bearing > 0), d, np.inf)))
    right = float(np.min(np.where(lateral & (bearing < 0), d, np.inf)))
    rear = float(np.min(np.where(absb > 126.0, d, np.inf)))
    k = int(np.argmin(d))
    return Clearance(
        front, min(left, right), rear, float(d.flat[k]), float(bearing.flat[k]), left, right
    )


def sector_nearest(
    sectors: np.ndarray, bearings_deg: np.ndarray, near_px: float, near_astern_px: float
) -> tuple[float, float]:
    """P2's "too close" reading of the ten sector distances (P2 §2.2, §2.4).

    Each sector's distance is compared with its threshold: ``near_astern_px`` for the sector
    straight behind (centre beyond ±162°), where the robot's body hides the floor and the
    nearest visible edge of a brick stays at about the same distance for a while, ``near_px``
    for the others.

    Args:
        sectors: float ``(10,)`` distances (camera px).
        bearings_deg: ``(10,)`` centre bearing of each sector (deg, + = left), e.g.
            ``SectorSensor.sector_bearings_deg()``.
        near_px: threshold of the other sectors (px).
        near_astern_px: threshold of the sector straight behind (px).

    Returns:
        ``(urgency, bearing_deg)``: the smallest ratio distance / threshold (``<= 1`` means an
        obstacle is too close) and the centre bearing (deg, in (-180, 180]) of that sector.
    """
    s = np.asarray(sectors, dtype=np.float64)
    b = (np.asarray(bearings_deg, dtype=np.float64) + 180.0) % 360.0 - 180.0
    b = np.where(b == -180.0, 180.0, b)
    thr = np.where(np.abs(b) > 162.0, near_astern_px, near_px)
    ratio = s / thr
    k = int(np.argmin(ratio))
    return float(ratio[k]), float(b[k])


# ============================================================================ world & senses
WorldFactory = Callable[[Any, int], Any]
"""``(scene, seed) -> world`` with ``reset(pose)``, ``step(vl, vr, dt) -> MoveResult``,
``observe() -> uint8 (H, W, 3)`` and ``pose`` (see ``anticipation.world.pioneer``)."""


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


@dataclass
class PioneerFactory:
    """Picklable ``(scene, seed) -> PioneerWorld`` with a fixed camera and speed noise."""

    camera: Any
    speed_noise_mm_s: float = 6.0

    def __call__(self, scene: Any, seed: int) -> Any:
        """A :class:`~anticipation.world.pioneer.PioneerWorld` of ``scene`` seeded ``seed``."""
        from anticipation.world.pioneer import PioneerWorld

        return PioneerWorld(
            scene, camera=self.camera, seed=seed, speed_noise_mm_s=self.speed_noise_mm_s
        )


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
    stuck: int = 0  # contacts since the last free move
    rescues: int = 0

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
            "counts": np.array(
                [self.discarded, self.intervals, self.sequences, self.rescues], np.int64
            ),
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
        out = {
            f.name: _jsonable(getattr(self, f.name))
            for f in dataclasses.fields(self)  # type: ignore[arg-type]
            if f.name not in ("camera", "sensor", "scenes")
        }
        out["scenes"] = [
            s if isinstance(s, str) else str(getattr(s, "name", s))
            for s in self.scenes  # type: ignore[attr-defined]
        ]
        return out

    def _scenes(self) -> list[Any]:
        from anticipation.world.scene import load_scene, load_shipped, shipped_scene_paths

        out = []
        for name in self.scenes:  # type: ignore[attr-defined]
            if not isinstance(name, str | os.PathLike):
                out.append(name)  # a Scene object
            elif "/" not in str(name) and not str(name).endswith(".yaml"):
                paths = shipped_scene_paths(name)
                out.extend(load_scene(p) for p in paths)
            elif Path(name).suffix == ".yaml":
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
        workers: int = 1,
    ) -> Dataset:
        """Collect the data in memory and return it as a :class:`Dataset`.

        Args:
            seed: the one seed of all randomness (start poses, velocities, speed noise, camera
                noise); a Generator is consumed once to draw the root entropy.
            progress: show a tqdm bar (in the protocol's unit: intervals, patterns or series).
            checkpoint_dir: directory for finished chunks; a later call with the same
                parameters and seed resumes from it. ``None``: no checkpoints.
            world_factory: ``(scene, seed) -> world`` replacing the default
                :class:`~anticipation.world.pioneer.PioneerWorld` (tests, other simulators);
                must be picklable when ``workers > 1``.
            workers: processes collecting chunks in parallel (the result does not depend on
                it: every chunk has its own child seed).
        """
        _check(self.name, "workers", workers, 1, 256, int)
        if isinstance(seed, np.random.Generator):
            entropy = int(seed.integers(0, 2**63 - 1))
        elif seed is None:
            entropy = int(np.random.SeedSequence().entropy % (2**63 - 1))
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool) and seed >= 0:
            entropy = int(seed)
        else:
            raise ConfigError(
                f"{self.name}: seed {seed!r}; allowed: an int >= 0, a Generator or None"
            )
        camera, sensor = self._camera_and_sensor()
        factory = world_factory or PioneerFactory(camera, self.speed_noise_mm_s)  # type: ignore[attr-defined]
        scenes = self._scenes()
        plan = self._plan(scenes)
        children = np.random.SeedSequence(entropy).spawn(len(plan))
        key = self._fingerprint(entropy, camera, sensor)
        ckpt = Path(checkpoint_dir) if checkpoint_dir is not None else None
        if ckpt is not None:
            _prepare_checkpoint(ckpt, key)
        total = sum(a for _, a in plan)
        bar = tqdm(total=total, disable=not progress or None, desc=self.name, unit=self.unit)
        chunks: list[dict[str, np.ndarray] | None] = [None] * len(plan)
        todo = []
        for k, (scene_idx, amount) in enumerate(plan):
            path = None if ckpt is None else ckpt / f"chunk-{k:04d}.npz"
            if path is not None and path.exists():
                with np.load(path) as z:
                    chunks[k] = {n: z[n] for n in z.files}
                bar.update(amount)
            else:
                todo.append((k, path, (scenes[scene_idx], scene_idx, amount, children[k])))

        def done(k: int, path: Path | None, arrays: dict[str, np.ndarray]) -> None:
            if path is not None:
                with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
                    np.savez(fh, **arrays)
            chunks[k] = arrays
            bar.update(int(plan[k][1]))

        try:
            if workers > 1 and len(todo) > 1:
                with ProcessPoolExecutor(max_workers=workers) as pool:
                    futures = {
                        pool.submit(_chunk_job, self, factory, sensor, *job): (k, path)
                        for k, path, job in todo
                    }
                    for fut in as_completed(futures):
                        done(*futures[fut], fut.result())
            else:
                for k, path, job in todo:
                    done(k, path, _chunk_job(self, factory, sensor, *job))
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
        workers: int = 1,
    ) -> Path:
        """Collect and write the dataset to ``out_path`` (HDF5, atomically).

        Finished chunks are kept in ``OUT.partial/`` while the run lasts so that an interrupted
        run resumes (``resume=True``) where it stopped; the directory is removed on success.
        """
        out_path = Path(out_path)
        ckpt = out_path.with_name(out_path.name + ".partial") if resume else None
        ds = self.run(
            seed,
            progress=progress,
            checkpoint_dir=ckpt,
            world_factory=world_factory,
            workers=workers,
        )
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
        discarded = intervals = sequences = rescues = 0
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
            rescues += int(arrays["counts"][3])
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
                "rescues": rescues,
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


def _chunk_job(
    protocol: _Protocol,
    factory: WorldFactory,
    sensor: Any,
    scene: Any,
    scene_idx: int,
    amount: int,
    child: np.random.SeedSequence,
) -> dict[str, np.ndarray]:
    """Collect one chunk (module level so that worker processes can run it)."""
    rng = np.random.default_rng(child)
    world = factory(scene, int(rng.integers(0, 2**63 - 1)))
    world.reset(_random_clear_pose(scene, rng, protocol.start_margin_m))  # type: ignore[attr-defined]
    rec = protocol._run_chunk(world, sensor, rng, amount)
    arrays = rec.to_arrays(protocol._frame_shape(sensor))
    arrays["scene"] = np.array([scene_idx], np.int64)
    return arrays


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


STALL_FACTOR = 20
"""A chunk whose intervals plus sequences exceed ``max(100, STALL_FACTOR * amount)`` stops with
an error: the robot is making no progress (no room, or thresholds that block every move)."""


def _check_progress(rec: _Chunk, kept: int, amount: int, world: Any, name: str) -> None:
    limit = max(100, STALL_FACTOR * amount)
    if rec.intervals + rec.sequences >= limit and kept < amount:
        scene = getattr(getattr(world, "scene", None), "name", "?")
        raise ExperimentError(
            f"{name} in scene {scene!r}: {rec.intervals} intervals in {rec.sequences} "
            f"sequences gave {kept} of {amount} patterns; the robot makes no progress (check "
            "the scene's free space, or lower the blocking thresholds)"
        )


RESCUE_AFTER = 8
"""After this many contacts without a free move in between, the robot is wedged (e.g. two
corners against a ring of bricks, where every move touches): the experimenter puts it down
again at a random clear spot (counted as ``rescues`` in the metadata)."""


def _maybe_rescue(rec: _Chunk, world: Any, rng: np.random.Generator, margin: float) -> bool:
    if rec.stuck < RESCUE_AFTER:
        return False
    world.reset(_random_clear_pose(world.scene, rng, margin))
    rec.stuck = 0
    rec.rescues += 1
    return True


def _record_contact(rec: _Chunk, res: Any, seq: int, step: int, v: np.ndarray) -> None:
    rec.stuck += 1
    rec.contacts.append(
        {
            "sequence": seq,
            "step": step,
            "with": res.contact_with,
            "t_s": float(res.t_contact),
            "command": [float(v[0]), float(v[1])],
        }
    )


def _bumper_block(vset: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Velocities the bumper forbids after a contact while driving ``v`` (mask over ``vset``).

    Driving forward (``v_L + v_R > 0``), the front bumper touched: every pair that moves
    forward is forbidden, turning on the spot (``v_L + v_R = 0``) and backing off are not;
    driving backward, the mirror image. A contact while turning on the spot forbids turning
    on the spot.
    """
    total = vset.sum(axis=1)
    direction = np.sign(v[0] + v[1])
    if direction > 0:
        return total > 0
    if direction < 0:
        return total < 0
    return total == 0


# ============================================================================ P1
@dataclass
class P1Exploration(_Protocol):
    """P1 §3.1: random constant-velocity sequences in the four training arenas.

    In each arena (scene group ``p1-train``, P1 Fig. 3) the robot repeatedly draws a velocity
    pair uniformly from :func:`p1_velocity_set` and holds it for at most ``max_intervals`` 2 s
    intervals. No image is taken at the start of a sequence (the first interval depends on
    the acceleration); an image is taken at the end of every interval after that, and two
    consecutive images with the velocity form a pattern (``step`` = the interval's number,
    2..5). The first image of each sequence also forms a zero-velocity pattern (``step`` 0,
    ``src == dst``, command (0, 0)) -- P1 §3.1: "This inclusion improved the performance".

    The "too close" rule (P1 §3.1 cites Hoffmann & Möller 2004 = P2 §2.2 for it) reads only
    the retina image (:func:`retina_clearance`): a velocity is *blocked* when it would move
    the robot toward a close obstacle:

    * forward motion (``v_L + v_R > 0``) when the nearest obstacle in P1's three frontal
      sectors is ``<= front_px`` (default 6.3 px: with the default camera the frontal distance
      reads 5.3 px at 0-10 cm from the bumper, 6.3 px at 15 cm, 7.3 px at 20 cm, so sequences
      reach images at P1's judgment thresholds of 6-8 px and slightly inside them);
    * backward motion when an obstacle beyond ±126° reads ``<= rear_px`` (default 15 px; the
      body hides bricks closer than about 0.3 m behind, those at 0.3-0.55 m read 15.9-16.8 px
      and nearer-looking edges at ±144° 13-15 px);
    * turning on the spot (``v_L v_R < 0``) when the front reads ``<= turn_front_px``
      (5.5 px, about 10 cm) or a side (54°..126°) ``<= turn_side_px`` (9 px, a brick 0.1-0.2 m
      beside the robot reads 9.2-9.9 px), and any turn toward a side that reads
      ``<= turn_side_px``.

    A running sequence ends after an image on which its velocity is blocked; the next sequence
    draws only from unblocked velocities (P2 §2.2's "only forward or backward"). A contact
    (the simulator stops the robot where it touches a brick or the arena border, which the
    retina cannot see) ends the sequence and discards the interval; the bumper then forbids
    what :func:`_bumper_block` says, contact after contact, until the robot has moved freely
    for an interval (the body hides the floor right around the robot, so a touched brick
    may be out of view). If everything is forbidden, only the bumpers' word counts. The
    thresholds were chosen by sweeping them on the four arenas (600 patterns, seed 1): with
    (9 px, 15 px) about 10 % of the intervals end in a contact and 30 % of the patterns are
    zero-velocity ones; (10 px, 17 px) boxed the robot in (45 % contacts, 61 % zero velocity).

    Paper scale: 9 443 patterns in all (P1: "about 2 400 intervals" per arena, "in total
    9 443"), split evenly over the four arenas; since every sequence turns its first interval
    into the zero-velocity pattern, patterns and intervals agree up to the contacts. Short
    sequences near obstacles make the zero-velocity share large; ``max_zero_share`` caps it
    (a seeded random subset of each chunk's zero-velocity patterns is dropped and collection
    goes on until the target is met), default ``None`` = no cap, as in the paper.

    Args:
        scenes: scene groups, shipped names or YAML paths; default ``("p1-train",)``.
        patterns: patterns to collect (zero-velocity ones included), default 9 443.
        max_intervals: intervals per sequence at most, default 5.
        front_px, rear_px, turn_front_px, turn_side_px: the blocking thresholds (retina px).
        max_zero_share: cap on the zero-velocity share in [0, 1), or ``None``.
        speed_noise_mm_s: wheel-speed noise bound of the world (P1 §5: ±6 mm/s).
        keep_rgb: also store the raw camera frames.
        start_margin_m: clearance (m) of the random start pose of each chunk.
        chunk_patterns: patterns per checkpoint chunk.
        scale: label of the amount (tiny | quick | paper), recorded in the metadata.
        camera: an :class:`~anticipation.world.omnicam.OmniCamera` (default: a default one).
        sensor: a :class:`~anticipation.sensing.retina.Retina` (default: one for ``camera``).
    """

    name: ClassVar[str] = "p1"
    kind: ClassVar[str] = "retina"
    unit: ClassVar[str] = "pattern"
    paper_section: ClassVar[str] = "P1 §3.1"
    scale_sizes: ClassVar[dict[str, dict[str, Any]]] = {
        "tiny": {"patterns": 240},
        "quick": {"patterns": 4000},
        "paper": {"patterns": 9443},
    }

    scenes: tuple[str, ...] = ("p1-train",)
    patterns: int = 9443
    max_intervals: int = 5
    front_px: float = 6.3
    rear_px: float = 15.0
    turn_front_px: float = 5.5
    turn_side_px: float = 9.0
    max_zero_share: float | None = None
    speed_noise_mm_s: float = 6.0
    keep_rgb: bool = False
    start_margin_m: float = 0.15
    chunk_patterns: int = 600
    scale: str = "paper"
    camera: Any = None
    sensor: Any = None

    def __post_init__(self) -> None:
        n = type(self).__name__
        _check(n, "patterns", self.patterns, 1, 10**7, int)
        _check(n, "max_intervals", self.max_intervals, 2, 1000, int)
        for name in ("front_px", "rear_px", "turn_front_px", "turn_side_px"):
            _check(n, name, getattr(self, name), 0.0, 1e4)
        if self.max_zero_share is not None:
            _check(n, "max_zero_share", self.max_zero_share, 0.0, 0.999)
        _check(n, "speed_noise_mm_s", self.speed_noise_mm_s, 0.0, 100.0)
        _check(n, "start_margin_m", self.start_margin_m, 0.0, 1.0)
        _check(n, "chunk_patterns", self.chunk_patterns, 1, 10**7, int)
        self.scenes = tuple(self.scenes)

    def blocked(self, clearance: Clearance, vset: np.ndarray) -> np.ndarray:
        """Mask over ``vset (K, 2)``: velocities the image forbids (class docstring)."""
        total = vset.sum(axis=1)
        spin = movement_class(vset) == 0
        turn = vset[:, 1] - vset[:, 0]  # > 0: turning left (counter-clockwise)
        c = clearance
        out = (total > 0) & (c.front <= self.front_px)
        out |= (total < 0) & (c.rear <= self.rear_px)
        out |= spin & ((c.front <= self.turn_front_px) | (c.side <= self.turn_side_px))
        out |= (turn > 0) & (c.left <= self.turn_side_px)
        out |= (turn < 0) & (c.right <= self.turn_side_px)
        return out

    def _plan(self, scenes: list[Any]) -> list[tuple[int, int]]:
        return _chunked(_split(self.patterns, len(scenes)), self.chunk_patterns)

    def _run_chunk(self, world, sensor, rng, amount) -> _Chunk:
        rec = _Chunk()
        vset = p1_velocity_set()
        center = sensor.robot_center
        zero = np.zeros(2)
        frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
        bump = np.zeros(len(vset), dtype=bool)  # what the bumpers forbid until a free move
        while self._kept(rec) < amount:
            _check_progress(rec, self._kept(rec), amount, world, self.name)
            if _maybe_rescue(rec, world, rng, self.start_margin_m):
                bump[:] = False
                frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
            clear = retina_clearance(frame, center)
            if bump.all():  # every direction bumped: start over from the image alone
                bump[:] = False
            allowed = ~(self.blocked(clear, vset) | bump)
            if not allowed.any():  # boxed in: only the bumpers' word counts
                allowed = ~bump
            v = vset[rng.choice(np.flatnonzero(allowed))]
            seq = rec.sequences
            rec.sequences += 1
            moves = 0
            res = world.step(v[0], v[1], 2.0)  # interval 1: no image at its start
            rec.intervals += 1
            if res.contact:
                _record_contact(rec, res, seq, 1, v)
                bump |= _bumper_block(vset, v)
                frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
                rec.lengths.append(0)
                continue
            bump[:] = False  # moved freely for a whole interval
            rec.stuck = 0
            prev, frame = self._sense(world, sensor, rec)
            rec.rows.append((prev, prev, zero, zero, seq, 0))
            for step in range(2, self.max_intervals + 1):
                if self._kept(rec) >= amount:
                    break
                if self.blocked(retina_clearance(frame, center), v[None])[0]:
                    break  # too close: the sequence ends early
                res = world.step(v[0], v[1], 2.0)
                rec.intervals += 1
                if res.contact:
                    _record_contact(rec, res, seq, step, v)
                    rec.discarded += 1
                    bump |= _bumper_block(vset, v)
                    frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
                    break
                cur, frame = self._sense(world, sensor, rec)
                rec.rows.append((prev, cur, v, _measured(res, 2.0), seq, step))
                prev = cur
                moves += 1
            rec.lengths.append(moves)
        zero = [i for i, r in enumerate(rec.rows) if r[5] == 0]
        excess = len(zero) - _zero_allowance(len(rec.rows) - len(zero), self.max_zero_share)
        if excess > 0:  # the cap: drop a seeded random subset of the zero-velocity patterns
            drop = set(rng.choice(zero, size=excess, replace=False).tolist())
            rec.rows = [r for i, r in enumerate(rec.rows) if i not in drop]
        return rec

    def _kept(self, rec: _Chunk) -> int:
        """Patterns that count toward the target: all moves, zero-velocity ones up to the cap."""
        zero = sum(1 for r in rec.rows if r[5] == 0)
        moves = len(rec.rows) - zero
        return moves + min(zero, _zero_allowance(moves, self.max_zero_share))


def _zero_allowance(moves: int, max_share: float | None) -> int:
    """Most zero-velocity patterns beside ``moves`` others with a share ``<= max_share``."""
    if max_share is None:
        return 2**62
    return int(math.floor(max_share * moves / (1.0 - max_share) + 1e-9))


# ============================================================================ P2 training
@dataclass
class P2TrainExploration(_Protocol):
    """P2 §2.2: constant-velocity series in the circle of 15 bricks, balanced velocities.

    Each series draws a velocity pair from :func:`p2_velocity_set`, grants the robot a
    ``acceleration_s`` (1 s) acceleration phase, then records an image and one more after each
    2 s interval, up to ``max_images`` (6) images, i.e. five intervals (``step`` 1..5). The
    series ends early when an obstacle is too close (:func:`sector_nearest`, thresholds
    ``near_px`` and ``near_astern_px``) in the half the robot is moving toward
    (:meth:`allowed`). Then the next series may only move away: forward (``v_L v_R >= 0``,
    ``v_L + v_R > 0``) if the obstacle is behind (sector centres beyond ±90°), backward if it
    is ahead, the roomier way if both are. Otherwise the series draws from all 48 pairs,
    favouring the pairs that are rarer so far (weight ``(1 + max(0, mean count - count)) **
    balance_power``, ``balance=True``): near obstacles rotations (``v_L v_R < 0``) are
    impossible, so P2 chose them with a higher probability elsewhere "to
    adjust toward a balanced distribution" (P2 Fig. 4). An interval whose measured speed
    deviates from the command by more than ``max_deviation_mm_s`` (10 mm/s) on a wheel is
    discarded and ends the series (measured = executed x share of the interval moved, so a
    contact always trips it; the simulator's ±6 mm/s noise alone never does). A contact is
    recorded, and the bumper forbids moving toward it until a free move, as in
    :class:`P1Exploration`.

    Thresholds, measured with the default camera and sensor: a brick ahead reads 43 px at
    0-0.1 m from the bumper, 45 px at 0.15 m, 49 px at 0.2 m and 55 px at 0.3 m, a brick beside
    the robot 44.5 px at 0.1-0.3 m (``near_px`` = 46); straight behind, the body hides bricks
    closer than 0.3 m and the visible edge reads 47.8 px from 0.3 to 0.55 m and 48.9 px at 0.6 m
    (``near_astern_px`` = 48.5). In the circle's centre the robot reads 49-68 px. With
    ``near_px`` = 50 the robot counted as near in most of the circle, rotations were hardly
    ever allowed and made up 8 % of the patterns (2 000 patterns, seed 0); with 46 and
    ``balance_power`` 3 they make up 27 % (600 patterns; 18/48 = 37.5 % would be uniform) and
    every cell of the 7 x 7 histogram holds 3-29 patterns.

    Paper scale: 5 466 patterns (kept intervals).

    Args:
        scenes: default ``("p2-circle",)``.
        patterns: kept intervals to collect, default 5 466.
        max_images: images per series at most, default 6 (five intervals).
        acceleration_s: unrecorded start of each series (s), default 1.0.
        near_px, near_astern_px: too-close thresholds (camera px).
        max_deviation_mm_s: discard threshold (mm/s), default 10.
        balance: favour rarer velocity pairs, default True.
        balance_power: exponent of the balancing weight, default 3.
        speed_noise_mm_s, keep_rgb, start_margin_m, scale, camera: as for
            :class:`P1Exploration`.
        chunk_patterns: patterns per checkpoint chunk.
        sensor: a :class:`~anticipation.sensing.sectors.SectorSensor`.
    """

    name: ClassVar[str] = "p2-train"
    kind: ClassVar[str] = "sectors"
    unit: ClassVar[str] = "pattern"
    paper_section: ClassVar[str] = "P2 §2.2"
    scale_sizes: ClassVar[dict[str, dict[str, Any]]] = {
        "tiny": {"patterns": 150},
        "quick": {"patterns": 2000},
        "paper": {"patterns": 5466},
    }

    scenes: tuple[str, ...] = ("p2-circle",)
    patterns: int = 5466
    max_images: int = 6
    acceleration_s: float = 1.0
    near_px: float = 46.0
    near_astern_px: float = 48.5
    max_deviation_mm_s: float = 10.0
    balance: bool = True
    balance_power: float = 3.0
    speed_noise_mm_s: float = 6.0
    keep_rgb: bool = False
    start_margin_m: float = 0.15
    chunk_patterns: int = 500
    scale: str = "paper"
    camera: Any = None
    sensor: Any = None

    def __post_init__(self) -> None:
        n = type(self).__name__
        _check(n, "patterns", self.patterns, 1, 10**7, int)
        _check(n, "max_images", self.max_images, 2, 1000, int)
        _check(n, "acceleration_s", self.acceleration_s, 0.0, 60.0)
        _check(n, "near_px", self.near_px, 0.0, 1e4)
        _check(n, "near_astern_px", self.near_astern_px, 0.0, 1e4)
        _check(n, "max_deviation_mm_s", self.max_deviation_mm_s, 0.0, 1e3)
        _check(n, "balance_power", self.balance_power, 0.0, 10.0)
        _check(n, "speed_noise_mm_s", self.speed_noise_mm_s, 0.0, 100.0)
        _check(n, "start_margin_m", self.start_margin_m, 0.0, 1.0)
        _check(n, "chunk_patterns", self.chunk_patterns, 1, 10**7, int)
        self.scenes = tuple(self.scenes)

    def allowed(self, sectors: np.ndarray, bearings: np.ndarray, vset: np.ndarray) -> np.ndarray:
        """Mask over ``vset``: what P2 §2.2 allows given the current sector image.

        With ``a`` and ``b`` the urgencies (distance / threshold, :func:`sector_nearest`) of the
        half ahead (sector centres within ±90°) and the half behind: forward pairs need
        ``a > 1`` (nothing too close ahead), backward pairs ``b > 1``, rotations both. When
        both halves are too close, only the roomier direction (larger urgency) is allowed, so
        that the robot can still work its way out.
        """
        b = (np.asarray(bearings, dtype=np.float64) + 180.0) % 360.0 - 180.0
        s = np.asarray(sectors, dtype=np.float64)
        ahead = np.abs(b) < 90.0
        a_urg = sector_nearest(s[ahead], b[ahead], self.near_px, self.near_astern_px)[0]
        b_urg = sector_nearest(s[~ahead], b[~ahead], self.near_px, self.near_astern_px)[0]
        cls = movement_class(vset)
        fwd = (a_urg > 1.0) or (b_urg <= 1.0 and a_urg >= b_urg)
        bwd = (b_urg > 1.0) or (a_urg <= 1.0 and b_urg > a_urg)
        return np.where(cls == 1, fwd, np.where(cls == -1, bwd, min(a_urg, b_urg) > 1.0))

    def _plan(self, scenes: list[Any]) -> list[tuple[int, int]]:
        return _chunked(_split(self.patterns, len(scenes)), self.chunk_patterns)

    def _run_chunk(self, world, sensor, rng, amount) -> _Chunk:
        rec = _Chunk()
        vset = p2_velocity_set()
        bearings = np.asarray(sensor.sector_bearings_deg(), dtype=np.float64)
        counts = np.zeros(len(vset))
        frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
        bump = np.zeros(len(vset), dtype=bool)
        kept = 0
        while kept < amount:
            _check_progress(rec, kept, amount, world, self.name)
            if _maybe_rescue(rec, world, rng, self.start_margin_m):
                bump[:] = False
                frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
            if bump.all():  # every direction bumped: start over from the image alone
                bump[:] = False
            allowed = self.allowed(frame, bearings, vset) & ~bump
            if not allowed.any():
                allowed = ~bump
            idx = np.flatnonzero(allowed)
            w = np.ones(idx.size)
            if self.balance:
                w = (1.0 + np.maximum(0.0, counts.mean() - counts[idx])) ** self.balance_power
            j = int(rng.choice(idx, p=w / w.sum()))
            v = vset[j]
            seq = rec.sequences
            rec.sequences += 1
            moves = 0
            res = world.step(v[0], v[1], self.acceleration_s) if self.acceleration_s else None
            if res is not None and res.contact:
                _record_contact(rec, res, seq, 0, v)
                bump |= _bumper_block(vset, v)
                frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
                rec.lengths.append(0)
                continue
            bump[:] = False  # moved freely
            rec.stuck = 0
            prev, frame = self._sense(world, sensor, rec)
            for step in range(1, self.max_images):
                if kept >= amount:
                    break
                if not self.allowed(frame, bearings, v[None])[0]:
                    break  # too close to an obstacle in the direction of motion
                res = world.step(v[0], v[1], 2.0)
                rec.intervals += 1
                measured = _measured(res, 2.0)
                if res.contact:
                    _record_contact(rec, res, seq, step, v)
                    bump |= _bumper_block(vset, v)
                if res.contact or np.any(np.abs(measured - v) > self.max_deviation_mm_s):
                    rec.discarded += 1
                    frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
                    break
                cur, frame = self._sense(world, sensor, rec)
                rec.rows.append((prev, cur, v, measured, seq, step))
                prev = cur
                kept += 1
                moves += 1
                counts[j] += 1
            rec.lengths.append(moves)
        return rec


# ============================================================================ P2 test
@dataclass
class P2TestExploration(_Protocol):
    """P2 §2.3: random-walk test series, a new command every interval.

    Each series starts from standstill and runs ``n_intervals`` (8) 2 s intervals; every
    interval draws a new pair from :func:`p2_velocity_set` whose per-wheel change from the
    previous command is below ``max_change_mm_s`` (80 mm/s; the first interval starts from
    (0, 0)). An image is taken at the end of each interval; the first interval is discarded,
    leaving seven patterns (``step`` 2..8) "under identical conditions". The wheel speed is
    monitored in the last ``monitor_s`` (0.7 s) of each interval; if it deviates by more
    than ``max_deviation_mm_s`` (10 mm/s) the whole series is discarded; so is a series in
    which the robot touches something (recorded as a contact).

    Obstacle reflexes (P2 §2.3), from the sector image before each interval
    (:func:`sector_nearest`, thresholds as in :class:`P2TrainExploration`): an obstacle in
    front (nearest sector within ±54°) → a backward pair; behind (beyond ±126°) → forward;
    on the right (-54°..-126°) → turn the front toward it, ``v_L > 0``, ``v_R < 0``,
    ``|v_L| > |v_R|``; on the left → the mirror image. If the change limit leaves no such
    pair, the allowed pair that best serves the reflex is taken (most backward, most forward,
    or the strongest turn toward the obstacle).

    Paper scale: 138 series (966 patterns, 1 104 images).

    Args:
        scenes: default ``("p2-circle",)``.
        series: number of kept series, default 138.
        n_intervals: intervals per series, default 8.
        max_change_mm_s: per-wheel change limit (mm/s, exclusive), default 80.
        monitor_s: monitored end of each interval (s), default 0.7.
        near_px, near_astern_px, max_deviation_mm_s, speed_noise_mm_s, keep_rgb,
            start_margin_m, scale, camera, sensor: as for :class:`P2TrainExploration`.
        chunk_series: series per checkpoint chunk.
    """

    name: ClassVar[str] = "p2-test"
    kind: ClassVar[str] = "sectors"
    unit: ClassVar[str] = "series"
    paper_section: ClassVar[str] = "P2 §2.3"
    scale_sizes: ClassVar[dict[str, dict[str, Any]]] = {
        "tiny": {"series": 6},
        "quick": {"series": 40},
        "paper": {"series": 138},
    }

    scenes: tuple[str, ...] = ("p2-circle",)
    series: int = 138
    n_intervals: int = 8
    max_change_mm_s: float = 80.0
    monitor_s: float = 0.7
    near_px: float = 46.0
    near_astern_px: float = 48.5
    max_deviation_mm_s: float = 10.0
    speed_noise_mm_s: float = 6.0
    keep_rgb: bool = False
    start_margin_m: float = 0.15
    chunk_series: int = 20
    scale: str = "paper"
    camera: Any = None
    sensor: Any = None

    def __post_init__(self) -> None:
        n = type(self).__name__
        _check(n, "series", self.series, 1, 10**6, int)
        _check(n, "n_intervals", self.n_intervals, 2, 1000, int)
        _check(n, "max_change_mm_s", self.max_change_mm_s, 0.0, 1e3)
        _check(n, "monitor_s", self.monitor_s, 0.0, 2.0)
        _check(n, "near_px", self.near_px, 0.0, 1e4)
        _check(n, "near_astern_px", self.near_astern_px, 0.0, 1e4)
        _check(n, "max_deviation_mm_s", self.max_deviation_mm_s, 0.0, 1e3)
        _check(n, "speed_noise_mm_s", self.speed_noise_mm_s, 0.0, 100.0)
        _check(n, "start_margin_m", self.start_margin_m, 0.0, 1.0)
        _check(n, "chunk_series", self.chunk_series, 1, 10**6, int)
        self.scenes = tuple(self.scenes)

    def reflex(self, sectors: np.ndarray, bearings: np.ndarray) -> str | None:
        """Where a too-close obstacle is: ``"front"``, ``"back"``, ``"left"``, ``"right"``, None."""
        urgency, b = sector_nearest(sectors, bearings, self.near_px, self.near_astern_px)
        if urgency > 1.0:
            return None
        if abs(b) < 54.0:
            return "front"
        if abs(b) > 126.0:
            return "back"
        return "left" if b > 0 else "right"

    def choices(self, reflex: str | None, previous: np.ndarray, vset: np.ndarray) -> np.ndarray:
        """Indices into ``vset`` allowed after ``previous`` under ``reflex`` (class docstring)."""
        near = np.all(np.abs(vset - previous) < self.max_change_mm_s, axis=1)
        vl, vr = vset[:, 0], vset[:, 1]
        if reflex is None:
            return np.flatnonzero(near)
        want = {
            "front": movement_class(vset) == -1,
            "back": movement_class(vset) == 1,
            "right": (vl > 0) & (vr < 0) & (np.abs(vl) > np.abs(vr)),
            "left": (vr > 0) & (vl < 0) & (np.abs(vr) > np.abs(vl)),
        }[reflex]
        both = np.flatnonzero(want & near)
        if both.size:
            return both
        score = {"front": -(vl + vr), "back": vl + vr, "right": vl - vr, "left": vr - vl}[reflex]
        cand = np.flatnonzero(near)
        return cand[score[cand] == score[cand].max()]

    def _plan(self, scenes: list[Any]) -> list[tuple[int, int]]:
        return _chunked(_split(self.series, len(scenes)), self.chunk_series)

    def _run_chunk(self, world, sensor, rng, amount) -> _Chunk:
        rec = _Chunk()
        vset = p2_velocity_set()
        bearings = np.asarray(sensor.sector_bearings_deg(), dtype=np.float64)
        frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
        kept = 0
        while kept < amount:
            _check_progress(
                rec,
                kept * (self.n_intervals - 1),
                amount * (self.n_intervals - 1),
                world,
                self.name,
            )
            mark = (len(rec.frames), len(rec.poses), len(rec.rgb), len(rec.rows))
            seq = rec.sequences
            previous = np.zeros(2)
            prev_idx, ok = None, True
            for step in range(1, self.n_intervals + 1):
                idx = self.choices(self.reflex(frame, bearings), previous, vset)
                v = vset[int(rng.choice(idx))]
                res = world.step(v[0], v[1], 2.0)
                rec.intervals += 1
                if res.contact:
                    _record_contact(rec, res, seq, step, v)
                measured = _measured(res, 2.0, self.monitor_s)
                if res.contact or np.any(np.abs(measured - v) > self.max_deviation_mm_s):
                    ok = False
                    frame = np.asarray(sensor.process(world.observe()), dtype=np.float32)
                    break
                cur, frame = self._sense(world, sensor, rec)
                if prev_idx is not None:
                    rec.rows.append((prev_idx, cur, v, _measured(res, 2.0), seq, step))
                prev_idx, previous = cur, v
            if ok:
                kept += 1
                rec.sequences += 1
                rec.lengths.append(self.n_intervals - 1)
            else:
                rec.discarded += 1
                del rec.frames[mark[0] :], rec.poses[mark[1] :], rec.rgb[mark[2] :]
                del rec.rows[mark[3] :]
        return rec


PROTOCOLS: dict[str, type[_Protocol]] = {
    P1Exploration.name: P1Exploration,
    P2TrainExploration.name: P2TrainExploration,
    P2TestExploration.name: P2TestExploration,
}
"""Protocol name -> class (``anticipation collect PROTOCOL``)."""


def make_protocol(protocol_name: str, scale: str = "quick", **overrides: Any) -> _Protocol:
    """The protocol ``protocol_name`` with the amounts of ``scale`` and keyword overrides."""
    if protocol_name not in PROTOCOLS:
        raise ConfigError(f"unknown protocol {protocol_name!r}; allowed: {', '.join(PROTOCOLS)}")
    return PROTOCOLS[protocol_name].for_scale(scale, **overrides)


def collect(
    protocol_name: str,
    scale: str = "quick",
    seed: int | np.random.Generator | None = 0,
    out_path: str | os.PathLike = "dataset.h5",
    progress: bool = True,
    **overrides: Any,
) -> Path:
    """Run protocol ``protocol_name`` at ``scale`` and write its dataset to ``out_path``.

    Args:
        protocol_name: ``"p1"``, ``"p2-train"`` or ``"p2-test"`` (:data:`PROTOCOLS`).
        scale: ``"tiny"``, ``"quick"`` or ``"paper"``.
        seed: the one seed of all randomness.
        out_path: the HDF5 file to write (atomically; an interrupted run resumes from
            ``OUT.partial/``).
        progress: show a progress bar.
        **overrides: protocol parameters to change (e.g. ``keep_rgb=True``).

    Returns:
        ``out_path``.
    """
    return make_protocol(protocol_name, scale, **overrides).collect(
        out_path, seed, progress=progress
    )

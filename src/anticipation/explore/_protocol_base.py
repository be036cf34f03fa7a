"""Shared machinery of the exploration protocols: chunks, checkpoints, worlds, the base class.

See :mod:`anticipation.explore.protocols` for the protocols themselves and how collection is
split into seeded chunks that can resume after an interruption.
"""

from __future__ import annotations

import dataclasses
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
from anticipation._json import jsonable as _jsonable
from anticipation.errors import ConfigError, ExperimentError
from anticipation.explore._checkpoints import ChunkStore
from anticipation.explore.dataset import Dataset, new_metadata, save_dataset
from anticipation.scales import SCALES

"""``tiny``: the end-to-end test (a few hundred patterns, seconds); ``quick``: minutes on
2 cores; ``paper``: the papers' amounts."""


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
@dataclass
class _Protocol:
    """Shared machinery: chunks, seeds, checkpoints, progress, metadata.

    Subclasses set :attr:`name`, :attr:`kind`, :attr:`unit` and implement ``_plan`` (the list
    of chunks: ``(scene, amount)``) and ``_run_chunk``. The fields below are every protocol's
    (the world's noise, what is recorded, the start poses, the camera and sensor); subclasses
    add their own after them and call :meth:`_check_shared` from ``__post_init__``.
    """

    name: ClassVar[str]
    kind: ClassVar[str]
    unit: ClassVar[str]
    scale_sizes: ClassVar[dict[str, dict[str, Any]]]

    speed_noise_mm_s: float = 6.0
    keep_rgb: bool = False
    start_margin_m: float = 0.15
    scale: str = "paper"
    camera: Any = None
    sensor: Any = None

    def _check_shared(self) -> None:
        """Validate the shared fields (and make ``scenes`` a tuple)."""
        n = type(self).__name__
        _check(n, "speed_noise_mm_s", self.speed_noise_mm_s, 0.0, 100.0)
        _check(n, "start_margin_m", self.start_margin_m, 0.0, 1.0)
        self.scenes = tuple(self.scenes)  # type: ignore[attr-defined]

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
        store = ChunkStore(checkpoint_dir, key) if checkpoint_dir is not None else None
        total = sum(a for _, a in plan)
        bar = tqdm(total=total, disable=not progress or None, desc=self.name, unit=self.unit)
        chunks: list[dict[str, np.ndarray] | None] = [None] * len(plan)
        todo = []
        for k, (scene_idx, amount) in enumerate(plan):
            # only a chunk whose recorded checksum matches is reused; a damaged one is redone
            chunks[k] = None if store is None else store.load(k)
            if chunks[k] is not None:
                bar.update(amount)
            else:
                todo.append((k, (scenes[scene_idx], scene_idx, amount, children[k])))

        def done(k: int, arrays: dict[str, np.ndarray]) -> None:
            if store is not None:
                store.save(k, arrays)
            chunks[k] = arrays
            bar.update(int(plan[k][1]))

        try:
            if workers > 1 and len(todo) > 1:
                with ProcessPoolExecutor(max_workers=workers) as pool:
                    futures = {
                        pool.submit(_chunk_job, self, factory, sensor, *job): k for k, job in todo
                    }
                    for fut in as_completed(futures):
                        done(futures[fut], fut.result())
            else:
                for k, job in todo:
                    done(k, _chunk_job(self, factory, sensor, *job))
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

"""P2's random explorations: training series (P2 §2.2) and test series (P2 §2.3)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from anticipation.explore._protocol_base import (
    _bumper_block,
    _check,
    _check_progress,
    _Chunk,
    _chunked,
    _maybe_rescue,
    _measured,
    _Protocol,
    _record_contact,
    _split,
)
from anticipation.explore.rules import movement_class, p2_velocity_set, sector_nearest
from anticipation.world.omnicam import p2_camera


# ============================================================================ P2 shared
@dataclass
class _P2Protocol(_Protocol):
    """What P2's two explorations share.

    The too-close thresholds, the discard threshold and P2's camera
    (:func:`~anticipation.world.omnicam.p2_camera`) unless one is passed. The thresholds are
    explained in :class:`P2TrainExploration`.
    """

    near_px: float = 43.0
    near_astern_px: float = 44.0
    max_deviation_mm_s: float = 10.0

    def _check_shared(self) -> None:
        n = type(self).__name__
        _check(n, "near_px", self.near_px, 0.0, 1e4)
        _check(n, "near_astern_px", self.near_astern_px, 0.0, 1e4)
        _check(n, "max_deviation_mm_s", self.max_deviation_mm_s, 0.0, 1e3)
        super()._check_shared()
        if self.camera is None:
            self.camera = p2_camera()


# ============================================================================ P2 training
@dataclass
class P2TrainExploration(_P2Protocol):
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

    The camera is P2's (:func:`~anticipation.world.omnicam.p2_camera`) unless one is passed.
    Thresholds, measured with it (noise off, the robot driven straight at one brick of the
    circle): a brick ahead reads 50 px at 0.3 m from the bumper, 43 px at 0.2 m, 39 px at
    0.15 m and 35 px at 0.1 m; beside the robot (sectors 2, 3) 44.5-46 px at 0.3 m, 38-40 px at
    0.2 m, 35-36 px at 0.15 m; back right (sector 4) 45 px at 0.25 m, 43 px at 0.2 m
    (``near_px`` = 43: the robot counts as too close about 0.2 m from a brick ahead, 0.25 m
    beside or back right); straight behind, the body hides the bottom of bricks closer than
    0.15 m (34 px there), 40 px at 0.25 m, 42 px at 0.3 m, 47 px at 0.4 m (``near_astern_px`` =
    44: the back keeps about 0.35 m, P2 §2.3's "greater distance"). In the circle's centre the
    robot reads 55-66 px. With 40 and 41 px (0.15-0.2 m, 0.27 m behind) the p2-test series spent
    more time next to the bricks, where the model's one-step error is largest (2-4 px² per
    sector with a sector below 44 px, 0.4 px² with all above 50 px), and its error after seven
    links was 2.6 px² per sector (Fig. 10, paper scale, seed 0; P2: below 2.4).
    (With P1's default camera the side sectors read 44.5 px anywhere from 0.1 to 0.3 m beside
    a brick, so that thresholds of 46 px and 48.5 px were needed there.)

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
        speed_noise_mm_s, keep_rgb, start_margin_m, scale: as for :class:`P1Exploration`.
        camera: default P2's (:func:`~anticipation.world.omnicam.p2_camera`).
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
    balance: bool = True
    balance_power: float = 3.0
    chunk_patterns: int = 500

    def __post_init__(self) -> None:
        n = type(self).__name__
        _check(n, "patterns", self.patterns, 1, 10**7, int)
        _check(n, "max_images", self.max_images, 2, 1000, int)
        _check(n, "acceleration_s", self.acceleration_s, 0.0, 60.0)
        _check(n, "balance_power", self.balance_power, 0.0, 10.0)
        _check(n, "chunk_patterns", self.chunk_patterns, 1, 10**7, int)
        self._check_shared()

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
class P2TestExploration(_P2Protocol):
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
    chunk_series: int = 20

    def __post_init__(self) -> None:
        n = type(self).__name__
        _check(n, "series", self.series, 1, 10**6, int)
        _check(n, "n_intervals", self.n_intervals, 2, 1000, int)
        _check(n, "max_change_mm_s", self.max_change_mm_s, 0.0, 1e3)
        _check(n, "monitor_s", self.monitor_s, 0.0, 2.0)
        _check(n, "chunk_series", self.chunk_series, 1, 10**6, int)
        self._check_shared()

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

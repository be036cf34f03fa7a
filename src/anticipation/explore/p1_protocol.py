"""P1's random exploration (P1 §3.1): constant-velocity sequences in the four training arenas."""

from __future__ import annotations

import math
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
from anticipation.explore.rules import Clearance, movement_class, p1_velocity_set, retina_clearance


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
    chunk_patterns: int = 600

    def __post_init__(self) -> None:
        n = type(self).__name__
        _check(n, "patterns", self.patterns, 1, 10**7, int)
        _check(n, "max_intervals", self.max_intervals, 2, 1000, int)
        for name in ("front_px", "rear_px", "turn_front_px", "turn_side_px"):
            _check(n, name, getattr(self, name), 0.0, 1e4)
        if self.max_zero_share is not None:
            _check(n, "max_zero_share", self.max_zero_share, 0.0, 0.999)
        _check(n, "chunk_patterns", self.chunk_patterns, 1, 10**7, int)
        self._check_shared()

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

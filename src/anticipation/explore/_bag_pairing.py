"""Pairing for ``import-bag``: one clock, command sequences, and frames at the protocol's intervals.

* :func:`choose_clock` puts every topic on one clock: header stamps where the topics' stamps
  agree with each other (measured against the bag's receive times), else receive times; a
  header clock that is off (another computer's clock, a camera's own counter) is detected and
  said, never silently mixed with receive times.
* :func:`segments` cuts the speed stream into sequences: a sequence ends where the speeds move
  more than ``tolerance`` (per wheel, mm/s) away from its first value, or where no message came
  for ``timeout`` seconds (a driver's watchdog stops the robot then; holding the last command
  would label a standing robot as moving).
* :func:`plan` samples each sequence at ``s + settle + k * interval`` (``rosbag`` module
  docstring) and keeps only the frames that patterns use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anticipation.errors import ImportBagError


def choose_clock(streams: dict, mode: str, tolerance_s: float, where: str):
    """Time stamps (ns) per topic on one clock.

    Args:
        streams: topic -> ``_bag_read.Stream``.
        mode: ``"auto"`` (header stamps if every stamped topic's offset to the receive times
            agrees with the unstamped topics' within ``tolerance_s``, else receive times, with
            a warning), ``"header"`` (header stamps; refused when they disagree so), or
            ``"receive"``.
        tolerance_s: the pairing's time tolerance (s).
        where: the bag, for messages.

    Returns:
        ``(times, info, warnings)``: topic -> int64 ``(M,)`` ns; a JSON-ready description (the
        clock used and each topic's median offset ``header - receive`` in s); warning texts.
    """
    offsets, spreads = {}, {}
    for topic, s in streams.items():
        hdr = np.asarray(s.header_ns, dtype=np.int64)
        rec = np.asarray(s.receive_ns, dtype=np.int64)
        if hdr.size and np.all(hdr > 0):
            d = (hdr - rec) / 1e9
            offsets[topic] = float(np.median(d))
            spreads[topic] = float(np.max(np.abs(d - offsets[topic])))
    clocks = dict.fromkeys(streams, 0.0) | offsets  # unstamped topics run on receive times
    disagree = max(clocks.values()) - min(clocks.values()) > tolerance_s
    text = ", ".join(f"{t!r} {o:+.3f} s" for t, o in offsets.items())
    warnings: list[str] = []
    if mode == "header" and disagree:
        raise ImportBagError(
            f"{where}: the header stamps are on another clock than the other topics' (median "
            f"header - receive time: {text}; unstamped topics 0 s; tolerance {tolerance_s:g} s): "
            "pairing them would mislabel patterns; pass --stamps receive (or auto)"
        )
    use_header = mode != "receive" and not disagree and bool(offsets)
    if mode == "auto" and disagree:
        warnings.append(
            f"{where}: header stamps disagree with the receive times beyond the tolerance "
            f"{tolerance_s:g} s (median header - receive: {text}); another clock? Pairing on "
            "the bag's receive times (--stamps receive); --stamps header refuses such a bag"
        )
    if use_header:
        for topic, sp in spreads.items():
            if sp > tolerance_s:
                warnings.append(
                    f"{where}: topic {topic!r}: header stamps and receive times differ by up to "
                    f"{sp:.3f} s around their median offset (beyond the tolerance "
                    f"{tolerance_s:g} s); pairing on the header stamps"
                )
    times = {}
    for topic, s in streams.items():
        use = use_header and topic in offsets
        times[topic] = np.asarray(s.header_ns if use else s.receive_ns, dtype=np.int64)
    info = {
        "stamps": mode,
        "clock": "header stamps" if use_header else "receive times",
        "header_minus_receive_s": {t: round(o, 6) for t, o in offsets.items()},
    }
    return times, info, warnings


@dataclass(frozen=True)
class Segment:
    """One sequence: ``[start_s, end_s)``, its messages ``[i0, i1)`` of the sorted stream."""

    start_s: float
    end_s: float
    i0: int
    i1: int


def segments(
    times: np.ndarray, values: np.ndarray, tolerance: float, timeout: float | None, end: float
) -> list[Segment]:
    """Cut a (time-sorted) speed stream into sequences (module docstring).

    Args:
        times: float ``(M,)`` s, sorted.
        values: float ``(M, 2)`` mm/s.
        tolerance: largest per-wheel distance (mm/s) from the sequence's first value.
        timeout: a sequence ends this long after its last message when the next one is later
            (s); ``None``: commands hold until the next message.
        end: end of the recording (s).
    """
    out: list[Segment] = []
    i0 = 0
    for i in range(1, times.size + 1):
        last = times[i - 1]
        if i < times.size:
            gap = timeout is not None and times[i] - last > timeout
            if not gap and np.all(np.abs(values[i] - values[i0]) <= tolerance):
                continue
            stop = min(times[i], last + timeout) if timeout is not None else times[i]
        else:
            stop = min(end, last + timeout) if timeout is not None else end
        out.append(Segment(float(times[i0]), float(max(stop, times[i0])), i0, i))
        i0 = i
    return out


def step_mean(times: np.ndarray, values: np.ndarray, seg: Segment, a: float, b: float):
    """Time-weighted mean over ``[a, b]`` of the segment's step function (value holds)."""
    t = times[seg.i0 : seg.i1]
    v = values[seg.i0 : seg.i1]
    starts = np.maximum(t, a)
    ends = np.minimum(np.append(t[1:], np.inf), b)
    w = np.clip(ends - starts, 0.0, None)
    if w.sum() <= 0:
        return v[max(int(np.searchsorted(t, a, side="right")) - 1, 0)]
    return (w[:, None] * v).sum(axis=0) / w.sum()


@dataclass
class Plan:
    """Patterns and the frames they use.

    Attributes:
        frame_index: int64 ``(F,)`` message index (in the image topic) of each used frame, in
            time order.
        frame_times_s: float64 ``(F,)`` their times (s from the origin).
        src, dst, sequence, step: int64 ``(N,)``; ``src``/``dst`` index ``frame_index``.
        commands, executed: float32 ``(N, 2)`` mm/s.
    """

    frame_index: np.ndarray
    frame_times_s: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    commands: np.ndarray
    executed: np.ndarray
    sequence: np.ndarray
    step: np.ndarray


def plan(
    frame_t: np.ndarray,
    seg_t: np.ndarray,
    seg_v: np.ndarray,
    ex: tuple[np.ndarray, np.ndarray] | None,
    *,
    interval: float,
    settle: float,
    time_tolerance: float,
    tolerance: float,
    timeout: float | None,
    end: float,
    zero: bool,
) -> Plan:
    """Pair frames at the protocol's intervals inside each sequence (``rosbag`` docstring).

    Args:
        frame_t: float ``(F_all,)`` each image's time (s), in message order.
        seg_t: float ``(M,)`` times (s, any order) of the stream that defines sequences
            (commands, or executed speeds).
        seg_v: float ``(M, 2)`` its values (mm/s).
        ex: measured speeds ``(times, values)`` averaged per interval, or ``None`` (executed
            = commands).
        interval: time between a pattern's two frames (s).
        settle: from a sequence's start to its first frame (s).
        time_tolerance: largest offset of a frame from its sample time (s).
        tolerance: of :func:`segments` (mm/s).
        timeout: of :func:`segments` (s, or ``None``).
        end: end of the recording (s).
        zero: add a zero-velocity pattern from each sequence's first frame.
    """
    order = np.argsort(frame_t, kind="stable")
    ft = frame_t[order]
    o = np.argsort(seg_t, kind="stable")
    st, sv = seg_t[o], seg_v[o]
    if ex is not None:
        eo = np.argsort(ex[0], kind="stable")
        ex_t, ex_v = ex[0][eo], ex[1][eo]

    def frame_at(t: float) -> int | None:
        j = int(np.searchsorted(ft, t))
        cands = [i for i in (j - 1, j) if 0 <= i < ft.size]
        if not cands:
            return None
        best = min(cands, key=lambda i: abs(ft[i] - t))
        return best if abs(ft[best] - t) <= time_tolerance else None

    rows: list[tuple] = []
    for seq_id, seg in enumerate(segments(st, sv, tolerance, timeout, end)):
        s, e = seg.start_s, seg.end_s
        if s + settle > e + time_tolerance or (prev := frame_at(s + settle)) is None:
            continue
        first = prev
        moving: list[tuple] = []
        k = 1
        while (t1 := s + settle + k * interval) <= e + time_tolerance:
            nxt = frame_at(t1)
            if nxt is None:
                break
            t0 = t1 - interval
            cmd = step_mean(st, sv, seg, t0, min(t1, e))
            measured = cmd
            if ex is not None:
                sel = (ex_t >= t0) & (ex_t < min(t1, e))
                measured = ex_v[sel].mean(axis=0) if np.any(sel) else None
            if measured is not None:
                step = int(round((t0 - s) / interval)) + 1
                moving.append((prev, nxt, cmd, measured, seq_id, step))
            prev, k = nxt, k + 1
        if zero and moving:
            rows.append((first, first, np.zeros(2), np.zeros(2), seq_id, 0))
        rows.extend(moving)
    if not rows:
        none, speeds = np.zeros(0, np.int64), np.zeros((0, 2), np.float32)
        return Plan(none, np.zeros(0), none, none, speeds, speeds, none, none)
    used = np.unique([r[0] for r in rows] + [r[1] for r in rows])  # sorted positions in ft
    arr = np.asarray
    return Plan(
        frame_index=order[used].astype(np.int64),
        frame_times_s=ft[used].astype(np.float64),
        src=np.searchsorted(used, arr([r[0] for r in rows])).astype(np.int64),
        dst=np.searchsorted(used, arr([r[1] for r in rows])).astype(np.int64),
        commands=arr([r[2] for r in rows], dtype=np.float32).reshape(-1, 2),
        executed=arr([r[3] for r in rows], dtype=np.float32).reshape(-1, 2),
        sequence=arr([r[4] for r in rows], dtype=np.int64),
        step=arr([r[5] for r in rows], dtype=np.int64),
    )

"""A synthetic stand-in for the P1 exploration dataset, for the model tests.

A flat world seen from above: each 40 × 40 image shows square obstacles (bricks) around the robot,
pixel (i, j) at ground point ((i − 19.5)·s, (j − 19.5)·s) in the robot frame; pixels outside the
"mirror" disk (radius 20 px) and under the robot's cover (radius 3 px) are always 0. Obstacles move
by the ideal ego-motion of a skid-steer robot (exact arc, effective wheel base 0.588 m, 2 s
intervals), as in P1's velocity set. Used only by tests; the real data come from
``anticipation.explore``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SIZE = 40
W_EFF = 0.588
DT = 2.0
SCALE_M = 0.04  # metres per pixel


def p1_velocity_set() -> np.ndarray:
    """P1 §3.1's set of velocity pairs (mm/s)."""
    out = []
    for i in range(-3, 4):
        for j in range(-3, 4):
            if abs(i) + abs(j) > 0 and (i * j >= 0 or (abs(i) < 3 and abs(j) < 3)):
                out.append((20 * i, 20 * j))
    return np.array(out, dtype=np.float32)


def _grid() -> tuple[np.ndarray, np.ndarray]:
    c = (np.arange(SIZE) - (SIZE - 1) / 2) * SCALE_M
    return np.meshgrid(c, c, indexing="ij")


def visible_mask() -> np.ndarray:
    gx, gy = _grid()
    r = np.hypot(gx, gy) / SCALE_M
    return (r < 20.0) & (r > 3.0)


def render(obstacles: np.ndarray) -> np.ndarray:
    """Image of obstacles (K, 3) = (x, y, yaw) in the robot frame, metres: float32 (40, 40)."""
    gx, gy = _grid()
    img = np.zeros((SIZE, SIZE))
    for x, y, yaw in obstacles:
        dx, dy = gx - x, gy - y
        u = np.cos(yaw) * dx + np.sin(yaw) * dy
        v = -np.sin(yaw) * dx + np.cos(yaw) * dy
        # soft-edged 0.24 x 0.115 m brick
        a = 1 / (1 + np.exp((np.abs(u) - 0.12) / 0.015))
        b = 1 / (1 + np.exp((np.abs(v) - 0.06) / 0.015))
        img = np.maximum(img, a * b)
    img[~visible_mask()] = 0.0
    return img.astype(np.float32)


def ego_motion(obstacles: np.ndarray, vl: float, vr: float, dt: float = DT) -> np.ndarray:
    """Move obstacles (robot frame) by the robot's exact arc under wheel speeds (mm/s)."""
    v = (vl + vr) / 2000.0
    w = (vr - vl) / 1000.0 / W_EFF
    th = w * dt
    if abs(w) < 1e-9:
        dx, dy = v * dt, 0.0
    else:
        dx, dy = v / w * np.sin(th), v / w * (1 - np.cos(th))
    out = obstacles.copy()
    px, py = obstacles[:, 0] - dx, obstacles[:, 1] - dy
    c, s = np.cos(-th), np.sin(-th)
    out[:, 0] = c * px - s * py
    out[:, 1] = s * px + c * py
    out[:, 2] = obstacles[:, 2] - th
    return out


def random_obstacles(rng: np.random.Generator, k: int) -> np.ndarray:
    r = rng.uniform(0.25, 0.75, k)
    phi = rng.uniform(-np.pi, np.pi, k)
    return np.stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(-np.pi, np.pi, k)], axis=1)


@dataclass
class SyntheticDataset:
    """Duck-typed like ``anticipation.explore.dataset.Dataset`` (the fields the models use)."""

    frames: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    commands: np.ndarray
    sequence: np.ndarray
    obstacles: list

    @property
    def n_patterns(self) -> int:
        return int(self.src.shape[0])


def make_dataset(
    rng: np.random.Generator, n_sequences: int = 40, steps: int = 5, n_obstacles: int = 3
) -> SyntheticDataset:
    """Random exploration: constant-velocity sequences of ``steps`` intervals, plus the
    zero-velocity pattern of each sequence's first image (as P1 §3.1)."""
    vels = p1_velocity_set()
    frames, src, dst, cmd, seq, obs = [], [], [], [], [], []
    for s in range(n_sequences):
        o = random_obstacles(rng, n_obstacles)
        vl, vr = vels[rng.integers(len(vels))]
        first = len(frames)
        frames.append(render(o))
        obs.append(o)
        src.append(first)
        dst.append(first)
        cmd.append((0.0, 0.0))
        seq.append(s)
        for _ in range(steps):
            o = ego_motion(o, vl, vr)
            frames.append(render(o))
            obs.append(o)
            src.append(len(frames) - 2)
            dst.append(len(frames) - 1)
            cmd.append((vl, vr))
            seq.append(s)
    return SyntheticDataset(
        frames=np.stack(frames),
        src=np.array(src, dtype=np.int64),
        dst=np.array(dst, dtype=np.int64),
        commands=np.array(cmd, dtype=np.float32),
        sequence=np.array(seq, dtype=np.int64),
        obstacles=obs,
    )

"""The closed loop on a scripted oracle world: perfect perception and a perfect forward model.

The oracle's "image" carries the robot's pose in its first three pixels; its anticipator moves
that pose on the exact arc and its sector reader measures the true frontal sectors (cm beyond
the bumper, P1's thresholds in cm). Everything else is real: ``act.loop.drive``, the avoidance
rules, the world's wheel noise and its exact contact.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from anticipation.act.loop import drive, explore
from anticipation.act.planners import AvoidancePlanner
from anticipation.act.robot import Feedback, SimulatedRobot, far_side, is_out
from anticipation.simulate.plans import AvoidancePlan, StopConditions
from anticipation.world.pioneer import PioneerWorld
from anticipation.world.robot import PIONEER_LENGTH, arc, sector_distances
from anticipation.world.scene import Pose, load_shipped


class _Blank:
    def render(self, scene, pose, rng):
        return np.zeros((2, 2, 3), np.uint8)


def _encode(pose: Pose) -> np.ndarray:
    img = np.zeros((40, 40), np.float32)
    img[0, :3] = (pose.x, pose.y, pose.heading)
    return img


def _decode(img) -> Pose:
    x, y, h = np.asarray(img, np.float64)[0, :3]
    return Pose(float(x), float(y), float(h))


class OracleRobot(SimulatedRobot):
    def observe(self):
        return _encode(self.world.pose)


class OracleAnticipator:
    def __init__(self, scene):
        self.scene = scene

    def step(self, images, commands):
        c = np.asarray(commands, np.float64)
        out = [_encode(arc(_decode(im), *c[i])) for i, im in enumerate(np.asarray(images))]
        return torch.from_numpy(np.stack(out))


def _reader(scene):
    def read(images):
        rows = [sector_distances(scene, _decode(im)) for im in np.asarray(images)]
        return np.minimum(100.0 * (np.array(rows) - PIONEER_LENGTH / 2), 500.0)

    return read


CM_PLAN = AvoidancePlan(
    stop=StopConditions(dead_end_front_px=17, dead_end_all_px=26, passage_px=100),
    sharp_turn_px=20,
    gentle_turn_px=40,
)
"""P1's rules with their thresholds in cm beyond the bumper (17, 26, 100, 20, 40 cm)."""


def _drive(name: str, k, noise: float = 6.0, seed: int = 0, max_steps: int = 30):
    scene = load_shipped(f"p1-deadend/{name}")
    world = PioneerWorld(scene, camera=_Blank(), seed=seed, speed_noise_mm_s=noise)
    robot = OracleRobot(world)
    planner = AvoidancePlanner(OracleAnticipator(scene), CM_PLAN, _reader(scene), horizon=40)
    far = far_side(scene)
    ep = drive(
        robot,
        lambda x: x,
        planner,
        replan_every=k,
        max_steps=max_steps,
        free_command=planner.forward_mm_s,
        terminated=lambda: is_out(far, robot.truth.poses[-1]),
    )
    return ep, robot


def test_oracle_loop_drives_through_a_passage():
    ep, robot = _drive("03-corridor", 3)
    assert ep.outcome == "terminated" and robot.truth.contacts == []
    assert ep.cycles[0]["verdict"] == "passage" and len(ep.cycles) > 1


def test_oracle_loop_stops_in_front_of_a_dead_end():
    ep, robot = _drive("01-u", 3)
    assert ep.outcome == "stopped" and ep.steps == 0 and robot.truth.contacts == []


@pytest.mark.parametrize("name", ["04-corridor", "08-funnel"])
def test_large_wheel_noise_breaks_the_open_loop_and_replanning_recovers(name):
    # wheel noise up to +-40 mm/s (P1: +-6); seed 2 drifts the open loop into a brick
    ep_open, r_open = _drive(name, None, noise=40.0, seed=2)
    ep_closed, r_closed = _drive(name, 1, noise=40.0, seed=2)
    assert ep_open.outcome != "terminated" or r_open.truth.contacts
    assert ep_closed.outcome == "terminated" and r_closed.truth.contacts == []


def test_a_bump_ends_the_episode_and_explore_records_it():
    class Wall:
        def __init__(self):
            self.n = 0

        def observe(self):
            return np.zeros((40, 40), np.float32)

        def step(self, vl, vr):
            self.n += 1
            return Feedback(bumped=self.n == 2)

    class Ahead:
        forward_mm_s = (60.0, 60.0)

        def plan_from(self, obs):
            from anticipation.act.planners import Decision

            z = np.zeros((6, 40, 40), np.float32)
            return Decision(np.full((5, 2), 60.0), "passage", z, np.zeros((6, 3)), 5)

    ep = drive(Wall(), lambda x: x, Ahead(), replan_every=3, max_steps=10, record=True)
    assert ep.outcome == "bumped" and ep.steps == 2 and len(ep.frames) == 3
    data = explore(Wall(), lambda x: x, np.random.default_rng(0), max_steps=4)
    assert data["bumped"].tolist()[:2] == [False, True] and data["images"].shape[0] == 5

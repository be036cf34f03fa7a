"""The act layer: the robot drives by mental simulation in a closed loop (issue 16).

Above ``simulate`` (it runs the plans on the learned models) and below ``experiments`` and
``cli``. Its parts:

* ``act.robot``: the :class:`~anticipation.act.robot.Robot` interface (``observe()``,
  ``step(vl, vr)`` with the bumpers' feedback) and its adapter to the simulated world, which
  keeps the ground truth aside for scoring;
* ``act.planners``: from one observation to a simulated plan (P1's avoidance rules, the
  learned policy, P2's goal planners); ``act.learned``: P1 §5's learned mapping from mental
  image to command, trained on the exploration's bumper contacts;
* ``act.loop``: the receding-horizon loop (execute K commands, take a new picture, re-plan);
* ``act.episodes``: closed-loop runs in the simulated world, scored on its ground truth.

``act.planners``, ``act.learned`` and ``act.loop`` never import ``anticipation.world``
(an import-linter contract); only the adapter and the scoring do.
"""

from anticipation._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Robot": "robot",
        "Feedback": "robot",
        "SimulatedRobot": "robot",
        "Decision": "planners",
        "AvoidancePlanner": "planners",
        "GoalPlanner": "planners",
        "ContactClassifier": "learned",
        "LearnedAvoidancePlan": "learned",
        "Episode": "loop",
        "drive": "loop",
        "pass_episode": "episodes",
        "goal_episode": "episodes",
    },
)

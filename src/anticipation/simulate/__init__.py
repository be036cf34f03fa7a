"""Mental simulation: forward models chained over imagined movements, and what is judged on them.

- :class:`Anticipator` (``rollout``): forward model then denoiser, batched over images, and
  :func:`load_anticipator` (``loading``), the one way to build it from model directories;
- ``plans``: P1's simulated approach (distance) and obstacle avoidance (dead end or passage);
- :class:`RecursiveSearch` (``search``): P1's search for an escape over the movement tree;
- :class:`Chain` (``chain``) and :func:`plan_goal` (``goal``): P2's chain of sector models and
  the motor sequence that reaches a goal (simulated annealing, Powell, CEM);
- :func:`judge_center` (``rotation``): P2's mental rotation;
- :class:`PredictiveActionSelector` (``selector``) and :func:`run_episode` (``tracking``): P3.

Nothing here sees the world: only images, joint readings and motor commands. Names are
imported on first use (:mod:`anticipation._lazy`).
"""

from anticipation._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Anticipator": "rollout",
        "load_anticipator": "loading",
        "DistancePlan": "plans",
        "AvoidancePlan": "plans",
        "RecursiveSearch": "search",
        "Chain": "chain",
        "plan_goal": "goal",
        "judge_center": "rotation",
        "PredictiveActionSelector": "selector",
        "HeadRobot": "tracking",
        "P3Models": "tracking",
        "run_episode": "tracking",
    },
)

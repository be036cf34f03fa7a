"""A chain of identical forward models (P2 §2.5, Figs. 7–8).

The sensory output of link ``t`` completely overwrites the sensory input of link ``t + 1``; each
link gets its own motor command. The chain is batched: ``B`` candidate command sequences of
``n`` links each are simulated at once from one (or ``B``) starting observations, which is what
the planners of :mod:`anticipation.simulate.goal` and the mental rotation of
:mod:`anticipation.simulate.rotation` need.

The chain works with any forward model that has ``predict(sensors [B, D] tensor, commands
[B, 2] tensor) -> [B, D] tensor`` (e.g.
:class:`anticipation.models.sector_mlp.SectorForwardModel`). It never sees the world: only the
first observation and the motor commands.

Example:
    >>> import torch
    >>> class Drift:  # a toy forward model: every sector grows by v_L / 10 px per link
    ...     def predict(self, s, c):
    ...         return s + c[:, :1] / 10
    >>> Chain(Drift()).rollout(torch.zeros(10), torch.tensor([[10.0, 0.0], [20.0, 0.0]]))[0, :, 0]
    tensor([0., 1., 3.], dtype=torch.float64)
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import torch

from anticipation.errors import ConfigError


class ForwardModel(Protocol):
    """What a chain link needs: one prediction step on batched tensors."""

    def predict(self, sensors: torch.Tensor, commands: torch.Tensor) -> torch.Tensor:
        """Map sensors [B, D] and commands [B, 2] to the sensors one interval later [B, D]."""
        ...


def _tensor(x: Any) -> torch.Tensor:
    if isinstance(x, torch.Tensor):
        return x.to(torch.float64)
    return torch.as_tensor(np.asarray(x, dtype=np.float64))


def _array(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


class Chain:
    """``n`` concatenated copies of one forward model.

    Args:
        model: the forward model of each link (see :class:`ForwardModel`).

    Attributes:
        n_links_run: total number of link evaluations (per sequence) done so far, summed over
            calls; useful for counting the cost of a planner.
    """

    def __init__(self, model: ForwardModel) -> None:
        self.model = model
        self.n_links_run = 0

    def rollout(self, sensors: Any, commands: Any) -> torch.Tensor:
        """Simulate command sequences from a starting observation.

        Torch inputs give a torch result (float64); if neither input is a tensor the chain runs
        in NumPy (the forward model then gets NumPy arrays too, which is faster for the small
        batches of the sequential planners) and returns a NumPy array.

        Args:
            sensors: the starting observation, [D] (shared by all sequences) or [B, D].
            commands: [n, 2] (one sequence) or [B, n, 2]; wheel speeds in mm/s, link by link.

        Returns:
            [B, n + 1, D]: index 0 is the start, index ``t`` the prediction after ``t`` links.
            ``B = 1`` for an unbatched ``commands``.

        Raises:
            ConfigError: shapes that do not fit together.
        """
        use_torch = isinstance(sensors, torch.Tensor) or isinstance(commands, torch.Tensor)
        convert = _tensor if use_torch else _array
        s = convert(sensors)
        c = convert(commands)
        if c.ndim == 2:
            c = c[None]
        if c.ndim != 3 or c.shape[-1] != 2:
            raise ConfigError(f"commands must have shape (n, 2) or (B, n, 2); got {tuple(c.shape)}")
        batch, n_links = c.shape[0], c.shape[1]
        if s.ndim == 1:
            s = s[None].expand(batch, -1) if use_torch else np.broadcast_to(s, (batch, len(s)))
        if s.ndim != 2 or s.shape[0] != batch:
            raise ConfigError(
                f"sensors must have shape (D,) or (B, D) with B = {batch} (the batch of "
                f"commands); got {tuple(s.shape)}"
            )
        states = [s]
        for t in range(n_links):
            s = self.model.predict(s, c[:, t, :])
            states.append(s)
        self.n_links_run += n_links
        return torch.stack(states, dim=1) if use_torch else np.stack(states, axis=1)

    def final(self, sensors: Any, commands: Any) -> torch.Tensor:
        """The last link's output only: ``rollout(...)[:, -1]``, [B, D]."""
        return self.rollout(sensors, commands)[:, -1]

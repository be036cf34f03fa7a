"""P1 §5's proposal: the robot learns the mapping from mental image to command from its bumpers.

P1 §5: "The mapping from a mental image onto the velocity commands may be learned beforehand
[...] the robot might move randomly and observe the visual effect of collisions with obstacles.
Tactile sensors could detect these collisions." Here the random exploration of P1 §3.1 is that
experience: its dataset records every interval that ended at a bumper contact (``metadata
["contacts"]``: sequence, interval, command). :func:`tactile_examples` turns it into examples
*(retina image, command held, contact within* ``horizon`` *intervals)*; so does
:func:`recording_examples` for the robot's own exploration through the act loop
(``anticipation drive --task explore`` writes it as ``tactile.npz``, :func:`load_recording`).
:class:`ContactClassifier` (a small MLP) learns ``P(contact | image, command)``.

:class:`LearnedAvoidancePlan` replaces the three-sector rules of P1 §4.2: on every mental image
it reads the learned contact risk of three candidate commands, gentle left ``(20, 50)``,
forward ``(60, 60)`` and gentle right ``(50, 20)`` mm/s (P1's own speeds), takes the least
risky one (forward's risk lowered by ``forward_bias``, so that it goes straight unless a turn is
clearly safer) and calls the arrangement a dead end when even that one's risk reaches
``threshold``. It has no passage rule: the simulation runs to its horizon, and the drive loop
keeps going while no dead end lies ahead.

That greedy choice looks one step ahead: at a funnel's or a sparse corridor's entrance it goes
straight while straight is the least risky, and finds every candidate risky a few steps later,
before it has turned. So each start image is simulated three times in one batch (the candidate
plans of issue 16's cycle): the greedy plan, and the gentle left and the gentle right turn held
for the first ``branch_hold`` steps, then greedy. The greedy plan is taken whenever it meets no
dead end within the horizon (the branches then change nothing); otherwise the held turn that
meets none, of two the one whose riskiest step is the safer; a dead end only when all three
meet one (docs/results/act.md, "branches").

What it learns from decides whether it works: from the P1 exploration dataset it stops in front
of every passage; from a tactile exploration among brick arrangements
(:mod:`anticipation.act.tactile`) it drove through about two thirds of the validation passages
greedily, and with the turn branches 125 of 144 validation passage drives without a collision
(docs/results/act.md, "the learned policy", "branches").
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from anticipation.device import resolve_device
from anticipation.errors import ConfigError, NotFittedError

CANDIDATES = np.array([[20.0, 50.0], [60.0, 60.0], [50.0, 20.0]], dtype=np.float32)
"""(left turn, forward, right turn) commands the learned plan chooses among (mm/s, P1 §4.2)."""


def tactile_examples(dataset: Any, horizon: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Examples of "holding this command from this image hits something within ``horizon``".

    Every exploration sequence holds one command; its images ``img_1 .. img_L`` are taken at
    the ends of intervals 1..L (P1 §3.1). A contact in interval k (the bumper) labels the images
    ``img_j`` with ``k - j <= horizon`` positive and the earlier ones negative; in a sequence
    without contact an image is negative when the robot held the command for ``horizon`` more
    intervals, and dropped otherwise (the sequence ended before telling). Zero-velocity patterns
    are skipped.

    Returns:
        ``(images (N, 40, 40) float32, commands (N, 2) float32 mm/s, labels (N,) float32)``.
    """
    frames = np.asarray(dataset.frames, dtype=np.float32)
    contacts = {int(c["sequence"]): int(c["step"]) for c in dataset.metadata.get("contacts", [])}
    seq, step = np.asarray(dataset.sequence), np.asarray(dataset.step)
    src, dst, cmd = np.asarray(dataset.src), np.asarray(dataset.dst), np.asarray(dataset.commands)
    images: dict[int, dict[int, int]] = {}
    command: dict[int, np.ndarray] = {}
    for i in range(len(seq)):
        s, k = int(seq[i]), int(step[i])
        imgs = images.setdefault(s, {})
        if k == 0:
            imgs[1] = int(src[i])
        else:
            imgs[k - 1], imgs[k] = int(src[i]), int(dst[i])
            command[s] = cmd[i]
    xs, cs, ys = [], [], []
    for s, imgs in images.items():
        if s not in command:
            continue
        last = max(imgs)
        hit = contacts.get(s)
        for j, f in imgs.items():
            label = _contact_label(None if hit is None else hit - j, last - j, horizon)
            if label is None:
                continue
            xs.append(frames[f])
            cs.append(command[s])
            ys.append(label)
    if not ys:
        raise ConfigError("tactile_examples: the dataset has no moving sequences to learn from")
    return np.stack(xs), np.asarray(cs, np.float32), np.asarray(ys, np.float32)


def _contact_label(to_contact: int | None, left: int, horizon: int) -> float | None:
    """One view's contact label: 1, 0, or ``None`` (dropped: the sequence ends too soon).

    1 when contact comes within ``horizon`` intervals, 0 when it comes later or when the
    command was held ``horizon`` more intervals without one.

    Args:
        to_contact: intervals from this view to the one that ended in contact (``None``: none).
        left: intervals the command was held after this view (this one included).
        horizon: intervals ahead a contact counts.
    """
    if to_contact is not None:
        return 1.0 if to_contact <= horizon else 0.0
    return 0.0 if left >= horizon else None


RECORDING_KEYS = ("images", "commands", "bumped")
"""The arrays of a ``drive --task explore`` recording (``tactile.npz``; ``act.loop.explore``)."""


def recording_examples(
    images: Any, commands: Any, bumped: Any, horizon: int = 2
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`tactile_examples` from a recording of :func:`act.loop.explore` (``tactile.npz``).

    ``images[t]`` is the view before command ``commands[t]`` (2 s), ``bumped[t]`` whether the
    bumpers fired during it. A command is held from step ``a`` to step ``e`` (consecutive
    equal commands, ended by a bump); image ``t`` of it is labelled as in
    :func:`tactile_examples`: positive when the bump comes within ``horizon`` commands
    (``e - t < horizon``), negative when it comes later or when the robot held the command
    without contact for ``horizon`` more commands, dropped otherwise. Zero commands are skipped.

    Args:
        images: ``(S + 1, 40, 40)`` retina images.
        commands: ``(S, 2)`` mm/s.
        bumped: ``(S,)`` bool.
        horizon: intervals ahead a contact counts (default 2, as for the P1 dataset).

    Raises:
        ConfigError: arrays of the wrong shapes, or no moving command to learn from.
    """
    imgs = np.asarray(images, dtype=np.float32)
    cmds = np.asarray(commands, dtype=np.float32)
    hit = np.asarray(bumped, dtype=bool)
    s = len(cmds)
    if cmds.ndim != 2 or cmds.shape[1] != 2 or hit.shape != (s,) or imgs.shape[:1] != (s + 1,):
        raise ConfigError(
            "recording_examples: expected images (S + 1, 40, 40), commands (S, 2) and bumped "
            f"(S,); got {imgs.shape}, {cmds.shape} and {hit.shape}"
        )
    xs, cs, ys = [], [], []
    a = 0
    while a < s:
        e = a
        while not hit[e] and e + 1 < s and np.array_equal(cmds[e + 1], cmds[a]):
            e += 1
        if np.any(cmds[a] != 0):
            for t in range(a, e + 1):
                label = _contact_label(e - t + 1 if hit[e] else None, e - t + 1, horizon)
                if label is None:
                    continue
                xs.append(imgs[t])
                cs.append(cmds[t])
                ys.append(label)
        a = e + 1
    if not ys:
        raise ConfigError("recording_examples: the recording has no moving commands to learn from")
    return np.stack(xs), np.asarray(cs, np.float32), np.asarray(ys, np.float32)


def load_recording(path: Any) -> dict[str, np.ndarray]:
    """The arrays of a ``drive --task explore`` recording (``tactile.npz``).

    Raises:
        ConfigError: not an ``.npz`` file holding ``images``, ``commands`` and ``bumped``.
    """
    return read_npz(
        path,
        RECORDING_KEYS,
        "a `drive --task explore` recording",
        "images (S + 1, 40, 40), commands (S, 2), bumped (S,)",
    )


def read_npz(path: Any, keys: tuple[str, ...], what: str, expected: str) -> dict[str, np.ndarray]:
    """The arrays ``keys`` of an ``.npz`` (never unpickled), or an error naming what is missing.

    Args:
        path: the file.
        keys: the arrays it must hold.
        what: what the file should be, for the message (``"a ... recording"``).
        expected: the arrays and shapes expected, for the message.

    Raises:
        ConfigError: the file cannot be read as ``.npz``, or lacks one of ``keys``.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in keys if k in data.files}
            held = list(data.files)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot read it as {what} (.npz): {exc}") from exc
    missing = [k for k in keys if k not in arrays]
    if missing:
        raise ConfigError(
            f"{path}: not {what}: it lacks {', '.join(missing)} (expected {expected}; it holds "
            f"{', '.join(held) or 'nothing'})"
        )
    return arrays


class ContactClassifier:
    """``P(contact within the horizon | retina image, command)``: a one-hidden-layer MLP.

    The image is block-averaged ``pool x pool`` (default 4: 10 x 10 inputs); the command enters
    as ``(vL, vR) / 60``. Trained full-batch with Adam on the logistic loss.

    Args:
        hidden: hidden units (default 16).
        epochs: full-batch epochs (default 200).
        lr: Adam's learning rate (default 1e-2).
        weight_decay: L2 penalty (default 1e-3).
        pool: block size of the image average (default 4).
        seed: torch seed of the initial weights.
    """

    def __init__(
        self,
        hidden: int = 16,
        epochs: int = 200,
        lr: float = 1e-2,
        weight_decay: float = 1e-3,
        pool: int = 4,
        seed: int = 0,
    ) -> None:
        self.hidden, self.epochs, self.lr = hidden, epochs, lr
        self.weight_decay, self.pool, self.seed = weight_decay, pool, seed

    @property
    def device(self) -> torch.device:
        """The device of the fitted network (the CPU before ``fit``)."""
        net = getattr(self, "net_", None)
        return next(net.parameters()).device if net is not None else torch.device("cpu")

    def _features(self, images: Any, commands: Any, device: torch.device) -> torch.Tensor:
        if isinstance(images, torch.Tensor):
            images = images.detach().cpu()
        if isinstance(commands, torch.Tensor):
            commands = commands.detach().cpu()
        x = torch.as_tensor(np.asarray(images, dtype=np.float32)).to(device)
        x = torch.nn.functional.avg_pool2d(x[:, None], self.pool).flatten(1)
        c = torch.as_tensor(np.asarray(commands, dtype=np.float32)).to(device) / 60.0
        return torch.cat([x, c.expand(x.shape[0], 2)], dim=1)

    def fit(
        self, images: Any, commands: Any, labels: Any, *, device: Any = None
    ) -> ContactClassifier:
        """Learn from examples (:func:`tactile_examples`); returns ``self``.

        ``device``: where to train and then predict (``"cpu"``, ``"cuda"``, ``"auto"``;
        ``None``: :func:`~anticipation.device.default_device`); the initial weights are drawn
        on the CPU, so every device starts alike.
        """
        dev = resolve_device(device, where="ContactClassifier.fit")
        y = torch.as_tensor(np.asarray(labels, dtype=np.float32))
        if y.numel() == 0 or not (0 < float(y.sum()) < y.numel()):
            raise ConfigError(
                "ContactClassifier.fit: the examples need both contacts and free moves; got "
                f"{int(y.sum())} contacts of {y.numel()}. Collect a longer exploration."
            )
        x = self._features(images, commands, dev)
        y = y.to(dev)
        gen = torch.Generator().manual_seed(int(self.seed))
        net = torch.nn.Sequential(
            torch.nn.Linear(x.shape[1], self.hidden),
            torch.nn.Tanh(),
            torch.nn.Linear(self.hidden, 1),
        )
        with torch.no_grad():
            for p in net.parameters():
                p.copy_(torch.randn(p.shape, generator=gen) * 0.1)
        net = net.to(dev)
        pos = float(y.sum())
        loss_fn = torch.nn.BCEWithLogitsLoss()
        params = list(net.parameters())
        m1 = [torch.zeros_like(p) for p in params]
        m2 = [torch.zeros_like(p) for p in params]
        b1, b2 = 0.9, 0.999
        for t in range(1, self.epochs + 1):  # Adam, by hand (torch.optim imports dynamo: ~5 s)
            loss = loss_fn(net(x)[:, 0], y)
            grads = torch.autograd.grad(loss, params)
            with torch.no_grad():
                for p, g, a, b in zip(params, grads, m1, m2, strict=True):
                    g = g + self.weight_decay * p
                    a.mul_(b1).add_(g, alpha=1 - b1)
                    b.mul_(b2).addcmul_(g, g, value=1 - b2)
                    step = self.lr * (a / (1 - b1**t)) / ((b / (1 - b2**t)).sqrt() + 1e-8)
                    p.sub_(step)
        self.net_ = net.eval()
        self.n_examples_, self.n_contacts_ = int(y.numel()), int(pos)
        self.train_loss_ = float(loss.detach())
        return self

    @torch.no_grad()
    def predict_proba(self, images: Any, commands: Any) -> np.ndarray:
        """Contact probabilities ``(B,)`` for images ``(B, 40, 40)`` and commands ``(B, 2)``."""
        if not hasattr(self, "net_"):
            raise NotFittedError("ContactClassifier is not fitted; call fit() first")
        if self.net_[0].weight.device.type == "cpu":
            return self._predict_numpy(images, commands)
        x = self._features(images, commands, self.device)
        return torch.sigmoid(self.net_(x)[:, 0]).cpu().numpy()

    def _predict_numpy(self, images: Any, commands: Any) -> np.ndarray:
        """:meth:`predict_proba` on the CPU in NumPy: the same network, float32.

        The plan asks once per mental step for a handful of images (3 candidates × 3
        branches); a dozen small torch calls cost about 0.3 ms there, NumPy a tenth of it.
        Agrees with the torch path to float32 rounding (tests/act/test_tactile.py).
        """
        if isinstance(images, torch.Tensor):
            images = images.detach().cpu().numpy()
        if isinstance(commands, torch.Tensor):
            commands = commands.detach().cpu().numpy()
        x = self._pooled_numpy(images)
        c = np.broadcast_to(np.asarray(commands, dtype=np.float32) / np.float32(60.0), (len(x), 2))
        w1, b1, w2, b2 = self._numpy_weights()
        z = np.tanh(np.concatenate([x, c], axis=1) @ w1.T + b1) @ w2.T + b2
        return _sigmoid(z[:, 0])

    def _numpy_weights(self) -> tuple[np.ndarray, ...]:
        """The CPU network's (W1, b1, W2, b2) as NumPy views, without a copy.

        A few µs, where ``Module.parameters()`` walks the module tree for about 30.
        """
        first, last = self.net_[0], self.net_[2]
        return tuple(t.detach().numpy() for t in (first.weight, first.bias, last.weight, last.bias))

    def _pooled_numpy(self, images: Any) -> np.ndarray:
        """The image features ``(B, (H // pool) · (W // pool))``, float32, in NumPy."""
        x = np.asarray(images, dtype=np.float32)
        b, h, w = x.shape
        return (_block_mean(h, self.pool) @ x @ _block_mean(w, self.pool).T).reshape(b, -1)

    def candidate_risks(self, images: Any, candidates: Any) -> np.ndarray:
        """Contact probabilities ``(B, K)`` of every image with each of K commands ``(K, 2)``.

        What the learned plan reads at each mental step. On the CPU each image is pooled once
        and its share of the hidden pre-activations computed once for all K commands (the
        network is linear up to its hidden layer); elsewhere, :meth:`predict_proba` on the
        B · K pairs. Both agree to float32 rounding.
        """
        if not hasattr(self, "net_"):
            raise NotFittedError("ContactClassifier is not fitted; call fit() first")
        if isinstance(images, torch.Tensor):
            images = images.detach().cpu().numpy()
        imgs = np.asarray(images, dtype=np.float32)
        cands = np.asarray(candidates, dtype=np.float32).reshape(-1, 2)
        b, k = imgs.shape[0], cands.shape[0]
        if self.net_[0].weight.device.type != "cpu":
            rep = np.repeat(imgs, k, axis=0)
            return self.predict_proba(rep, np.tile(cands, (b, 1))).reshape(b, k)
        x = self._pooled_numpy(imgs)
        w1, b1, w2, b2 = self._numpy_weights()
        f = x.shape[1]
        per_image = x @ w1[:, :f].T + b1  # (B, hidden)
        per_command = (cands / np.float32(60.0)) @ w1[:, f:].T  # (K, hidden)
        z = np.tanh(per_image[:, None, :] + per_command[None]) @ w2[0] + b2[0]
        return _sigmoid(z)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    """The logistic function in float32, written with tanh (no overflow for large ``|z|``)."""
    return (0.5 + 0.5 * np.tanh(0.5 * z)).astype(np.float32)


@functools.lru_cache(maxsize=8)
def _block_mean(n: int, k: int) -> np.ndarray:
    """The ``(n // k, n)`` float32 block-mean matrix: row i averages entries ``k i .. k i + k - 1``.

    A remainder of ``n`` beyond the last whole block is dropped (avg_pool2d's floor). Pools an
    image as ``A x Bᵀ``, two small matrix products (a quarter of a strided mean's time).
    """
    m = np.zeros((n // k, n), np.float32)
    for i in range(n // k):
        m[i, k * i : k * i + k] = 1.0 / k
    m.flags.writeable = False
    return m


@dataclass(frozen=True)
class LearnedAvoidancePlan:
    """The learned replacement of P1's avoidance rules (module docstring).

    Attributes:
        classifier: a fitted :class:`ContactClassifier`.
        threshold: the arrangement is a dead end when the least risky candidate's contact
            risk reaches this (0.3 since the branches; docs/results/act.md).
        forward_bias: subtracted from the forward command's risk before the least risky
            candidate is chosen (0.1; docs/results/act.md): a turn is taken only when it is
            that much safer than going straight.
        max_steps: step cap per simulation.
        branch_hold: steps the two turn branches hold their turn before choosing greedily
            (module docstring; 3, chosen on the validation set-ups); 0 runs the greedy plan
            alone.
    """

    classifier: Any = field(compare=False, repr=False)
    threshold: float = 0.3
    forward_bias: float = 0.1
    max_steps: int = 40
    forward_mm_s: float = 60.0
    branch_hold: int = 3

    def __post_init__(self) -> None:
        h = self.branch_hold
        if isinstance(h, bool) or not isinstance(h, int) or h < 0:
            raise ConfigError(
                f"LearnedAvoidancePlan: branch_hold = {h!r}; allowed: an integer >= 0"
            )

    def reader(self, images: np.ndarray) -> np.ndarray:
        """Risks ``(B, 3)`` of (left turn, forward, right turn) for images ``(B, 40, 40)``."""
        imgs = np.asarray(images, dtype=np.float32)
        if hasattr(self.classifier, "candidate_risks"):
            return self.classifier.candidate_risks(imgs, CANDIDATES).astype(float)
        b = imgs.shape[0]  # any classifier with predict_proba(images, commands)
        rep = np.repeat(imgs, len(CANDIDATES), axis=0)
        cmds = np.tile(CANDIDATES, (b, 1))
        return self.classifier.predict_proba(rep, cmds).reshape(b, len(CANDIDATES)).astype(float)

    def decide(self, risks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Risks ``(B, 3)`` -> commands ``(B, 2)`` mm/s and status (``simulate.plans`` codes)."""
        from anticipation.simulate.plans import CONTINUE, DEAD_END

        r = np.asarray(risks, dtype=np.float64)
        side = np.where(r[:, 0] <= r[:, 2], 0, 2)  # the safer turn (a tie: left)
        rows = np.arange(len(r))
        choice = np.where(r[:, 1] - self.forward_bias <= r[rows, side], 1, side)  # tie: forward
        choice = np.where((choice == 1) & (r[:, 1] >= self.threshold), side, choice)
        safe = r[rows, choice] < self.threshold
        commands = CANDIDATES[choice].copy()
        status = np.where(safe, CONTINUE, DEAD_END).astype(np.int8)
        commands[~safe] = 0.0
        return commands, status

    def run(
        self,
        anticipator: Any,
        images: Any,
        sectors: Any,
        keep: bool = False,
        progress: bool | None = False,
    ) -> Any:
        """Simulate from each start image; ``sectors`` is :meth:`reader` (``run_rule_plan``).

        With ``branch_hold`` > 0 the result of each start image is the branch chosen as the
        module docstring says; its ``steps`` count the prediction steps of all three branches
        (what the choice cost), its readings, commands and images are the chosen branch's.
        """
        from anticipation.simulate.plans import run_rule_plan

        if self.branch_hold == 0:
            return run_rule_plan(
                self.decide, anticipator, images, sectors, self.max_steps, keep, progress
            )
        start = np.asarray(images.cpu() if isinstance(images, torch.Tensor) else images)
        n = start.shape[0]
        res = run_rule_plan(
            self._branch_decide(n),
            anticipator,
            np.repeat(start, len(_BRANCH_TURN), axis=0),
            sectors,
            self.max_steps,
            keep,
            progress,
        )
        return _pick_branches(res, n)

    def _branch_decide(self, n: int) -> Any:
        """``decide`` for ``n`` start images × the branches (greedy, left held, right held).

        ``run_rule_plan`` asks once per step for the simulations still running, in their
        order, and drops exactly those given a stop code; the closure follows that to know
        each row's branch and the step.
        """
        from anticipation.simulate.plans import CONTINUE, DEAD_END

        turn = np.tile(_BRANCH_TURN, n)
        state = {"rows": np.arange(len(turn)), "t": 0}

        def decide(risks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            rows, t = state["rows"], state["t"]
            commands, status = self.decide(risks)
            if t < self.branch_hold:
                held = np.flatnonzero(turn[rows] >= 0)
                k = turn[rows][held]
                safe = np.asarray(risks, dtype=np.float64)[held, k] < self.threshold
                commands[held] = np.where(safe[:, None], CANDIDATES[k], 0.0)
                status[held] = np.where(safe, CONTINUE, DEAD_END)
            state["rows"], state["t"] = rows[status == CONTINUE], t + 1
            return commands, status

        return decide


_BRANCH_TURN = np.array([-1, 0, 2])
"""Per branch the candidate held for ``branch_hold`` steps: none (greedy), left, right."""


def _pick_branches(res: Any, n: int) -> Any:
    """Per start image the chosen branch of ``res`` (rows ``3 i .. 3 i + 2``), as one result."""
    from anticipation.simulate.plans import DEAD_END, VERDICTS, PlanResult

    b = len(_BRANCH_TURN)
    pick = []
    for i in range(n):
        clear = [r for r in range(b * i, b * i + b) if res.verdicts[r] != VERDICTS[DEAD_END]]
        if not clear or clear[0] == b * i:  # greedy is clear, or nothing is: greedy's result
            pick.append(b * i)
        else:  # the held turn whose riskiest step (its least risky candidate) is the safer
            pick.append(min(clear, key=lambda r: float(res.sectors[r].min(axis=1).max())))
    return PlanResult(
        verdicts=[res.verdicts[r] for r in pick],
        steps=res.steps.reshape(n, b).sum(axis=1),
        sectors=[res.sectors[r] for r in pick],
        commands=[res.commands[r] for r in pick],
        images=None if res.images is None else [res.images[r] for r in pick],
    )

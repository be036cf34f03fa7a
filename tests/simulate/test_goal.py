import math

import numpy as np
import pytest
import torch

from anticipation.errors import ConfigError
from anticipation.simulate.chain import Chain
from anticipation.simulate.goal import (
    CrossEntropy,
    FastAnnealing,
    GoalObjective,
    OptimizeResult,
    Powell,
    make_optimizer,
    plan_goal,
    proximity_penalty,
    speed_penalty,
)


class Forward:
    """Toy forward model: every sector grows by v_L / 10 px per link (v_R has no effect)."""

    def predict(self, s, c):
        return s + c[:, :1] / 10


def test_speed_penalty_hand_values():
    cmds = np.array([[[60.0, -60.0], [70.0, 0.0]], [[-65.0, 0.0], [0.0, 61.0]]])
    np.testing.assert_allclose(speed_penalty(cmds), [100.0, 26.0])
    np.testing.assert_allclose(speed_penalty(cmds, v_max=70.0), [0.0, 0.0])
    torch_out = speed_penalty(torch.tensor(cmds))
    assert isinstance(torch_out, torch.Tensor)
    np.testing.assert_allclose(torch_out.numpy(), [100.0, 26.0])


def test_proximity_penalty_hand_values():
    pred = np.full((2, 3, 10), 50.0)
    pred[0, 0, 0] = 10.0  # the observation itself is never penalised
    pred[1, 2, 4] = 37.0
    pred[1, 1, 9] = 39.0
    np.testing.assert_allclose(proximity_penalty(pred, 40.0), [0.0, 9.0 + 1.0])
    per_sector = np.full(10, 40.0)
    per_sector[4] = 30.0
    np.testing.assert_allclose(proximity_penalty(pred, per_sector), [0.0, 1.0])
    np.testing.assert_allclose(proximity_penalty(pred, None), [0.0, 0.0])


def test_objective_is_weighted_sum_of_terms():
    obj = GoalObjective(
        Chain(Forward()),
        np.full(10, 50.0),
        sector=2,
        target=55.0,
        speed_weight=2.0,
        min_distance_px=49.0,
        proximity_weight=3.0,
    )
    cmds = np.array([[[70.0, 0.0]], [[-20.0, 0.0]], [[50.0, 80.0]]])
    terms = obj.evaluate(cmds)
    np.testing.assert_allclose(terms.error, [4.0, 49.0, 0.0])
    np.testing.assert_allclose(terms.speed, [100.0, 0.0, 400.0])
    np.testing.assert_allclose(terms.proximity, [0.0, 10 * 1.0, 0.0])
    np.testing.assert_allclose(obj(cmds), terms.error + 2 * terms.speed + 3 * terms.proximity)
    assert obj.n_evals == 6


def _multimodal(x):
    x = x[:, 0]
    return 0.05 * (x - 3.0) ** 2 + 2.0 * (1.0 - np.cos(2 * np.pi * (x - 3.0)))


def test_carter_annealer_finds_global_minimum_of_multimodal_function():
    # local minima near every integer; the global one at x = 3; start in the basin of x = -6
    res = FastAnnealing(learning_rate=0.5).minimize(
        _multimodal, np.array([-6.0]), np.random.default_rng(2)
    )
    assert abs(res.x[0] - 3.0) < 0.05
    assert res.cost < 1e-3
    local = Powell().minimize(_multimodal, np.array([-6.0]), np.random.default_rng(0))
    assert abs(local.x[0] - 3.0) > 0.5  # a local method stays in a local basin


def test_annealer_is_deterministic_for_a_seed():
    a = FastAnnealing().minimize(_multimodal, np.array([0.5]), np.random.default_rng(5))
    b = FastAnnealing().minimize(_multimodal, np.array([0.5]), np.random.default_rng(5))
    assert np.array_equal(a.x, b.x) and a.cost == b.cost and a.n_evals == b.n_evals


@pytest.mark.parametrize("opt", [FastAnnealing(), Powell(), CrossEntropy()])
def test_optimisers_minimise_a_quadratic(opt):
    centre = np.array([[10.0, -20.0], [5.0, 30.0]])

    def quad(x):
        return ((x - centre) ** 2).sum(axis=(1, 2))

    res = opt.minimize(quad, np.zeros((2, 2)), np.random.default_rng(0))
    assert isinstance(res, OptimizeResult) and res.x.shape == (2, 2)
    np.testing.assert_allclose(res.x, centre, atol=0.05)
    assert res.n_evals > 0


def test_noise_aware_cem_prefers_the_solution_noise_disturbs_least():
    # every point of the hyperbola x1 x2 = 100 is an exact solution; speed errors disturb the
    # outcome least where the gradient (x2, x1) is shortest, at x1 = x2 = ±10
    def hyperbola(x):
        x = x.reshape(x.shape[0], 2)
        return (x[:, 0] * x[:, 1] / 10.0 - 10.0) ** 2

    errors = np.random.default_rng(99).standard_normal((20_000, 2)) * 3.0

    def expected(x):
        return float(hyperbola(x.reshape(1, 2) + errors).mean())

    best = expected(np.array([10.0, 10.0]))
    cem = CrossEntropy(execution_noise_mm_s=3.0)
    for seed in range(4):
        res = cem.minimize(hyperbola, np.array([[5.0, 30.0]]), np.random.default_rng(seed))
        assert expected(res.x) <= 1.1 * best
        assert res.cost == pytest.approx(float(hyperbola(res.x[None])[0]))  # the nominal cost
        assert res.cost <= cem.nominal_cap
        # nominal + 16 perturbed per ranked point, and the nominal cost of the result
        assert (res.n_evals - 1) % (1 + cem.noise_samples) == 0
    again = cem.minimize(hyperbola, np.array([[5.0, 30.0]]), np.random.default_rng(3))
    assert np.array_equal(res.x, again.x)
    # the nominal method lands anywhere on the hyperbola (from this start, seed 1: x1/x2 = 0.3)
    plain = CrossEntropy().minimize(hyperbola, np.array([[5.0, 30.0]]), np.random.default_rng(1))
    assert plain.cost < 1e-3 and expected(plain.x) > 1.5 * best


@pytest.mark.parametrize("method", ["anneal", "powell", "cem"])
def test_link_growing_stops_at_first_sufficient_length(method):
    # one link changes a sector by at most 6 px (|v_L| <= 60): +15 px needs 3 links
    plan = plan_goal(
        Forward(),
        np.full(10, 50.0),
        sector=4,
        target=65.0,
        optimizer=make_optimizer(method),
        seed=0,
    )
    assert plan.found and plan.n_links == 3 and len(plan.attempts) == 3
    assert abs(plan.error_px) <= 0.5
    assert np.all(np.abs(plan.commands) <= 60.0)
    np.testing.assert_allclose([a["error_px"] for a in plan.attempts[:2]], [-9.0, -3.0], atol=0.05)
    np.testing.assert_allclose(plan.predicted[-1, 4], 65.0 + plan.error_px)


class Recorder:
    """An optimiser that records its starting points and returns them unchanged."""

    def __init__(self):
        self.starts = []

    def minimize(self, objective, x0, rng):
        self.starts.append(x0.copy())
        return OptimizeResult(x0, float(objective(x0[None])[0]), 1)


def test_every_length_restarts_from_zero_speeds_and_failure_returns_best():
    rec = Recorder()
    plan = plan_goal(Forward(), np.full(10, 50.0), 0, 80.0, rec, max_links=4)
    assert [s.shape for s in rec.starts] == [(1, 2), (2, 2), (3, 2), (4, 2)]
    assert all(not s.any() for s in rec.starts)
    assert not plan.found and plan.n_evals == 4
    assert plan.error_px == pytest.approx(-30.0)


def test_already_at_goal_needs_one_link():
    plan = plan_goal(Forward(), np.full(10, 50.0), 0, 50.2, Powell())
    assert plan.found and plan.n_links == 1


def test_proximity_penalty_steers_the_plan():
    class Coupled:
        """v_L moves sector 0 up and sector 1 down; v_R moves sector 0 up only."""

        def predict(self, s, c):
            out = s.copy()
            out[:, 0] += c[:, 0] / 10 + c[:, 1] / 20
            out[:, 1] -= c[:, 0] / 10
            return out

    start = np.full(10, 50.0)
    free = plan_goal(Coupled(), start, 0, 53.0, Powell(), min_distance_px=None)
    safe = plan_goal(Coupled(), start, 0, 53.0, Powell(), min_distance_px=49.5)
    assert free.found and safe.found
    assert safe.predicted[1:, 1].min() >= 49.5 - 0.05
    assert free.predicted[1:, 1].min() < 49.0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: make_optimizer("newton"), "unknown optimisation method 'newton'"),
        (lambda: FastAnnealing(learning_rate=-1.0), "'learning_rate' parameter of FastAnnealing"),
        (lambda: CrossEntropy(elite_fraction=0.0), "'elite_fraction' parameter of CrossEntropy"),
        (
            lambda: CrossEntropy(execution_noise_mm_s=-1.0),
            "'execution_noise_mm_s' parameter of CrossEntropy",
        ),
        (lambda: Powell(ftol=0.0), "'ftol' parameter of Powell"),
        (
            lambda: GoalObjective(Chain(Forward()), np.zeros(10), 10, 50.0),
            "sector must be an int in \\[0, 9\\]",
        ),
        (
            lambda: plan_goal(Forward(), np.zeros(10), 0, 1.0, Powell(), max_links=0),
            "max_links must be an int >= 1",
        ),
        (
            lambda: plan_goal(Forward(), np.zeros(10), 0, math.nan, Powell()),
            "target must be a finite number",
        ),
    ],
)
def test_bad_inputs(call, message):
    with pytest.raises(ConfigError, match=message):
        call()

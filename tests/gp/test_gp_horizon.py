"""The cost over a horizon of decisions (gp.horizon) against independent references.

* the interpolation: exact where it must be, and the rollouts' 2-D slabs equal to the 4-D
  multilinear interpolation;
* the propagation: its J(s, a) against plain Monte-Carlo rollouts of the same model (each
  decision's cost realised from a sampled CoP error, not taken in expectation) on a synthetic
  system and on a model of the plant's own data;
* the table: on a synthetic linear system whose CoP first moves the wrong way, the best
  action over the horizon is the analytic minimiser, and differs from the one-step best.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import torch

from controller.ik import ACTIONS, NO_CHANGE
from gp.cost import CostSettings, expected_saturating_cost, saturating_cost
from gp.exact import FitSettings
from gp.hgp import HGPSettings, build_table, grid_points
from gp.horizon import horizon_costs
from gp.table import ReductionRule
from harness.common.errors import HarnessError

COST = CostSettings(half_widths=(0.01, 0.02))
W = COST.weights()
Z = torch.zeros(2, dtype=torch.float64)
REAL_DATA = Path(__file__).resolve().parents[1] / "data" / "hgp_quick_cop.npz"


def _eq9(mean: torch.Tensor, var: torch.Tensor) -> torch.Tensor:
    return expected_saturating_cost(mean, var, Z, W)


# ---- interpolation ------------------------------------------------------------------------------
def multilinear(levels: torch.Tensor, values: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Values on a 4-D grid interpolated at ``points``: the reference the rollouts' slabs
    are checked against, written independently of gp.horizon.

    ``levels``: ``(4, G)`` increasing levels per dimension; ``values``: ``(G⁴, K)`` in the
    grid's C order (:func:`gp.hgp.grid_points`); ``points``: ``(N, 4)``, clamped to the
    grid. Returns ``(N, K)``; exact at the grid states and for functions linear in each
    dimension.
    """
    dims, g = levels.shape
    assert dims == 4 and values.shape[0] == g**4 and points.shape[-1] == 4
    lower, frac = [], []
    for d in range(4):
        lv = levels[d]
        x = points[:, d].clamp(lv[0], lv[-1]).contiguous()
        i = (torch.searchsorted(lv, x, right=True) - 1).clamp(0, g - 2)
        lower.append(i)
        frac.append((x - lv[i]) / (lv[i + 1] - lv[i]))
    out = torch.zeros(points.shape[0], values.shape[1], dtype=values.dtype)
    for corner in itertools.product((0, 1), repeat=4):
        weight = torch.ones(points.shape[0], dtype=values.dtype)
        flat = torch.zeros(points.shape[0], dtype=torch.int64)
        for d, c in enumerate(corner):
            weight = weight * (frac[d] if c else 1.0 - frac[d])
            flat = flat * g + lower[d] + c
        out += weight[:, None] * values[flat]
    return out


def _levels(g: int = 5) -> np.ndarray:
    return np.stack([np.linspace(-1.0 - d, 2.0 + 0.5 * d, g) for d in range(4)])


def test_multilinear_is_exact_at_grid_states_and_for_multilinear_functions():
    levels = _levels()
    grid = torch.as_tensor(grid_points(levels))
    rng = np.random.default_rng(0)
    values = torch.as_tensor(rng.standard_normal((len(grid), 3)))
    np.testing.assert_allclose(multilinear(torch.as_tensor(levels), values, grid), values)
    # f(x) = 1 + x0 − 2 x1 x2 + x0 x1 x2 x3 is linear in each dimension: reproduced anywhere
    # inside the grid, and held at its bound outside it
    f = lambda x: 1 + x[:, 0] - 2 * x[:, 1] * x[:, 2] + x[:, 0] * x[:, 1] * x[:, 2] * x[:, 3]  # noqa: E731
    lo, hi = levels[:, 0], levels[:, -1]
    inside = torch.as_tensor(lo + (hi - lo) * rng.random((200, 4)))
    got = multilinear(torch.as_tensor(levels), f(grid)[:, None], inside)[:, 0]
    np.testing.assert_allclose(got, f(inside), rtol=1e-12, atol=1e-12)
    outside = inside.clone()
    outside[:, 1] = torch.as_tensor(hi[1] + 5.0)
    clamped = outside.clone()
    clamped[:, 1] = torch.as_tensor(hi[1])
    got = multilinear(torch.as_tensor(levels), f(grid)[:, None], outside)[:, 0]
    np.testing.assert_allclose(got, f(clamped), rtol=1e-12, atol=1e-12)


def _random_moments(g: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    gen = torch.Generator().manual_seed(seed)
    n = g**4
    mean = 0.02 * torch.randn(n, len(ACTIONS), 2, generator=gen, dtype=torch.float64)
    var = 1e-5 * torch.rand(n, len(ACTIONS), 2, generator=gen, dtype=torch.float64)
    return mean, var


def _cop_levels(g: int) -> np.ndarray:
    """Grid levels of a cop state [ē_x, q_Ap, ē_y, q_Ar] (m, rad, m, rad)."""
    return np.stack(
        [np.linspace(-0.03, 0.03, g), np.linspace(-0.15, 0.15, g),
         np.linspace(-0.05, 0.05, g), np.linspace(-0.15, 0.15, g)]
    )  # fmt: skip


def _rollouts_by_4d_interpolation(mean, var, levels, horizon, rollouts, seed):
    """J by the module text's recursion written plainly: all four dimensions interpolated
    at every point, the same draws as gp.horizon takes from the seed."""
    lv = torch.as_tensor(levels)
    grid = torch.as_tensor(grid_points(levels))
    follow = torch.cat([mean[:, NO_CHANGE], var[:, NO_CHANGE]], dim=-1)
    draws = torch.randn(
        horizon - 1, rollouts, 2, generator=torch.Generator().manual_seed(seed), dtype=mean.dtype
    )
    a = torch.as_tensor(ACTIONS)
    e = mean[:, :, None, :] + var[:, :, None, :].sqrt() * draws[0]
    q = (grid[:, None, 1::2] + a[None]).unsqueeze(2).expand_as(e)
    total = _eq9(mean, var)
    for h in range(1, horizon):
        points = torch.stack([e[..., 0], q[..., 0], e[..., 1], q[..., 1]], dim=-1)
        mv = multilinear(lv, follow, points.reshape(-1, 4)).reshape(*e.shape[:3], 4)
        total = total + _eq9(mv[..., :2], mv[..., 2:]).mean(-1)
        e = mv[..., :2] + mv[..., 2:].sqrt() * draws[min(h, horizon - 2)]
    return total


def test_the_rollouts_slabs_equal_the_4d_interpolation():
    g = 4
    mean, var = _random_moments(g, seed=1)
    levels = _cop_levels(g)
    got, se = horizon_costs(mean, var, levels, ACTIONS, NO_CHANGE, _eq9, 3, 16, seed=5)
    want = _rollouts_by_4d_interpolation(mean, var, levels, 3, 16, seed=5)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    assert torch.all(se > 0)
    one, se1 = horizon_costs(mean, var, levels, ACTIONS, NO_CHANGE, _eq9, 1, 16, seed=5)
    np.testing.assert_array_equal(one, _eq9(mean, var))  # H = 1: Eq. 9 of the next decision
    assert torch.all(se1 == 0)


def test_bad_horizons_are_refused():
    mean, var = _random_moments(3, seed=0)
    for horizon, rollouts in ((0, 8), (2, 0)):
        with pytest.raises(HarnessError, match="must be >= 1"):
            horizon_costs(mean, var, _cop_levels(3), ACTIONS, NO_CHANGE, _eq9, horizon, rollouts, 0)
    with pytest.raises(HarnessError, match="not the no-change action"):
        horizon_costs(mean, var, _cop_levels(3), ACTIONS, 0, _eq9, 2, 8, 0)
    with pytest.raises(HarnessError, match=r"horizon = 2 needs the cop state"):
        HGPSettings(horizon=2)


# ---- Monte-Carlo rollouts of the same model ----------------------------------------------------
def _monte_carlo(mean, var, levels, state, action, horizon, n, seed):
    """Plain rollouts of the model from grid state ``state`` under ``action`` then no change:
    every decision's CoP error sampled from the model's predictive distribution at the path's
    state, and its cost c(x) realised. Returns the mean of the summed costs and its standard
    error."""
    lv = torch.as_tensor(levels)
    grid = torch.as_tensor(grid_points(levels))
    follow = torch.cat([mean[:, NO_CHANGE], var[:, NO_CHANGE]], dim=-1)
    gen = torch.Generator().manual_seed(seed)
    m, v = mean[state, action], var[state, action]
    q = grid[state, 1::2] + torch.as_tensor(ACTIONS[action])
    total = torch.zeros(n, dtype=torch.float64)
    x = m + v.sqrt() * torch.randn(n, 2, generator=gen, dtype=torch.float64)
    for h in range(horizon):
        total += saturating_cost(x, Z, W)
        if h + 1 < horizon:
            points = torch.stack([x[:, 0], q[0].expand(n), x[:, 1], q[1].expand(n)], dim=-1)
            mv = multilinear(lv, follow, points)
            x = mv[:, :2] + mv[:, 2:].clamp_min(0).sqrt() * torch.randn(
                n, 2, generator=gen, dtype=torch.float64
            )
    return float(total.mean()), float(total.std() / n**0.5)


def _check_against_monte_carlo(mean, var, levels, horizon: int, seed: int, count: int = 12):
    """J of ``count`` random (state, action) pairs against 40 000 plain rollouts each. The
    pairs are drawn among the informative ones, whose costs are neither nil nor saturated (a
    saturated cost is the same under any propagation, and its Monte-Carlo spread is a rare
    event's)."""
    got, se = horizon_costs(mean, var, levels, ACTIONS, NO_CHANGE, _eq9, horizon, 256, seed=11)
    per_decision = got.numpy() / horizon
    informative = np.argwhere((per_decision > 0.05) & (per_decision < 0.95))
    assert len(informative) >= 10 * count, len(informative)
    rng = np.random.default_rng(seed)
    pairs = informative[rng.choice(len(informative), size=count, replace=False)]
    z = []
    for k, (state, action) in enumerate(pairs):
        mc, mc_se = _monte_carlo(mean, var, levels, state, action, horizon, 40_000, seed=100 + k)
        z.append((float(got[state, action]) - mc) / np.hypot(float(se[state, action]), mc_se))
    assert np.max(np.abs(z)) < 3.0, np.round(z, 2)


def test_horizon_cost_agrees_with_monte_carlo_rollouts_on_a_synthetic_model():
    """Moments of a nonlinear synthetic model on a 5⁴ grid, spread comparable to the cost's
    width so that the propagated uncertainty matters; tolerance 3 combined standard errors."""
    g = 5
    levels = _cop_levels(g)
    grid = torch.as_tensor(grid_points(levels))
    a = torch.as_tensor(ACTIONS)
    ex, qp, ey, qr = (grid[:, i, None] for i in range(4))
    mean = torch.stack(
        [0.5 * ex - 0.02 * torch.sin(8 * (qp + a[:, 0])) + 0.05 * a[:, 0],
         0.6 * ey - 0.1 * (qr + a[:, 1]) + 0.2 * ex * ey / 0.05],
        dim=-1,
    )  # fmt: skip
    var = (torch.tensor([0.006, 0.012], dtype=torch.float64) ** 2) * (1 + 100 * mean.abs())
    _check_against_monte_carlo(mean, var, levels, horizon=3, seed=0)


def test_horizon_cost_agrees_with_monte_carlo_rollouts_on_a_model_of_the_plants_data():
    """The HGP fitted on the plant's own tuples (the quick preset's data, ``tests/data``),
    small enough for a test; its layer-2 moments are what the table's propagation uses."""
    with np.load(REAL_DATA) as data:
        states, action_index, e_next = data["states"], data["action_index"], data["e_bar_next"]
    settings = HGPSettings(
        n_max=19, n_fit=19, n_min=15, grid_levels=5, layer1_fit=FitSettings(iterations=60),
        layer2_fit_states=16, layer2_fit=FitSettings(iterations=60, init_lengthscale=2.0),
        state="cop", horizon=2, rollouts=256,
    )  # fmt: skip
    result = build_table(
        states, action_index, e_next, ACTIONS, (0.0, 0.0), settings, COST, ReductionRule(), 0
    )
    mean, var = result.moments
    _check_against_monte_carlo(mean, var, result.table.grid_levels, horizon=3, seed=1)


# ---- the table on a system whose best action over the horizon differs ---------------------------
# Per axis ē' = ρ ē + b a − g (q + a) + ε and q' = q + a: an ankle change first moves the CoP
# error by (b − g) a, the wrong way, and one decision later by (ρ (b − g) − g) a, the right
# way and for good (q stays moved).
RHO, B, G, NOISE_SD = 0.3, 0.4, 0.25, 0.001
BOUNDS = np.array([[-0.02, 0.02], [-0.1, 0.1], [-0.02, 0.02], [-0.1, 0.1]])


def _nonminimum_phase_data(per_action: int, seed: int):
    rng = np.random.default_rng(seed)
    action_index = np.repeat(np.arange(len(ACTIONS)), per_action)
    rng.shuffle(action_index)
    n = len(action_index)
    states = BOUNDS[:, 0] + (BOUNDS[:, 1] - BOUNDS[:, 0]) * rng.random((n, 4))
    a = ACTIONS[action_index]
    e, q = states[:, 0::2], states[:, 1::2]
    e_next = RHO * e + B * a - G * (q + a) + NOISE_SD * rng.standard_normal((n, 2))
    return states, action_index, e_next


def _analytic_costs(levels: np.ndarray, horizon: int) -> np.ndarray:
    """J(s, a) of the true linear model, clamped to the grid as the table's model is: each
    axis's ē after the first decision integrated on a fine grid (the axes are independent, so
    E[Π f_i] = Π E[f_i])."""
    grid = grid_points(levels)
    w = W.numpy()
    z = np.linspace(-8, 8, 161)
    pdf = np.exp(-0.5 * z * z)
    pdf /= pdf.sum()
    var = NOISE_SD**2

    def factor(mu, axis):  # f_i of Eq. 9 for ē ~ N(mu, σ²)
        s = 1 + var * w[axis]
        return np.exp(-0.5 * mu * mu * w[axis] / s) / np.sqrt(s)

    first = np.ones((len(grid), len(ACTIONS)))
    later = np.ones((len(grid), len(ACTIONS)))
    for axis in (0, 1):
        e, q = grid[:, 2 * axis, None], grid[:, 2 * axis + 1, None]
        a = ACTIONS[None, :, axis]
        mu1 = RHO * e + (B - G) * a - G * q
        first *= factor(mu1, axis)
        if horizon == 2:
            q1 = np.clip(q + a, *levels[2 * axis + 1, [0, -1]])
            e1 = np.clip(mu1[..., None] + NOISE_SD * z, *levels[2 * axis, [0, -1]])
            later *= (factor(RHO * e1 - G * q1[..., None], axis) * pdf).sum(-1)
    return (1 - first) + ((1 - later) if horizon == 2 else 0.0)


def test_the_horizon_tables_best_action_is_the_analytic_minimiser_where_one_step_differs():
    states, action_index, e_next = _nonminimum_phase_data(per_action=80, seed=0)
    settings = HGPSettings(
        n_max=80, n_fit=50, n_min=30, grid_levels=7, layer2_fit_states=16,
        layer2_fit=FitSettings(iterations=150, init_lengthscale=2.0), state="cop",
        horizon=2, rollouts=32,
    )  # fmt: skip
    rule = ReductionRule()
    result = build_table(states, action_index, e_next, ACTIONS, (0.0, 0.0), settings, COST, rule, 0)
    table = result.table
    horizon_best = _analytic_costs(table.grid_levels, horizon=2).argmin(1)
    one_step_best = _analytic_costs(table.grid_levels, horizon=1).argmin(1)
    chosen = np.array([table.best_action(i) for i in range(table.n_states)])
    # the test can tell the two costs apart: a one-step table would fail it
    assert np.mean(one_step_best == horizon_best) < 0.3
    agreement = float(np.mean(chosen == horizon_best))
    # the same model scored one decision ahead is the one-step cost's minimiser
    one_step = _eq9(*result.moments).numpy().argmin(1)
    one_step_agreement = float(np.mean(one_step == one_step_best))
    print(f"horizon {agreement:.4f}, one step {one_step_agreement:.4f}")
    assert agreement >= 0.95, agreement
    assert one_step_agreement >= 0.95, one_step_agreement

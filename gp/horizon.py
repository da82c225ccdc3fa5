"""The expected cost of an action over a horizon of H decisions, by sampled rollouts.

One decision's cost (Eq. 9, :mod:`gp.cost`) scores only where the CoP error is at the next
decision; what an ankle change does lasts longer (it first moves the CoP the wrong way, then
settles, ``docs/decisions.md``). The cost of action a at grid state s is therefore summed over
H decisions, a taken at the first and the no-change action at the ones after it::

    J(s, a) = E[c(x₁)] + Σ_{h=2..H} E[c(x_h)],   x₁ ~ N(μ(s, a), σ²(s, a)),
                                                  x_h ~ N(μ(s_{h−1}, 0), σ²(s_{h−1}, 0))

The model is the HGP's, for the ``cop`` state s = [ē_x, q_Ap, ē_y, q_Ar] (:mod:`gp.state`):
the predicted ē is the next state's ē (x ~ N(μ, σ²) per axis, Eq. 8), the ankle angles move by
the action (q' = q + a; measured on the quick data: the residual's standard deviation is
3 mrad in pitch and 8 mrad in roll against levels 20 mrad apart), and between grid states the
predictive moments of the no-change action are interpolated multilinearly (clamped at the
grid's bounds), since the table's GP predictions live on the grid.

The expectation over the later decisions is estimated by ``rollouts`` sampled paths per
(state, action), with common random numbers (the same standard normal draws for every state
and action, from the seed), so that the costs of neighbouring actions differ by their model,
not by their draws. Each decision's term is Eq. 9 of the path's predictive moments (the
expectation over that decision's own spread is exact); only the earlier decisions' spread is
sampled. With ``horizon = 1`` this is Eq. 9 of the first decision, the paper's cost.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import torch

from harness.common.errors import HarnessError

CostFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def _cell(levels: torch.Tensor, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The lower grid index and the fraction towards the next level, clamped to the grid."""
    x = x.clamp(levels[0], levels[-1]).contiguous()
    i = (torch.searchsorted(levels, x, right=True) - 1).clamp(0, levels.shape[0] - 2)
    return i, (x - levels[i]) / (levels[i + 1] - levels[i])


def horizon_costs(
    mean: torch.Tensor,
    var: torch.Tensor,
    levels: np.ndarray,
    actions: np.ndarray,
    no_change: int,
    cost: CostFn,
    horizon: int,
    rollouts: int,
    seed: int,
) -> tuple[torch.Tensor, torch.Tensor]:
    """J(s, a) of the module text for every grid state and action, and its standard error.

    ``mean``, ``var``: the predictive moments of the next ē ``(S, A, 2)`` at the grid states
    (C order of ``levels``); ``actions``: ``(A, 2)`` ankle changes; ``no_change``: the index
    of the zero action; ``cost(mean, var)``: one decision's expected cost, over the last
    dimension of size 2. Returns two ``(S, A)`` tensors: J and the standard error of its
    rollout estimate (zero for ``horizon = 1``).

    A path's ankle angles are fixed after the first decision (the no-change action follows),
    so the interpolation along them depends only on the grid's ankle levels and the action:
    it is done once per (q_Ap level, q_Ar level, action), giving a 2-D slab over the ē
    levels that every rollout of those states then interpolates bilinearly. The same numbers
    as interpolating all four dimensions at each point (the tests check it), with four
    gathers per point instead of sixteen.
    """
    if horizon < 1 or rollouts < 1:
        raise HarnessError(f"horizon = {horizon} and rollouts = {rollouts} must be >= 1")
    first = cost(mean, var)
    if horizon == 1:
        return first, torch.zeros_like(first)
    lv = torch.as_tensor(np.asarray(levels, dtype=np.float64))
    a = torch.as_tensor(np.asarray(actions, dtype=np.float64))
    if not torch.all(a[no_change] == 0):
        raise HarnessError(f"action {no_change} is not the no-change action")
    g, n_act = lv.shape[1], a.shape[0]
    # the grid's states as (ē_x, q_Ap, ē_y, q_Ar) levels, and the no-change action's moments
    # as (q_Ap, q_Ar, ē_x, ē_y, [μ_x, μ_y, σ²_x, σ²_y])
    by_level = torch.arange(g**4).reshape(g, g, g, g)
    follow = torch.cat([mean[:, no_change], var[:, no_change]], dim=-1)
    follow = follow.reshape(g, g, g, g, 4).permute(1, 3, 0, 2, 4)
    gen = torch.Generator().manual_seed(int(seed))
    draws = torch.randn(horizon - 1, rollouts, 2, generator=gen, dtype=mean.dtype)
    later = torch.empty(mean.shape[:2], dtype=mean.dtype)
    spread = torch.full(mean.shape[:2], float("nan"), dtype=mean.dtype)  # one path: unknown
    ip, tp = _cell(lv[1], lv[1][:, None] + a[None, :, 0])  # (G, A): q_Ap level + a_p
    ir, tr = _cell(lv[3], lv[3][:, None] + a[None, :, 1])
    base = (torch.arange(n_act) * (g * g))[None, :, None]  # each action's slab
    for jp, jr in itertools.product(range(g), range(g)):
        wp = tp[jp][:, None, None, None]
        wr = tr[jr][:, None, None, None]
        i0, i1 = ip[jp], ir[jr]
        slab = (
            (1 - wp) * (1 - wr) * follow[i0, i1]
            + wp * (1 - wr) * follow[i0 + 1, i1]
            + (1 - wp) * wr * follow[i0, i1 + 1]
            + wp * wr * follow[i0 + 1, i1 + 1]
        ).reshape(n_act * g * g, 4)  # (A·G·G, 4): ē levels for each action
        states = by_level[:, jp, :, jr].reshape(-1)  # the G² states with these ankle levels
        m = mean[states][:, :, None, :]  # (G², A, 1, 2)
        v = var[states][:, :, None, :]
        e = m + v.sqrt() * draws[0]  # (G², A, R, 2): ē after the first decision
        path_cost = torch.zeros(e.shape[:3], dtype=mean.dtype)
        for h in range(1, horizon):
            ix, tx = _cell(lv[0], e[..., 0])
            iy, ty = _cell(lv[2], e[..., 1])
            wx, wy = tx[..., None], ty[..., None]
            flat = base + ix * g + iy
            moments = (
                (1 - wx) * (1 - wy) * slab[flat]
                + wx * (1 - wy) * slab[flat + g]
                + (1 - wx) * wy * slab[flat + 1]
                + wx * wy * slab[flat + g + 1]
            )
            m_h, v_h = moments[..., :2], moments[..., 2:].clamp_min(0.0)
            path_cost += cost(m_h, v_h)
            if h + 1 < horizon:
                e = m_h + v_h.sqrt() * draws[h]
        later[states] = path_cost.mean(-1)
        if rollouts > 1:
            spread[states] = path_cost.std(-1)
    return first + later, spread / rollouts**0.5


__all__ = ["horizon_costs"]

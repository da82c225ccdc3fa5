"""The two-layer hierarchical GP (paper Section 3.2) and the reduced action table (3.3).

Layer 1: one GP per action pair j (121, one batch), input the HGP state s (the paper's
s = [q_Ap, q̇_Ap, q_Ar, q̇_Ar] of filtered sensors, or the ``cop`` state [ē_x, q_Ap, ē_y, q_Ar]
with the low-passed CoP error, :mod:`gp.state`), target the CoP at the next decision
(x, y; for the ``cop`` state the low-passed error ē there), the two outputs independent
(Eq. 8): a batch of 121 × 2 GPs, each with its own SE-ARD hyperparameters.
Each action's GP is conditioned on at most ``n_max`` of its tuples, chosen by a seeded
random subset; the hyperparameters are fitted on the first ``n_fit`` of those (the fit costs
O(n³) per iteration, the conditioning once).

Layer 2: for every state of the grid (G levels per dimension, G⁴ states, 14 641 for G = 11;
levels evenly spaced between robust bounds, the ``grid_quantiles`` of the data) one GP over
the 121 actions, input a = (Δq_Ap, Δq_Ar), targets the layer-1 predictive means at that
state. The layer-1 predictive variance of each target enters as that point's own noise
variance (a target known only up to N(μ₁, σ₁²) is a noisy observation of it), on top of a
shared noise floor. Hyperparameters of layer 2 are shared by all states (one set per
output): fitted by maximising the summed marginal likelihood over a seeded random subset of
``layer2_fit_states`` states. Sharing is what makes the 14 641 GPs affordable and well
posed: 121 targets per state on a regular 11 × 11 action grid are too few to fit 4
hyperparameters per state reliably. The layer-2 predictive mean and variance at the 121
actions (the latent f, Eq. 7) feed the expected cost (Eq. 9, :mod:`gp.cost`), of the next
decision or, with ``horizon`` > 1, summed over that many decisions by sampled rollouts of
the same moments (:mod:`gp.horizon`).

Everything is float64 and seeded: the same data, settings and seed give the same table.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch

from gp.cost import CostSettings
from gp.exact import (
    DTYPE,
    ExactGP,
    FitSettings,
    Hyperparameters,
    fit_hyperparameters,
    se_ard_kernel,
)
from gp.horizon import horizon_costs
from gp.state import COP_TIME_CONSTANT, STATE_SPACES
from gp.table import V1_DECISION_INTERVAL, ActionTable, ReductionRule, reduce_actions
from harness.common.errors import HarnessError


@dataclass(frozen=True)
class HGPSettings:
    """Every setting of the two layers (the pipeline's profiles fill one each)."""

    n_max: int = 300  # tuples per action that condition layer 1
    n_fit: int = 100  # of those, used to fit layer-1 hyperparameters
    n_min: int = 30  # fewer tuples for some action: refuse (collect more data)
    layer1_fit: FitSettings = field(default_factory=FitSettings)
    layer1_chunk: int = 512  # grid states per block of layer-1 prediction
    grid_levels: int = 11
    grid_quantiles: tuple[float, float] = (0.01, 0.99)
    layer2_fit_states: int = 64
    # Layer-2 functions of the action are smooth (long ℓ): start long, 150 steps suffice.
    layer2_fit: FitSettings = field(
        default_factory=lambda: FitSettings(iterations=150, init_lengthscale=2.0)
    )
    layer2_chunk: int = 128  # grid states per block of layer 2 (~0.6 MB of RSS per state)
    threads: int | None = None  # torch intra-op threads (None: leave torch's setting)
    # the table's state space (gp.state.STATE_SPACES): "paper" s = [q_Ap, q̇_Ap, q_Ar, q̇_Ar],
    # "cop" s = [ē_x, q_Ap, ē_y, q_Ar] with the low-passed CoP error
    state: str = "paper"
    # decisions the expected cost is summed over (gp.horizon): the action, then no change;
    # 1 is the paper's one-step Eq. 9. Needs the cop state (its ankle angles move by the
    # action, its CoP error is predicted).
    horizon: int = 1
    rollouts: int = 64  # sampled paths per (state, action) for the decisions after the first

    def __post_init__(self) -> None:
        if not (1 <= self.n_min <= self.n_max) or self.n_fit < 1:
            raise HarnessError(
                f"HGP sizes n_min={self.n_min}, n_fit={self.n_fit}, n_max={self.n_max} need "
                "1 <= n_min <= n_max and n_fit >= 1"
            )
        lo, hi = self.grid_quantiles
        if not (0.0 <= lo < hi <= 1.0) or self.grid_levels < 2:
            raise HarnessError(
                f"grid quantiles {self.grid_quantiles!r} must satisfy 0 <= lo < hi <= 1 and "
                f"grid levels {self.grid_levels} must be >= 2"
            )
        if self.layer1_chunk < 1 or self.layer2_chunk < 1 or self.layer2_fit_states < 1:
            raise HarnessError("HGP chunk sizes and layer2_fit_states must be >= 1")
        if self.state not in STATE_SPACES:
            raise HarnessError(
                f"HGP state {self.state!r} is not known; known: {', '.join(STATE_SPACES)}"
            )
        if self.horizon < 1 or self.rollouts < 1:
            raise HarnessError(
                f"HGP horizon = {self.horizon} and rollouts = {self.rollouts} must be >= 1"
            )
        if self.horizon > 1 and self.state != "cop":
            raise HarnessError(
                f"HGP horizon = {self.horizon} needs the cop state (the paper state's model "
                "does not predict its next state); use horizon = 1 or state = 'cop'"
            )


def _as_tensor(a: np.ndarray | torch.Tensor) -> torch.Tensor:
    if torch.is_tensor(a):
        return a.to(DTYPE)
    return torch.as_tensor(np.asarray(a, dtype=np.float64))


# ---- data subsets ----------------------------------------------------------------------------
def select_per_action(
    action_index: np.ndarray, n_actions: int, settings: HGPSettings, seed: int
) -> np.ndarray:
    """Rows of the data used by each action's layer-1 GP: ``(n_actions, n)`` indices.

    n = min(n_max, smallest count over actions), so that the batch is rectangular; within an
    action a seeded random permutation picks its rows (its first ``n_fit`` fit the
    hyperparameters). Raises when some action has fewer than ``n_min`` tuples.
    """
    action_index = np.asarray(action_index)
    if action_index.ndim != 1 or (
        len(action_index) and (action_index.min() < 0 or action_index.max() >= n_actions)
    ):
        raise HarnessError(f"action indices must be a 1-D array of values in 0..{n_actions - 1}")
    counts = np.bincount(action_index, minlength=n_actions)
    if counts.min() < settings.n_min:
        worst = int(counts.argmin())
        raise HarnessError(
            f"action {worst} has {int(counts[worst])} tuples, fewer than n_min = "
            f"{settings.n_min}; collect more data (more or longer episodes)"
        )
    n = int(min(settings.n_max, counts.min()))
    rng = np.random.default_rng(seed)
    rows = np.empty((n_actions, n), dtype=np.int64)
    order = np.argsort(action_index, kind="stable")
    starts = np.concatenate([[0], np.cumsum(counts)])
    for j in range(n_actions):
        members = order[starts[j] : starts[j + 1]]
        rows[j] = members[rng.permutation(len(members))[:n]]
    return rows


# ---- layer 1 ----------------------------------------------------------------------------------
@dataclass
class Layer1:
    """The 121 × 2 layer-1 GPs (batch shape ``(n_actions, 2)``)."""

    gp: ExactGP
    hyper: Hyperparameters
    n_per_action: int

    def predict(
        self, states: np.ndarray | torch.Tensor, chunk: int = 512
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and latent variance of CoP(t+1) at ``states`` ``(M, 4)`` for every action:
        two ``(M, n_actions, 2)`` tensors."""
        xs = _as_tensor(states)
        mean, var = self.gp.predict(xs, chunk=chunk)  # (A, 2, M)
        return mean.permute(2, 0, 1).contiguous(), var.permute(2, 0, 1).contiguous()


def fit_layer1(
    states: np.ndarray,
    action_index: np.ndarray,
    cop_next: np.ndarray,
    n_actions: int,
    settings: HGPSettings,
    seed: int,
) -> Layer1:
    """Fit and condition the layer-1 GPs on tuples (s, a, CoP(t+1))."""
    s, y = _as_tensor(states), _as_tensor(cop_next)
    if s.dim() != 2 or s.shape[1] != 4 or y.shape != (s.shape[0], 2):
        raise HarnessError(
            f"layer-1 data need states (n, 4) and CoP (n, 2); got {tuple(s.shape)}, "
            f"{tuple(y.shape)}"
        )
    rows = torch.as_tensor(select_per_action(action_index, n_actions, settings, seed))
    x = s[rows]  # (A, n, 4)
    t = y[rows].permute(0, 2, 1)  # (A, 2, n)
    xb = x.unsqueeze(1).expand(-1, 2, -1, -1)  # (A, 2, n, 4), one input set per output
    n_fit = min(settings.n_fit, rows.shape[1])
    hyper = fit_hyperparameters(
        xb[..., :n_fit, :].contiguous(), t[..., :n_fit].contiguous(), settings.layer1_fit
    )
    gp = ExactGP(xb, t, hyper)
    return Layer1(gp=gp, hyper=hyper, n_per_action=int(rows.shape[1]))


# ---- the state grid ------------------------------------------------------------------------
def state_grid(states: np.ndarray, settings: HGPSettings) -> np.ndarray:
    """``(4, G)`` evenly spaced levels per dimension between the data's robust bounds."""
    s = np.asarray(states, dtype=np.float64)
    lo, hi = np.quantile(s, settings.grid_quantiles, axis=0)
    # A dimension without spread (e.g. a platform that never rolls) still needs increasing
    # levels: widen it symmetrically by a tiny amount.
    flat = hi - lo <= 1e-12
    pad = np.where(flat, 1e-6 * (1.0 + np.abs(lo)), 0.0)
    lo, hi = lo - pad, hi + pad
    return np.stack([np.linspace(a, b, settings.grid_levels) for a, b in zip(lo, hi, strict=True)])


def grid_points(levels: np.ndarray) -> np.ndarray:
    """The Cartesian product of the levels, C order (last dimension fastest): ``(G⁴, 4)``."""
    mesh = np.meshgrid(*levels, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=-1)


# ---- layer 2 ----------------------------------------------------------------------------------
def _layer2_data(mean1: torch.Tensor, var1: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Layer-1 moments ``(S, A, 2)`` as layer-2 targets and point noises ``(S, 2, A)``."""
    return mean1.permute(0, 2, 1), var1.permute(0, 2, 1)


def fit_layer2(
    mean1: torch.Tensor,
    var1: torch.Tensor,
    actions: np.ndarray,
    settings: HGPSettings,
    seed: int,
) -> Hyperparameters:
    """Shared layer-2 hyperparameters (one set per output, parameter shape ``(1, 2)``)."""
    n_states = mean1.shape[0]
    rng = np.random.default_rng(seed)
    k = min(settings.layer2_fit_states, n_states)
    pick = torch.as_tensor(np.sort(rng.choice(n_states, size=k, replace=False)))
    y, noise = _layer2_data(mean1[pick], var1[pick])
    a = _as_tensor(actions)
    x = a.expand(k, 2, *a.shape)
    return fit_hyperparameters(
        x, y.contiguous(), settings.layer2_fit, param_shape=(1, 2), point_noise=noise.contiguous()
    )


def layer2_predict(
    mean1: torch.Tensor,
    var1: torch.Tensor,
    actions: np.ndarray,
    hyper: Hyperparameters,
    chunk: int = 512,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Layer-2 predictive mean and latent variance at the actions for every state.

    ``mean1``, ``var1``: layer-1 moments ``(S, A, 2)``. Returns two ``(S, A, 2)`` tensors.
    The inputs (the actions) and hyperparameters are the same for every state, so k(a, a')
    is computed once and expanded; each block of ``chunk`` states then costs one batched
    Cholesky of ``(chunk, 2, A, A)`` (its per-state point noises differ).
    """
    a = _as_tensor(actions)
    n_states, n_act = mean1.shape[0], a.shape[0]
    h = Hyperparameters(
        hyper.lengthscale.reshape(2, -1), hyper.signal_var.reshape(2), hyper.noise_var.reshape(2)
    )
    xa = a.expand(2, n_act, a.shape[1])
    kf = se_ard_kernel(xa, xa, h.lengthscale, h.signal_var)  # (2, A, A)
    mean2 = torch.empty_like(mean1)
    var2 = torch.empty_like(var1)
    for start in range(0, n_states, chunk):
        stop = min(start + chunk, n_states)
        y, noise = _layer2_data(mean1[start:stop], var1[start:stop])
        c = stop - start
        gp = ExactGP(
            xa.expand(c, 2, n_act, a.shape[1]),
            y,
            h,
            point_noise=noise,
            train_kernel=kf.expand(c, 2, n_act, n_act),
        )
        mu, var = gp.predict_train()
        mean2[start:stop] = mu.permute(0, 2, 1)
        var2[start:stop] = var.permute(0, 2, 1)
    return mean2, var2


def _no_change(actions: np.ndarray) -> int:
    """The index of the zero action (the horizon's decisions after the first take it)."""
    zero = np.flatnonzero(np.all(np.asarray(actions) == 0.0, axis=1))
    if len(zero) != 1:
        raise HarnessError("the actions need exactly one no-change action (0, 0)")
    return int(zero[0])


# ---- the whole estimator -----------------------------------------------------------------------
@dataclass
class HGPResult:
    """What :func:`build_table` returns: the table and how it was made."""

    table: ActionTable
    layer1: Layer1
    layer2_hyper: Hyperparameters
    expected_costs: np.ndarray  # (S, A)
    timings_s: dict[str, float]
    # the next decision's predictive mean and variance per grid state and action (S, A, 2):
    # what Eq. 9 and the horizon's rollouts score
    moments: tuple[torch.Tensor, torch.Tensor]
    # standard error of the rollout estimate in expected_costs (zero for horizon 1)
    cost_standard_errors: np.ndarray


def _hyper_summary(h: Hyperparameters) -> dict[str, Any]:
    """Medians over the batch of the fitted hyperparameters (per output), for provenance."""
    ls = h.lengthscale.reshape(-1, 2, h.lengthscale.shape[-1])
    sf = h.signal_var.reshape(-1, 2)
    sn = h.noise_var.reshape(-1, 2)
    return {
        "lengthscale_median": ls.median(0).values.tolist(),
        "signal_var_median": sf.median(0).values.tolist(),
        "noise_var_median": sn.median(0).values.tolist(),
    }


def build_table(
    states: np.ndarray,
    action_index: np.ndarray,
    cop_next: np.ndarray,
    actions: np.ndarray,
    target: tuple[float, float],
    settings: HGPSettings,
    cost: CostSettings,
    rule: ReductionRule,
    seed: int,
    provenance: dict[str, Any] | None = None,
    decision_interval: float = V1_DECISION_INTERVAL,
    cop_time_constant: float = COP_TIME_CONSTANT,
    ik: int = 0,
) -> HGPResult:
    """Data -> layer 1 -> grid -> layer 2 -> Eq. 9 -> reduced action table.

    ``states`` are in the order of ``settings.state``'s space (:mod:`gp.state`);
    ``decision_interval``, ``cop_time_constant`` and ``ik`` (the IK family) are the data's,
    recorded in the table so that a controller decides as the data did."""
    previous_threads = torch.get_num_threads()
    if settings.threads is not None:
        torch.set_num_threads(settings.threads)
    try:
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        layer1 = fit_layer1(states, action_index, cop_next, len(actions), settings, seed)
        timings["layer1_fit_s"] = time.perf_counter() - t0
        levels = state_grid(states, settings)
        grid = grid_points(levels)
        t0 = time.perf_counter()
        mean1, var1 = layer1.predict(grid, chunk=settings.layer1_chunk)
        timings["layer1_predict_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        # A different stream from layer 1's subset choice, still a function of the seed.
        hyper2 = fit_layer2(mean1, var1, actions, settings, seed + 1)
        timings["layer2_fit_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        mean2, var2 = layer2_predict(mean1, var1, actions, hyper2, settings.layer2_chunk)
        timings["layer2_predict_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        z, w = torch.tensor(target, dtype=DTYPE), cost.weights()
        one_decision = cost.expected_cost

        def step_cost(mean: torch.Tensor, var: torch.Tensor) -> torch.Tensor:
            return one_decision(mean, var, z, w)

        # a one-decision cost never looks for the no-change action
        no_change = _no_change(actions) if settings.horizon > 1 else 0
        total, standard_error = horizon_costs(
            mean2, var2, levels, actions, no_change, step_cost,
            settings.horizon, settings.rollouts, seed + 2,
        )  # fmt: skip
        timings["horizon_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        costs = total.numpy().astype(np.float64)
        table, best, sizes = reduce_actions(costs, rule)
        timings["table_s"] = time.perf_counter() - t0
    finally:
        torch.set_num_threads(previous_threads)
    info = {
        **(provenance or {}),
        "hgp_settings": asdict(settings),
        "cost_settings": asdict(cost),
        "reduction_rule": asdict(rule),
        "desired_cop_m": list(map(float, target)),
        "seed": seed,
        "layer1": {"n_per_action": layer1.n_per_action, **_hyper_summary(layer1.hyper)},
        "layer2": _hyper_summary(hyper2),
        "versions": {"torch": torch.__version__, "numpy": np.__version__},
    }
    result_table = ActionTable(
        grid_levels=levels,
        actions=np.asarray(actions, dtype=np.float64),
        table=table,
        costs=best,
        sizes=sizes,
        provenance=info,
        state_names=STATE_SPACES[settings.state],
        decision_interval=decision_interval,
        cop_time_constant=cop_time_constant,
        ik=ik,
    )
    return HGPResult(
        result_table, layer1, hyper2, costs, timings, (mean2, var2), standard_error.numpy()
    )


__all__ = [
    "HGPResult",
    "HGPSettings",
    "Layer1",
    "build_table",
    "fit_layer1",
    "fit_layer2",
    "grid_points",
    "layer2_predict",
    "select_per_action",
    "state_grid",
]

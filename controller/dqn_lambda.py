"""DQN(λ): the model-free fine-tuning of the paper (Section 3.4, Algorithms 1 and 2).

Read top to bottom: the hyperparameters (:class:`DQNConfig`), the reward (Section 4.1),
λ-returns computed back to front (Algorithm 1, Eqs. 16 and 18, Peng's Q(λ)), the Q-network
on the 6-D state S, the replay memory D, the action sets (the HGP's reduced set of the
nearest grid state, or all 121 actions for "DQN(λ) alone"), and the agent that ties them
together as Algorithm 2 does:

* every decision (:mod:`controller.discrete`), ε-greedy within the action set of the
  current state (:mod:`controller.action_sets`; optionally joined with the previous action's
  neighbours, :attr:`DQNConfig.neighbourhood`);
* the transition (S_t, a_t, r_{t+1}, S_{t+1}) goes to the temporary table T;
* when S_{t+1} enters the stable region, or the episode ends, the λ-returns of T are
  computed back to front with the current network and T moves into D;
* a random minibatch from D regresses Q(S_j, a_j) on the stored λ-returns R_j (Eq. 17, 19);
* every C steps all λ-returns in D are recomputed with the current network. There is no
  target network: this refresh is what keeps the targets stable (Daley & Amato 2019).

The agent decides on X = [S, ē, a_prev] (:mod:`controller.dqn_observation`): S as the paper
has it, the low-passed CoP error ē that a ``cop``-state HGP table is indexed by, and the
previous action; the network reads the parts :attr:`DQNConfig.inputs` names (the paper: S
alone).
:mod:`controller.dqn_train` runs the episodes in the harness's own closed loop (the
Gymnasium environment :class:`harness.trials.envs.PlatformBalanceEnv`: the plant, sensors and
master that every other controller meets) and writes curves and checkpoints.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from controller.action_sets import ActionSets
from controller.dqn_observation import (
    INPUTS,
    OBSERVATION,
    OBSERVATION_SCALE,
    as_observation,
    input_columns,
)
from harness.common.errors import HarnessError
from harness.robot.actions import ACTIONS
from harness.trials.reward import PSI, REWARD_FALL, REWARD_STABLE, rewards
from harness.trials.reward import in_stable_region as stable_region

if TYPE_CHECKING:
    from gp.table import ActionTable

N_ACTIONS = len(ACTIONS)


# ---- hyperparameters ------------------------------------------------------------------------
@dataclass(frozen=True)
class DQNConfig:
    """Every hyperparameter of DQN(λ) (the paper leaves most unstated; see decisions.md)."""

    lam: float = 0.6  # λ of the λ-return (paper: 0.6 best)
    gamma: float = 0.99  # discount; a horizon of about 1 s of control steps
    use_hgp: bool = True  # False: all 121 actions everywhere ("DQN(λ) alone")
    hidden: tuple[int, ...] = (64, 64)
    learning_rate: float = 1e-3
    batch_size: int = 64
    memory_size: int = 100_000  # capacity N of D
    refresh_every: int = 2_000  # C: steps between refreshes of all λ-returns in D
    learning_starts: int = 256  # transitions in D before the first gradient step
    train_every: int = 1  # control steps per gradient step
    # Exploration stays small: a random action changes the ankle offset by up to 0.1 rad in
    # one 10 ms step, and a few in a row topple the robot.
    epsilon_start: float = 0.1
    epsilon_end: float = 0.01
    epsilon_decay_steps: int = 100_000
    q_scale: float = 100.0  # Q = q_scale · network output: returns here reach ~10/(1 - γ)
    fall_reward: float = REWARD_FALL
    stable_reward: float = REWARD_STABLE
    psi: float = PSI  # Ψ = psi · I of the shaped reward
    # Unit (m) of the CoP error in the reward's Gaussian term. The paper's metres leave the
    # term above 0.97 at every error the robot shows; 0.01 (cm) makes it vary over 5-20 mm.
    cop_unit: float = 1.0
    # Which parts of X (OBSERVATION) the Q-network reads: "state" (S, the paper's input),
    # "cop_lowpass" (ē), "previous_action" (a_prev).
    inputs: tuple[str, ...] = ("state",)
    # Which actions a decision may choose besides the table's (or all): "" nothing more;
    # "previous": only the previous action and its neighbours (±1 level per axis), joined
    # with the table's set where there is one (docs/decisions.md, "Sets around the previous
    # action").
    neighbourhood: str = ""

    def __post_init__(self) -> None:
        checks = {
            "lambda": (self.lam, 0.0 <= self.lam <= 1.0, "within [0, 1]"),
            "gamma": (self.gamma, 0.0 < self.gamma <= 1.0, "within (0, 1]"),
            "learning_rate": (self.learning_rate, self.learning_rate > 0, "> 0"),
            "batch_size": (self.batch_size, self.batch_size >= 1, ">= 1"),
            "memory_size": (self.memory_size, self.memory_size >= self.batch_size, ">= batch_size"),
            "refresh_every": (self.refresh_every, self.refresh_every >= 1, ">= 1"),
            "train_every": (self.train_every, self.train_every >= 1, ">= 1"),
            "epsilon_start": (self.epsilon_start, 0 <= self.epsilon_start <= 1, "in [0, 1]"),
            "epsilon_end": (self.epsilon_end, 0 <= self.epsilon_end <= 1, "in [0, 1]"),
            "psi": (self.psi, self.psi > 0, "> 0"),
            "cop_unit": (self.cop_unit, self.cop_unit > 0, "> 0"),
        }
        for name, (value, ok, allowed) in checks.items():
            if not (ok and math.isfinite(float(value))):
                raise HarnessError(f"{name} = {value!r} must be {allowed}")
        if not self.hidden or min(self.hidden) < 1:
            raise HarnessError(f"hidden = {self.hidden!r} needs at least one layer of >= 1 units")
        if self.neighbourhood not in ("", "previous"):
            raise HarnessError(f"neighbourhood = {self.neighbourhood!r} must be '' or 'previous'")
        unknown = [name for name in self.inputs if name not in INPUTS]
        if not self.inputs or unknown or len(set(self.inputs)) != len(self.inputs):
            raise HarnessError(
                f"inputs = {self.inputs!r} must name each of {', '.join(INPUTS)} at most once"
            )

    def epsilon(self, step: int) -> float:
        """ε of the ε-greedy choice at training step ``step`` (linear decay)."""
        frac = min(1.0, step / max(1, self.epsilon_decay_steps))
        return self.epsilon_start + frac * (self.epsilon_end - self.epsilon_start)


# ---- reward (paper, Section 4.1; harness/trials/reward.py) ------------------------------
def in_stable_region(state: np.ndarray, cop_desired: tuple[float, float]) -> bool:
    """Whether the CoP of S (or of X) is inside the stable region S_s around the desired
    CoP."""
    return bool(stable_region(state[0] - cop_desired[0], state[1] - cop_desired[1]))


def reward(state: np.ndarray, cop_desired: tuple[float, float], config: DQNConfig) -> float:
    """r of arriving in S, not fallen: +10 in the stable region, else the Gaussian term."""
    r = rewards(
        state[0] - cop_desired[0], state[1] - cop_desired[1], state[3], state[5], False,
        psi=config.psi, stable=config.stable_reward, fall=config.fall_reward,
        cop_unit=config.cop_unit,
    )  # fmt: skip
    return float(r)


# ---- λ-returns, back to front (Algorithm 1) ---------------------------------------------------
def lambda_returns(
    rewards: np.ndarray,
    next_max_q: np.ndarray,
    terminal: np.ndarray,
    block_end: np.ndarray,
    gamma: float,
    lam: float,
) -> np.ndarray:
    """Peng's Q(λ) returns of consecutive transitions, computed from the last to the first.

    ``R_t = r_t`` if S_{t+1} is terminal; ``R_t = r_t + γ max_a Q(S_{t+1}, a)`` for the last
    transition of a block (nothing after it to look at); otherwise (Eq. 16/18)
    ``R_t = r_t + γ [λ R_{t+1} + (1 − λ) max_a Q(S_{t+1}, a)]``. The array may hold many
    blocks one after the other, as the replay memory does; each ends at a ``block_end``.
    """
    n = len(rewards)
    out = np.empty(n, dtype=np.float64)
    r = rewards.tolist()
    q = next_max_q.tolist()
    term = terminal.tolist()
    end = block_end.tolist()
    following = 0.0
    for t in range(n - 1, -1, -1):
        if term[t]:
            following = r[t]
        elif end[t] or t == n - 1:
            following = r[t] + gamma * q[t]
        else:
            following = r[t] + gamma * (lam * following + (1.0 - lam) * q[t])
        out[t] = following
    return out


# ---- the Q-network ----------------------------------------------------------------------------
class QNetwork(nn.Module):
    """Q(X, ·) for the 121 actions from the observation X (the CoP relative to the desired
    one); it reads the columns of X that ``inputs`` name (:func:`input_columns`)."""

    center: torch.Tensor  # buffers (``register_buffer``): the input's centre and scale
    scale: torch.Tensor
    columns: torch.Tensor

    def __init__(
        self,
        hidden: tuple[int, ...],
        cop_desired: tuple[float, float],
        q_scale: float,
        inputs: tuple[str, ...] = ("state",),
    ):
        super().__init__()
        columns = input_columns(inputs)
        layers: list[nn.Module] = []
        width = len(columns)
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, N_ACTIONS))
        self.body = nn.Sequential(*layers)
        center = np.zeros(len(OBSERVATION))
        center[:2] = cop_desired
        # Buffers, not parameters: saved with the weights but not in the state dict's
        # learnable part; the column choice is not saved (it follows from the config).
        self.register_buffer("center", torch.tensor(center[columns], dtype=torch.float32))
        self.register_buffer("scale", torch.tensor(OBSERVATION_SCALE[columns], dtype=torch.float32))
        self.register_buffer("columns", torch.from_numpy(columns), persistent=False)
        self.q_scale = float(q_scale)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        x = observations.index_select(-1, self.columns)
        return self.q_scale * self.body((x - self.center) / self.scale)


def greedy_action(q: QNetwork, sets: ActionSets, state: np.ndarray, set_index: int) -> int:
    """argmax of Q(S, a) over the actions of set ``set_index`` (ties: the first listed)."""
    members = torch.from_numpy(sets.members_of(set_index))
    with torch.inference_mode():
        values = q(torch.from_numpy(np.asarray(state, dtype=np.float32))[None])[0]
        return int(members[int(torch.argmax(values[members]))])


def masked_max(q: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """max over the allowed actions of each row."""
    return q.masked_fill(~masks, -torch.inf).max(dim=1).values


# ---- the replay memory D ------------------------------------------------------------------------
class ReplayMemory:
    """A ring buffer of transitions with their λ-returns. Blocks (the contents of T) are stored
    whole and in order, so that Algorithm 1 can run over the memory from its newest entry
    back to its oldest; the newest entry always ends a block, so the ring's seam never
    links two unrelated transitions."""

    FIELDS = ("state", "action", "reward", "next_state", "next_set", "terminal", "block_end")

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.state = np.zeros((capacity, len(OBSERVATION)), dtype=np.float32)
        self.next_state = np.zeros((capacity, len(OBSERVATION)), dtype=np.float32)
        self.action = np.zeros(capacity, dtype=np.int64)
        self.reward = np.zeros(capacity, dtype=np.float64)
        self.next_set = np.zeros(capacity, dtype=np.int64)
        self.terminal = np.zeros(capacity, dtype=bool)
        self.block_end = np.zeros(capacity, dtype=bool)
        self.returns = np.zeros(capacity, dtype=np.float64)
        self.position = 0  # next slot to write
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add_block(self, block: Mapping[str, np.ndarray], returns: np.ndarray) -> None:
        n = len(returns)
        slots = (self.position + np.arange(n)) % self.capacity
        for name in self.FIELDS:
            getattr(self, name)[slots] = block[name]
        self.returns[slots] = returns
        self.position = int((self.position + n) % self.capacity)
        self.size = min(self.capacity, self.size + n)

    def chronological(self) -> np.ndarray:
        """Slot indices from the oldest stored transition to the newest."""
        if self.size < self.capacity:
            return np.arange(self.size)
        return (self.position + np.arange(self.capacity)) % self.capacity

    def state_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {n: torch.from_numpy(getattr(self, n).copy()) for n in self.FIELDS}
        out["returns"] = torch.from_numpy(self.returns.copy())
        out["position"], out["size"] = self.position, self.size
        return out

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        for name in (*self.FIELDS, "returns"):
            getattr(self, name)[:] = data[name].numpy()
        self.position, self.size = int(data["position"]), int(data["size"])


# ---- the agent (Algorithm 2) ---------------------------------------------------------------------
class DQNLambda:
    """Acting, the temporary table T, the memory D, learning and the periodic refresh."""

    def __init__(
        self,
        config: DQNConfig,
        cop_desired: tuple[float, float],
        table: ActionTable | None = None,
        seed: int = 0,
    ) -> None:
        if config.use_hgp and table is None:
            raise HarnessError("DQN(λ) with the HGP needs a reduced action table")
        self.config = config
        self.cop_desired = (float(cop_desired[0]), float(cop_desired[1]))
        self.sets = ActionSets(table if config.use_hgp else None, config.neighbourhood)
        torch.manual_seed(seed)
        self.q = QNetwork(config.hidden, self.cop_desired, config.q_scale, config.inputs)
        self.optimizer = torch.optim.Adam(self.q.parameters(), lr=config.learning_rate)
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0xD0]))
        self.memory = ReplayMemory(config.memory_size)
        self.steps = 0  # control steps taken while training
        self.updates = 0
        self.refreshes = 0
        self.last_loss = math.nan
        self.reward_total = 0.0  # sum of all rewards so far (episode returns are differences)
        self._pending: tuple[np.ndarray, int] | None = None  # (S_t, a_t) awaiting S_{t+1}
        self._table_t: list[tuple[np.ndarray, int, float, np.ndarray, int, bool]] = []

    # -- acting --
    def greedy(self, state: np.ndarray, set_index: int | None = None) -> int:
        """argmax over the state's action set of Q(X, a) (X, or S alone: :func:`as_observation`)."""
        state = as_observation(state)
        i = self.sets.index(state) if set_index is None else set_index
        return greedy_action(self.q, self.sets, state, i)

    def act(self, state: np.ndarray) -> int:
        """ε-greedy within the action set of X (Algorithm 2, line 11), then one learning step.
        ``state`` is X, or S alone (:func:`as_observation`)."""
        state = as_observation(state)
        set_index = self.sets.index(state)
        if self._pending is not None:
            self._record(state, set_index, reward(state, self.cop_desired, self.config), False)
            if in_stable_region(state, self.cop_desired):
                self._flush()
        members = self.sets.members_of(set_index)
        if self.rng.random() < self.config.epsilon(self.steps):
            action = int(members[self.rng.integers(len(members))])
        else:
            action = self.greedy(state, set_index)
        self._pending = (np.asarray(state, dtype=np.float32), action)
        self.steps += 1
        self._learn()
        return action

    def end_episode(self, fallen: bool, last_state: np.ndarray | None = None) -> None:
        """Close the episode: a fall is terminal (r = −10); a time limit bootstraps."""
        if self._pending is not None:
            if fallen:
                s = self._pending[0] if last_state is None else as_observation(last_state)
                self._record(s, 0, self.config.fall_reward, True)
            self._pending = None
        self._flush()

    # -- T and D --
    def _record(self, next_state: np.ndarray, next_set: int, r: float, terminal: bool) -> None:
        assert self._pending is not None
        s, a = self._pending
        self._table_t.append((s, a, r, np.asarray(next_state, np.float32), next_set, terminal))
        self.reward_total += r
        self._pending = None

    def _flush(self) -> None:
        """λ-returns of T with the current network (Algorithm 1), then T → D."""
        if not self._table_t:
            return
        s, a, r, s1, k, term = zip(*self._table_t, strict=True)
        block = {
            "state": np.stack(s),
            "action": np.array(a),
            "reward": np.array(r, dtype=np.float64),
            "next_state": np.stack(s1),
            "next_set": np.array(k),
            "terminal": np.array(term),
            "block_end": np.zeros(len(r), dtype=bool),
        }
        block["block_end"][-1] = True
        returns = self._returns(block)
        self.memory.add_block(block, returns)
        self._table_t = []

    def _next_max_q(self, next_state: np.ndarray, next_set: np.ndarray) -> np.ndarray:
        out = np.empty(len(next_state))
        with torch.inference_mode():
            for lo in range(0, len(next_state), 8192):  # bounded memory on a full D
                q = self.q(torch.from_numpy(next_state[lo : lo + 8192]))
                masks = self.sets.mask(torch.from_numpy(next_set[lo : lo + 8192]))
                out[lo : lo + 8192] = masked_max(q, masks).double().numpy()
        return out

    def _returns(self, block: Mapping[str, np.ndarray]) -> np.ndarray:
        q = self._next_max_q(block["next_state"], block["next_set"])
        c = self.config
        return lambda_returns(
            block["reward"], q, block["terminal"], block["block_end"], c.gamma, c.lam
        )

    def refresh(self) -> None:
        """Recompute every λ-return in D with the current network (Algorithm 2, line 19)."""
        order = self.memory.chronological()
        block = {name: getattr(self.memory, name)[order] for name in ReplayMemory.FIELDS}
        # The oldest stored block may have lost its head to the ring: what is left still
        # links forward correctly, and every block's last entry is marked.
        self.memory.returns[order] = self._returns(block)
        self.refreshes += 1

    # -- learning --
    def _learn(self) -> None:
        c = self.config
        if self.steps % c.refresh_every == 0 and len(self.memory):
            self.refresh()
        if len(self.memory) < max(c.learning_starts, c.batch_size) or self.steps % c.train_every:
            return
        # Filled slots are 0 .. size-1 (a full ring: all of them), so uniform over D.
        slots = self.rng.integers(len(self.memory), size=c.batch_size)
        states = torch.from_numpy(self.memory.state[slots])
        actions = torch.from_numpy(self.memory.action[slots])
        targets = torch.from_numpy(self.memory.returns[slots]).float()
        q = self.q(states).gather(1, actions[:, None])[:, 0]
        # Eq. 17 / 19, squared error; scaled by q_scale² so that the step size does not
        # depend on the units of the return.
        loss = torch.mean(((targets - q) / c.q_scale) ** 2)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.updates += 1
        self.last_loss = float(loss.detach())

    # -- checkpoints --
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue training exactly (torch.load(weights_only=True))."""
        return {
            "q": self.q.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "memory": self.memory.state_dict(),
            "rng": _rng_state(self.rng),
            "torch_rng": torch.get_rng_state(),
            "counters": torch.tensor([self.steps, self.updates, self.refreshes]),
            "reward_total": torch.tensor(self.reward_total, dtype=torch.float64),
            "last_loss": torch.tensor(self.last_loss, dtype=torch.float64),
        }

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        self.q.load_state_dict(data["q"])
        self.optimizer.load_state_dict(data["optimizer"])
        self.memory.load_state_dict(data["memory"])
        _set_rng_state(self.rng, data["rng"])
        torch.set_rng_state(data["torch_rng"])
        self.steps, self.updates, self.refreshes = (int(v) for v in data["counters"])
        self.reward_total = float(data["reward_total"])
        self.last_loss = float(data["last_loss"])


def _rng_state(rng: np.random.Generator) -> dict[str, Any]:
    # PCG64's state holds 128-bit integers: stored as decimal strings, which the safe
    # (weights_only) unpickler accepts, unlike arbitrary objects.
    state = rng.bit_generator.state
    return {
        "state": str(state["state"]["state"]),
        "inc": str(state["state"]["inc"]),
        "has_uint32": int(state["has_uint32"]),
        "uinteger": int(state["uinteger"]),
    }


def _set_rng_state(rng: np.random.Generator, data: Mapping[str, Any]) -> None:
    rng.bit_generator.state = {
        "bit_generator": "PCG64",
        "state": {"state": int(data["state"]), "inc": int(data["inc"])},
        "has_uint32": int(data["has_uint32"]),
        "uinteger": int(data["uinteger"]),
    }


__all__ = [
    "N_ACTIONS",
    "ActionSets",
    "DQNConfig",
    "DQNLambda",
    "QNetwork",
    "ReplayMemory",
    "in_stable_region",
    "lambda_returns",
    "reward",
]

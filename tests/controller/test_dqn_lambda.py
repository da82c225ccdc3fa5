"""DQN(λ) against reference computations: λ-returns by the forward view (Eq. 15), the refresh
with the current network, the temporary table T, the reward, checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from controller.dqn_lambda import (
    N_ACTIONS,
    ActionSets,
    DQNConfig,
    DQNLambda,
    ReplayMemory,
    lambda_returns,
    masked_max,
    reward,
)
from controller.dqn_observation import OBSERVATION, observation
from controller.ik import ACTIONS
from gp.table import ActionTable, ReductionRule, reduce_actions
from harness.common.errors import HarnessError

COP_D = (0.012, -0.003)


def forward_view(r: np.ndarray, q: np.ndarray, terminal_end: bool, gamma: float, lam: float):
    """Eq. 15 literally: the λ-weighted average of all n-step returns of one block.

    G_t^(n) = Σ_{k<n} γ^k r_{t+k} + γ^n max_a Q(S_{t+n}, a) (no bootstrap where the block ends
    in a terminal state); R_t = (1−λ) Σ_{n<N} λ^{n−1} G_t^(n) + λ^{N−1} G_t^(N), N = T − t.
    """
    T = len(r)
    out = np.empty(T)
    for t in range(T):
        N = T - t
        g = []
        for n in range(1, N + 1):
            ret = sum(gamma**k * r[t + k] for k in range(n))
            last = t + n - 1
            if not (terminal_end and last == T - 1):
                ret += gamma**n * q[last]
            g.append(ret)
        out[t] = (1 - lam) * sum(lam ** (n - 1) * g[n - 1] for n in range(1, N)) + lam ** (
            N - 1
        ) * g[N - 1]
    return out


def _blocks(rng: np.random.Generator, count: int):
    rs, qs, terms, ends = [], [], [], []
    for _ in range(count):
        n = int(rng.integers(1, 30))
        term = bool(rng.random() < 0.5)
        rs.append(rng.normal(size=n) * 3)
        qs.append(rng.normal(size=n) * 20)
        t = np.zeros(n, bool)
        t[-1] = term
        e = np.zeros(n, bool)
        e[-1] = True
        terms.append(t)
        ends.append(e)
    return rs, qs, terms, ends


@pytest.mark.parametrize("lam", [0.0, 0.3, 0.6, 0.8, 1.0])
def test_lambda_returns_equal_the_forward_view(lam: float):
    rng = np.random.default_rng(7)
    gamma = 0.97
    rs, qs, terms, ends = _blocks(rng, 25)
    got = lambda_returns(
        np.concatenate(rs), np.concatenate(qs), np.concatenate(terms), np.concatenate(ends),
        gamma, lam,
    )  # fmt: skip
    want = np.concatenate(
        [forward_view(r, q, bool(t[-1]), gamma, lam) for r, q, t in zip(rs, qs, terms, strict=True)]
    )
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_lambda_zero_is_one_step_and_lambda_one_is_monte_carlo():
    rng = np.random.default_rng(3)
    r = rng.normal(size=12)
    q = rng.normal(size=12) * 5
    term = np.zeros(12, bool)
    term[-1] = True
    end = term.copy()
    g = 0.9
    one_step = r + g * q
    one_step[-1] = r[-1]
    np.testing.assert_allclose(lambda_returns(r, q, term, end, g, 0.0), one_step, atol=1e-12)
    mc = np.array([sum(g**k * r[t + k] for k in range(12 - t)) for t in range(12)])
    np.testing.assert_allclose(lambda_returns(r, q, term, end, g, 1.0), mc, atol=1e-12)


def test_reward_is_the_papers():
    cfg = DQNConfig()
    inside = np.array([COP_D[0] + 0.004, COP_D[1] - 0.009, 0.3, 5.0, -0.2, 5.0])
    assert reward(inside, COP_D, cfg) == 10.0  # inside S_s, whatever the rates
    s = np.array([COP_D[0] + 0.006, COP_D[1], 0.3, 0.4, -0.2, -0.3])
    d2 = 0.006**2 + 0.4**2 + 0.3**2  # the angles are not part of S - S_d
    assert reward(s, COP_D, cfg) == pytest.approx(np.exp(-0.5 * d2 / 0.5), rel=1e-12)


def _table(levels: int = 2, k: int = 3) -> ActionTable:
    m = levels**4
    rng = np.random.default_rng(0)
    costs = rng.random((m, N_ACTIONS))
    table, best, sizes = reduce_actions(costs, ReductionRule(k_max=k, k_min=k, margin=0.0))
    grid = np.stack([np.linspace(-1.0, 1.0, levels)] * 4)
    return ActionTable(grid, ACTIONS.copy(), table, best, sizes, {})


def _agent(**kw) -> DQNLambda:
    cfg = DQNConfig(**{"learning_starts": 10**9, **kw})  # no learning unless asked
    use_hgp = cfg.use_hgp
    return DQNLambda(cfg, COP_D, _table() if use_hgp else None, seed=1)


def test_temporary_table_moves_to_memory_on_entering_the_stable_region_and_at_a_fall():
    agent = _agent(epsilon_start=1.0, epsilon_end=1.0)
    outside = np.array([COP_D[0] + 0.02, COP_D[1], 0.1, 0.0, 0.0, 0.0])
    inside = np.array([*COP_D, 0.1, 0.0, 0.0, 0.0])
    for _ in range(3):
        agent.act(outside)
    assert len(agent.memory) == 0 and len(agent._table_t) == 2  # S_t awaiting S_{t+1} too
    agent.act(inside)  # S_{t+1} in S_s: Algorithm 1 over T, T -> D
    assert len(agent.memory) == 3 and agent._table_t == []
    assert agent.memory.block_end[:3].tolist() == [False, False, True]
    np.testing.assert_allclose(agent.memory.reward[:2], reward(outside, COP_D, agent.config))
    assert agent.memory.reward[2] == 10.0
    agent.act(outside)
    agent.end_episode(fallen=True)
    assert len(agent.memory) == 5
    assert agent.memory.reward[4] == -10.0 and agent.memory.terminal[4]
    assert agent.memory.returns[4] == -10.0  # R = r at a terminal state
    # Every stored action is in the reduced set of its state's nearest grid state.
    for j in range(5):
        i = agent.sets.index(agent.memory.state[j])
        assert agent.memory.action[j] in agent.sets.members[i]


def test_refresh_recomputes_every_return_with_the_current_network():
    agent = _agent(memory_size=50, batch_size=16, lam=0.7, gamma=0.95)
    rng = np.random.default_rng(5)
    center = np.array([*COP_D, 0, 0, 0, 0])
    states = rng.normal(scale=[0.02, 0.02, 0.3, 1.0, 0.3, 1.0], size=(80, 6)) + center
    for k, s in enumerate(states):
        agent.act(s)
        if k % 13 == 12:
            agent.end_episode(fallen=bool(k % 2))
    agent.end_episode(fallen=False)
    assert len(agent.memory) == 50  # the ring has wrapped
    with torch.no_grad():
        for p in agent.q.parameters():
            p.add_(torch.randn_like(p))
    stale = agent.memory.returns.copy()
    agent.refresh()
    # Reference: the same recursion, with max_a Q(S', a) over each next state's set computed
    # here from the network directly, over the memory in chronological order.
    mem = agent.memory
    order = mem.chronological()
    with torch.no_grad():
        q = agent.q(torch.from_numpy(mem.next_state[order]))
        allowed = agent.sets.masks[torch.from_numpy(mem.next_set[order])]
        qmax = torch.where(allowed, q, torch.full_like(q, -1e30)).max(1).values.double().numpy()
    want = np.empty(len(order))
    following = 0.0
    for t in range(len(order) - 1, -1, -1):
        j = order[t]
        if mem.terminal[j]:
            following = mem.reward[j]
        elif mem.block_end[j]:
            following = mem.reward[j] + 0.95 * qmax[t]
        else:
            following = mem.reward[j] + 0.95 * (0.7 * following + 0.3 * qmax[t])
        want[t] = following
    np.testing.assert_allclose(mem.returns[order], want, rtol=1e-6, atol=1e-6)
    assert not np.allclose(stale[order], want)  # it did change


def test_greedy_is_argmax_within_the_reduced_set():
    agent = _agent()
    rng = np.random.default_rng(2)
    for _ in range(20):
        s = rng.normal(size=6)
        i = agent.sets.index(s)
        with torch.no_grad():
            q = agent.q(torch.tensor(observation(s), dtype=torch.float32)[None])[0]
        members = agent.sets.members[i]
        assert agent.greedy(s) == members[int(torch.argmax(q[members]))]
    free = _agent(use_hgp=False)
    assert len(free.sets.members[0]) == N_ACTIONS


def test_masked_max_ignores_actions_outside_the_set():
    q = torch.tensor([[1.0, 5.0, 3.0], [9.0, 0.0, -1.0]])
    masks = torch.tensor([[True, False, True], [False, True, True]])
    assert masked_max(q, masks).tolist() == [3.0, 0.0]


def test_learning_reduces_the_regression_error_on_fixed_returns():
    agent = _agent(learning_starts=32, batch_size=32, refresh_every=10**9, learning_rate=3e-3)
    rng = np.random.default_rng(9)
    n = 400
    block = {
        "state": rng.normal(size=(n, len(OBSERVATION))).astype(np.float32),
        "action": rng.integers(N_ACTIONS, size=n),
        "reward": np.zeros(n),
        "next_state": np.zeros((n, len(OBSERVATION)), np.float32),
        "next_set": np.zeros(n, np.int64),
        "terminal": np.ones(n, bool),
        "block_end": np.ones(n, bool),
    }
    returns = 50.0 * block["state"][:, 2]  # a learnable target
    agent.memory.add_block(block, returns)

    def error() -> float:
        with torch.no_grad():
            q = agent.q(torch.from_numpy(block["state"]))
            q = q.gather(1, torch.from_numpy(block["action"])[:, None])[:, 0].numpy()
        return float(np.sqrt(np.mean((q - returns) ** 2)))

    before = error()
    for _ in range(1500):
        agent.steps += 1
        agent._learn()
    assert error() < 0.3 * before


def test_checkpoint_round_trip_continues_identically(tmp_path):
    a = _agent(learning_starts=16, batch_size=16, refresh_every=7)
    rng = np.random.default_rng(4)
    states = rng.normal(scale=0.05, size=(60, 6))
    for s in states[:30]:
        a.act(s)
    torch.save(a.state_dict(), tmp_path / "c.pt")
    b = _agent(learning_starts=16, batch_size=16, refresh_every=7)
    b.load_state_dict(torch.load(tmp_path / "c.pt", weights_only=True))
    b._pending, b._table_t = a._pending, list(a._table_t)  # mid-episode state (not saved)
    got_a = [a.act(s) for s in states[30:]]
    got_b = [b.act(s) for s in states[30:]]
    assert got_a == got_b
    for pa, pb in zip(a.q.parameters(), b.q.parameters(), strict=True):
        torch.testing.assert_close(pa, pb, rtol=0, atol=0)


@pytest.mark.parametrize(
    ("field", "value"),
    [("lam", -0.1), ("lam", 1.5), ("gamma", 0.0), ("batch_size", 0), ("psi", 0.0)],
)
def test_bad_hyperparameters_are_refused(field: str, value: float):
    with pytest.raises(HarnessError, match="must be"):
        DQNConfig(**{field: value})


def test_action_sets_match_the_table():
    t = _table()
    sets = ActionSets(t)
    for i in range(t.n_states):
        assert sets.masks[i].nonzero()[:, 0].tolist() == sorted(t.reduced_set(i).tolist())


def test_replay_memory_keeps_blocks_in_order_across_the_seam():
    mem = ReplayMemory(10)
    for start in (0, 4, 8):
        n = 4
        block = {
            "state": np.full((n, len(OBSERVATION)), start, np.float32),
            "action": np.arange(start, start + n),
            "reward": np.zeros(n),
            "next_state": np.zeros((n, len(OBSERVATION)), np.float32),
            "next_set": np.zeros(n, np.int64),
            "terminal": np.zeros(n, bool),
            "block_end": np.arange(n) == n - 1,
        }
        mem.add_block(block, np.zeros(n))
    assert mem.action[mem.chronological()].tolist() == [2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
    assert mem.block_end[mem.chronological()][-1]

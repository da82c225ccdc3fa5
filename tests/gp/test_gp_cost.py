"""Expected saturating cost (Eq. 9) against Monte-Carlo estimates under the Gaussian."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gp.cost import CostSettings, expected_saturating_cost, saturating_cost
from harness.common.errors import HarnessError

W_DIAG = CostSettings().weights()  # 1/0.005², 1/0.010² (1/m²)
Z = torch.tensor([0.002, -0.001], dtype=torch.float64)
N_SAMPLES = 400_000


def _mc(mean: torch.Tensor, cov: torch.Tensor, weights: torch.Tensor, seed: int):
    g = torch.Generator().manual_seed(seed)
    chol = torch.linalg.cholesky(cov)
    x = mean + torch.randn(N_SAMPLES, 2, generator=g, dtype=torch.float64) @ chol.T
    c = saturating_cost(x, Z, weights)
    return float(c.mean()), float(c.std() / N_SAMPLES**0.5)


CASES = [
    # (mean, covariance): near the target with CoP-sized spread, off-target, anisotropic,
    # correlated, and a nearly deterministic one.
    ((0.004, -0.003), ((1e-5, 0.0), (0.0, 4e-5))),
    ((0.009, 0.012), ((2e-5, 0.0), (0.0, 1e-5))),
    ((-0.001, 0.002), ((4e-6, 3e-6), (3e-6, 9e-6))),
    ((0.0025, -0.0005), ((1e-10, 0.0), (0.0, 1e-10))),
]


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("full_w", [False, True])
def test_eq9_matches_monte_carlo(case: int, full_w: bool):
    """Tolerance: 5 Monte-Carlo standard errors (400 000 seeded samples), i.e. a false
    failure has probability < 1e-6 if Eq. 9 is exact."""
    mean_t, cov_t = CASES[case]
    mean = torch.tensor(mean_t, dtype=torch.float64)
    cov = torch.tensor(cov_t, dtype=torch.float64)
    weights = W_DIAG.clone()
    if full_w:  # a non-diagonal W exercises the general branch
        weights = torch.tensor([[4e4, 1e4], [1e4, 1e4]], dtype=torch.float64)
    diagonal = cov[0, 1] == 0 and not full_w
    var = torch.diagonal(cov) if diagonal else cov
    analytic = float(expected_saturating_cost(mean, var, Z, weights))
    mc, se = _mc(mean, cov, weights, seed=case)
    assert abs(analytic - mc) <= 5 * se + 1e-12, (analytic, mc, se)
    assert 0.0 <= analytic <= 1.0


def test_diagonal_fast_path_equals_general_formula():
    g = torch.Generator().manual_seed(3)
    mean = 0.01 * torch.randn(50, 121, 2, generator=g, dtype=torch.float64)
    var = 1e-5 * torch.rand(50, 121, 2, generator=g, dtype=torch.float64)
    fast = expected_saturating_cost(mean, var, Z, W_DIAG)
    general = expected_saturating_cost(mean, torch.diag_embed(var), Z, torch.diag(W_DIAG))
    torch.testing.assert_close(fast, general, rtol=1e-12, atol=1e-14)


def test_zero_variance_is_the_immediate_cost_and_variance_adds_cost_at_the_target():
    mean = torch.tensor([[0.003, 0.004]], dtype=torch.float64)
    zero = torch.zeros_like(mean)
    torch.testing.assert_close(
        expected_saturating_cost(mean, zero, Z, W_DIAG), saturating_cost(mean, Z, W_DIAG)
    )
    at_target = Z.unsqueeze(0)
    assert float(expected_saturating_cost(at_target, zero, Z, W_DIAG)) == 0.0
    assert float(expected_saturating_cost(at_target, zero + 1e-5, Z, W_DIAG)) > 0.0


def test_edge_of_the_stable_region_costs_the_same_on_both_axes():
    """Λ = diag(h_x², h_y²): reaching the region's edge along either axis costs 1 - e^(-½)."""
    edge_x = Z + torch.tensor([0.005, 0.0], dtype=torch.float64)
    edge_y = Z + torch.tensor([0.0, 0.010], dtype=torch.float64)
    expected = 1.0 - torch.exp(torch.tensor(-0.5, dtype=torch.float64))
    torch.testing.assert_close(saturating_cost(edge_x, Z, W_DIAG), expected)
    torch.testing.assert_close(saturating_cost(edge_y, Z, W_DIAG), expected)


def test_bad_cost_settings_are_refused():
    with pytest.raises(HarnessError):
        CostSettings(half_widths=(0.0, 0.01))
    with pytest.raises(HarnessError):
        CostSettings(sigma_e=-1.0)


def test_the_cautious_cost_never_falls_as_a_variance_grows():
    """Eq. 9 falls with the variance where the mean is far from the target (d²w > 1 on an
    axis); the cautious cost is Eq. 9 where the variance raises it, never below the cost at
    the mean, and non-decreasing in each axis's variance."""
    from gp.cost import cautious_saturating_cost

    w = CostSettings().weights()
    far = torch.tensor([[0.02, 0.0]], dtype=torch.float64)  # 4 half-widths out in x
    variances = torch.linspace(0.0, 4e-4, 81, dtype=torch.float64)
    var = torch.stack([variances, torch.full_like(variances, 1e-6)], dim=-1)
    eq9 = expected_saturating_cost(far.expand_as(var), var, Z.new_zeros(2), w)
    assert eq9[40] < eq9[0] - 0.01  # the flaw: a wider prediction costs less
    cautious = cautious_saturating_cost(far.expand_as(var), var, Z.new_zeros(2), w)
    at_mean = saturating_cost(far, Z.new_zeros(2), w)
    assert torch.all(cautious >= at_mean - 1e-15)
    assert torch.all(torch.diff(cautious) >= -1e-15)
    # near the target the variance raises Eq. 9: the cautious cost is Eq. 9 unchanged
    rng = torch.Generator().manual_seed(0)
    near = (
        0.5
        * torch.tensor([0.005, 0.010], dtype=torch.float64)
        * torch.randn(50, 2, generator=rng, dtype=torch.float64).clamp(-1.9, 1.9)
    )
    spread = 1e-5 * torch.rand(50, 2, generator=rng, dtype=torch.float64)
    np.testing.assert_allclose(
        cautious_saturating_cost(near, spread, Z.new_zeros(2), w),
        expected_saturating_cost(near, spread, Z.new_zeros(2), w),
        rtol=1e-12,
    )
    # and for every axis and mean: non-decreasing in that axis's variance
    means = 0.03 * torch.randn(200, 1, 2, generator=rng, dtype=torch.float64)
    grow = torch.linspace(0.0, 1e-3, 41, dtype=torch.float64)
    for axis in (0, 1):
        v = torch.full((200, 41, 2), 2e-5, dtype=torch.float64)
        v[..., axis] = grow
        c = cautious_saturating_cost(means.expand(-1, 41, -1), v, Z.new_zeros(2), w)
        assert torch.all(torch.diff(c, dim=1) >= -1e-15)
    with pytest.raises(HarnessError, match="uncertainty 'bold' is not known"):
        CostSettings(uncertainty="bold")

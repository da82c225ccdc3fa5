"""Expected saturating cost of a Gaussian CoP prediction (paper Eq. 9, PILCO form).

Immediate cost of a CoP ``x`` with the desired CoP ``z``::

    c(x) = 1 - exp(-½ (x - z)ᵀ W (x - z)),   W = Λ⁻¹ / σ_e²

and its expectation under x ~ N(μ, Σ) (Deisenroth 2010, Eq. 3.46; paper Eq. 9)::

    E[c] = 1 - |I + ΣW|^(-½) exp(-½ (μ - z)ᵀ W (I + ΣW)⁻¹ (μ - z))

Choice of W (see ``docs/decisions.md``): the paper sets Λ⁻¹ = I, which weighs fore-aft and
lateral errors alike although its stable region is twice as wide laterally. Here
Λ = diag(h_x², h_y²) with the stable region's half-widths h_x = 0.005 m (fore-aft) and
h_y = 0.010 m (lateral) and σ_e = 1, so an error that reaches the region's edge along one axis
costs 1 - exp(-½) ≈ 0.39 on either axis, and the cost saturates well outside the region.
Output order everywhere: index 0 = CoP x (fore-aft), 1 = CoP y (lateral), platform frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from harness.common.errors import HarnessError
from harness.trials.reward import STABLE_HALF_WIDTHS_M as STABLE_HALF_WIDTHS


@dataclass(frozen=True)
class CostSettings:
    """Width of the saturating cost: Λ = diag(half_widths²), W = Λ⁻¹ / σ_e²."""

    half_widths: tuple[float, float] = STABLE_HALF_WIDTHS
    sigma_e: float = 1.0
    # "expected": Eq. 9 as the paper has it; "cautious": Eq. 9 with each axis's factor
    # capped at a certain prediction's (cautious_saturating_cost), so that a prediction's
    # uncertainty cannot lower its cost
    uncertainty: str = "expected"

    def __post_init__(self) -> None:
        if len(self.half_widths) != 2 or min(self.half_widths) <= 0 or self.sigma_e <= 0:
            raise HarnessError(
                f"cost widths {self.half_widths!r} and sigma_e {self.sigma_e!r} must be positive"
            )
        if self.uncertainty not in ("expected", "cautious"):
            raise HarnessError(
                f"cost uncertainty {self.uncertainty!r} is not known; use 'expected' or 'cautious'"
            )

    def expected_cost(
        self,
        mean: torch.Tensor,
        var: torch.Tensor,
        target: torch.Tensor | Sequence[float],
        weights: torch.Tensor,
    ) -> torch.Tensor:
        """One decision's cost of N(mean, diag(var)) by this setting's rule."""
        if self.uncertainty == "cautious":
            return cautious_saturating_cost(mean, var, target, weights)
        return expected_saturating_cost(mean, var, target, weights)

    def weights(self, dtype: torch.dtype = torch.float64) -> torch.Tensor:
        """The diagonal of W (1/m²)."""
        h = torch.tensor(self.half_widths, dtype=dtype)
        return 1.0 / (h * h * self.sigma_e**2)


def saturating_cost(
    x: torch.Tensor, target: torch.Tensor | Sequence[float], weights: torch.Tensor
) -> torch.Tensor:
    """c(x) for ``x`` of shape ``(..., L)``; ``weights``: the diagonal of W ``(L,)`` or the
    full W ``(L, L)``."""
    z = torch.as_tensor(target, dtype=x.dtype)
    d = x - z
    if weights.dim() == 1:
        quad = (d * d * weights).sum(-1)
    else:
        quad = torch.einsum("...i,ij,...j->...", d, weights, d)
    return 1.0 - torch.exp(-0.5 * quad)


def expected_saturating_cost(
    mean: torch.Tensor,
    var: torch.Tensor,
    target: torch.Tensor | Sequence[float],
    weights: torch.Tensor,
) -> torch.Tensor:
    """E[c(x)] for x ~ N(mean, Σ), Eq. 9.

    ``mean``: ``(..., L)``. ``var``: the diagonal of Σ ``(..., L)`` (independent outputs, Eq. 8)
    or the full Σ ``(..., L, L)``. ``weights``: the diagonal of W ``(L,)`` or the full W
    ``(L, L)``. With both diagonal the determinant and the inverse are per-axis products;
    otherwise a batched solve.
    """
    z = torch.as_tensor(target, dtype=mean.dtype)
    d = mean - z
    full_sigma = var.dim() == mean.dim() + 1
    if not full_sigma and weights.dim() == 1:
        # (I + ΣW) is diagonal: |I + ΣW| = Π (1 + σ_i² w_i) and
        # W (I + ΣW)⁻¹ = diag(w_i / (1 + σ_i² w_i)).
        s = 1.0 + var * weights
        quad = (d * d * weights / s).sum(-1)
        return 1.0 - torch.rsqrt(torch.prod(s, dim=-1)) * torch.exp(-0.5 * quad)
    n = mean.shape[-1]
    sigma = var if full_sigma else torch.diag_embed(var)
    w = weights if weights.dim() == 2 else torch.diag(weights)
    w = w.to(mean.dtype)
    eye = torch.eye(n, dtype=mean.dtype)
    a = eye + sigma @ w  # I + ΣW
    # W (I + ΣW)⁻¹ = (I + WΣ)⁻¹ W; solve rather than invert.
    m = torch.linalg.solve(eye + w @ sigma, w.expand_as(a))
    quad = torch.einsum("...i,...ij,...j->...", d, m, d)
    return 1.0 - torch.exp(-0.5 * quad) / torch.sqrt(torch.linalg.det(a))


def cautious_saturating_cost(
    mean: torch.Tensor,
    var: torch.Tensor,
    target: torch.Tensor | Sequence[float],
    weights: torch.Tensor,
) -> torch.Tensor:
    """Eq. 9 made non-decreasing in the predictive variance, for diagonal Σ and W.

    Eq. 9 is 1 − Π_i f_i(s_i) with s_i = 1 + σ_i² w_i and f_i(s) = s^(−½) exp(−½ d_i² w_i / s);
    f_i rises with s while s < d_i² w_i, so a prediction far from the target costs *less*
    the less certain it is, and a greedy minimiser prefers the actions it knows least about.
    Here each factor is capped at its value for a certain prediction, min(f_i(s_i), f_i(1)),
    so the cost never falls below the cost at the mean, never falls as a variance grows, and
    is Eq. 9 unchanged wherever the uncertainty raises the cost (near the target).
    """
    z = torch.as_tensor(target, dtype=mean.dtype)
    d2w = (mean - z) ** 2 * weights
    s = 1.0 + var * weights
    factor = torch.minimum(torch.rsqrt(s) * torch.exp(-0.5 * d2w / s), torch.exp(-0.5 * d2w))
    return 1.0 - torch.prod(factor, dim=-1)


__all__ = [
    "STABLE_HALF_WIDTHS",
    "CostSettings",
    "cautious_saturating_cost",
    "expected_saturating_cost",
    "saturating_cost",
]

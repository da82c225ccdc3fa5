"""Exact Gaussian-process regression in torch, batched over many independent GPs.

Every tensor carries a leading *batch shape* ``B`` (any number of dimensions, possibly none):
``X`` is ``B + (N, D)``, ``y`` is ``B + (N,)``. Each batch element is one GP with its own
data and its own hyperparameters, solved in the same tensor operations (one batched
Cholesky). A multi-output GP with independent outputs (paper Eq. 8) is a batch dimension
over the outputs: see :func:`outputs_to_batch`.

Model (paper Eqs. 6-7)::

    f ~ GP(m, k),  k(x, x') = σ_f² exp(-½ Σ_d (x_d - x'_d)² / ℓ_d²)   (squared exponential, ARD)
    y = f(x) + ε,  ε ~ N(0, σ_n² + r_i)                                 (r_i: optional per-point)
    μ* = m + K*ᵀ (K + σ_n² I + R)⁻¹ (y - m)
    σ*² = σ_f² - K*ᵀ (K + σ_n² I + R)⁻¹ K*        (latent f; ``include_noise`` adds σ_n²)

``m`` is a constant prior mean per GP (zero, or the mean of its targets): the CoP lives near
6 cm, and a zero-mean GP would pull every prediction away from the data towards 0.

Hyperparameters are fitted by maximising the log marginal likelihood with Adam on the
log-parameters (:func:`fit_hyperparameters`). Adam updates every element independently, so
the summed objective of a batch optimises each GP as if alone; L-BFGS would couple the batch
through one shared line search. Parameters may also be *shared* across batch elements (a
parameter batch shape that broadcasts to the data's): then the summed likelihood is the
joint likelihood of the shared model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from harness.common.errors import HarnessError

DTYPE = torch.float64
# Relative jitter added to the diagonal before a Cholesky factorisation (times σ_f²); raised
# tenfold per failed attempt, up to MAX_JITTER.
JITTER = 1e-9
MAX_JITTER = 1e-3


@dataclass
class Hyperparameters:
    """Hyperparameters of a batch of SE-ARD GPs (original units, not logs).

    ``lengthscale``: P + (D,); ``signal_var`` σ_f²: P; ``noise_var`` σ_n²: P, where the
    parameter batch shape P broadcasts to the data's batch shape.
    """

    lengthscale: torch.Tensor
    signal_var: torch.Tensor
    noise_var: torch.Tensor

    def detach(self) -> Hyperparameters:
        return Hyperparameters(
            self.lengthscale.detach().clone(),
            self.signal_var.detach().clone(),
            self.noise_var.detach().clone(),
        )

    def expand(self, batch_shape: tuple[int, ...]) -> Hyperparameters:
        """The same values broadcast to ``batch_shape`` (views, no copies)."""
        d = self.lengthscale.shape[-1]
        return Hyperparameters(
            self.lengthscale.expand((*batch_shape, d)),
            self.signal_var.expand(tuple(batch_shape)),
            self.noise_var.expand(tuple(batch_shape)),
        )


def se_ard_kernel(
    x1: torch.Tensor, x2: torch.Tensor, lengthscale: torch.Tensor, signal_var: torch.Tensor
) -> torch.Tensor:
    """k(x1, x2): ``B + (N, D)``, ``B + (M, D)`` -> ``B + (N, M)``."""
    a = x1 / lengthscale.unsqueeze(-2)
    b = x2 / lengthscale.unsqueeze(-2)
    # log k = log σ_f² - ½‖a - b‖², with ‖a - b‖² = ‖a‖² + ‖b‖² - 2 a·b folded into one
    # batched multiply-add: the N × M tensors dominate memory traffic, so every full pass
    # over them counts (the rounding that can make ‖a - b‖² slightly negative only moves
    # k by a relative 1e-16).
    base = (torch.log(signal_var).unsqueeze(-1) - 0.5 * (a * a).sum(-1)).unsqueeze(-1) - (
        0.5 * (b * b).sum(-1)
    ).unsqueeze(-2)
    a2, b2 = a.expand(*base.shape[:-2], *a.shape[-2:]), b.expand(*base.shape[:-2], *b.shape[-2:])
    batch = base.shape[:-2]
    n, m, d = a2.shape[-2], b2.shape[-2], a2.shape[-1]
    log_k = torch.baddbmm(
        base.reshape(-1, n, m), a2.reshape(-1, n, d), b2.reshape(-1, m, d).transpose(-1, -2)
    )
    return torch.exp(log_k).reshape(*batch, n, m)


def cholesky_jitter(k: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """Lower Cholesky factor of the SPD batch ``k``, adding jitter ``·scale`` where needed.

    Only the batch elements whose factorisation fails get more jitter, so one ill-conditioned
    GP does not perturb the others.
    """
    eye = torch.eye(k.shape[-1], dtype=k.dtype, device=k.device)
    scale = scale.unsqueeze(-1).unsqueeze(-1)
    jitter = JITTER
    chol, info = torch.linalg.cholesky_ex(k + jitter * scale * eye)
    while bool((info > 0).any()):
        jitter *= 10.0
        if jitter > MAX_JITTER:
            raise HarnessError(
                "GP covariance is not positive definite even with relative jitter "
                f"{MAX_JITTER:g}; check the data for duplicates or non-finite values"
            )
        bad = info > 0
        retry, retry_info = torch.linalg.cholesky_ex(
            k[bad] + jitter * scale.expand_as(k)[bad] * eye
        )
        chol = chol.clone()
        chol[bad] = retry
        info = info.clone()
        info[bad] = retry_info
    return chol


def _check_data(x: torch.Tensor, y: torch.Tensor) -> None:
    if x.dim() < 2 or y.shape != x.shape[:-1]:
        raise HarnessError(
            f"GP data shapes do not fit: X {tuple(x.shape)} needs y {tuple(x.shape[:-1])}, "
            f"got {tuple(y.shape)}"
        )
    if not (torch.isfinite(x).all() and torch.isfinite(y).all()):
        raise HarnessError("GP training data contain NaN or infinite values")


class ExactGP:
    """A batch of exact GPs conditioned on data ``(X, y)`` with fixed hyperparameters.

    ``mean``: the constant prior mean per GP, ``"empirical"`` (mean of its targets),
    ``"zero"`` or a tensor of the batch shape. ``point_noise``: extra noise variance per
    training point (``B + (N,)``), e.g. the uncertainty of targets that are themselves
    predictions. ``train_kernel``: the noise-free k(X, X) when the caller already has it
    (e.g. many GPs that share inputs and hyperparameters: one kernel, expanded).
    """

    def __init__(
        self,
        x: torch.Tensor,
        y: torch.Tensor,
        hyper: Hyperparameters,
        mean: str | torch.Tensor = "empirical",
        point_noise: torch.Tensor | None = None,
        train_kernel: torch.Tensor | None = None,
    ) -> None:
        _check_data(x, y)
        self.x = x
        self.batch_shape = tuple(x.shape[:-2])
        self.hyper = hyper.expand(self.batch_shape)
        self.prior_mean = _prior_mean(y, mean)
        self.point_noise = point_noise
        h = self.hyper
        if train_kernel is None:
            train_kernel = se_ard_kernel(x, x, h.lengthscale, h.signal_var)
        self.train_kernel = train_kernel
        diag = h.noise_var.unsqueeze(-1).expand(*self.batch_shape, x.shape[-2])
        if point_noise is not None:
            diag = diag + point_noise
        k = train_kernel + torch.diag_embed(diag)
        self.chol = cholesky_jitter(k, self.hyper.signal_var)
        resid = (y - self.prior_mean.unsqueeze(-1)).unsqueeze(-1)
        self.alpha = torch.cholesky_solve(resid, self.chol)  # (K + σ_n² I)⁻¹ (y - m)
        self._resid = resid

    def log_marginal_likelihood(self) -> torch.Tensor:
        """log p(y | X, θ) per GP (batch shape)."""
        n = self.x.shape[-2]
        fit = (self._resid * self.alpha).sum((-1, -2))
        logdet = torch.log(torch.diagonal(self.chol, dim1=-2, dim2=-1)).sum(-1)
        return -0.5 * fit - logdet - 0.5 * n * math.log(2.0 * math.pi)

    def predict(
        self,
        x_star: torch.Tensor,
        include_noise: bool = False,
        chunk: int | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Predictive mean and variance at ``x_star`` (``B + (M, D)`` or ``(M, D)``).

        Returns tensors of shape ``B + (M,)``. The variance is that of the latent f (Eq. 7);
        ``include_noise`` adds σ_n². ``chunk`` bounds memory: at most that many test points
        are processed at once (the cross-covariance is ``B + (N, chunk)``).
        """
        m = x_star.shape[-2]
        step = m if chunk is None or chunk <= 0 else chunk
        means, variances = [], []
        for start in range(0, m, step):
            xs = x_star[..., start : start + step, :]
            mu, var = self._predict_block(xs)
            means.append(mu)
            variances.append(var)
        mean = torch.cat(means, dim=-1)
        var = torch.cat(variances, dim=-1)
        if include_noise:
            var = var + self.hyper.noise_var.unsqueeze(-1)
        return mean, var

    def predict_train(self, include_noise: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """Predictive mean and variance at the training inputs, reusing k(X, X)."""
        return self._moments(self.train_kernel, include_noise)

    def _moments(
        self, ks: torch.Tensor, include_noise: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.hyper
        mean = self.prior_mean.unsqueeze(-1) + (ks.transpose(-1, -2) @ self.alpha).squeeze(-1)
        v = torch.linalg.solve_triangular(self.chol, ks, upper=False)
        var = (h.signal_var.unsqueeze(-1) - torch.einsum("...ij,...ij->...j", v, v)).clamp_min(0.0)
        if include_noise:
            var = var + h.noise_var.unsqueeze(-1)
        return mean, var

    def _predict_block(self, xs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.hyper
        if xs.dim() == 2 and self.batch_shape:
            xs = xs.expand(*self.batch_shape, *xs.shape)
        ks = se_ard_kernel(self.x, xs, h.lengthscale, h.signal_var)  # B + (N, M)
        return self._moments(ks)


def _prior_mean(y: torch.Tensor, mean: str | torch.Tensor) -> torch.Tensor:
    if isinstance(mean, torch.Tensor):
        return mean.to(y.dtype).expand(y.shape[:-1])
    if mean == "empirical":
        return y.mean(-1)
    if mean == "zero":
        return torch.zeros(y.shape[:-1], dtype=y.dtype, device=y.device)
    raise HarnessError(f"GP prior mean {mean!r} is not known; use 'empirical', 'zero' or a tensor")


def outputs_to_batch(x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Independent multi-output data (Eq. 8) as a batch: ``B+(N,D)``, ``B+(N,L)`` ->
    ``B+(L,N,D)`` (a view) and ``B+(L,N)``."""
    n_out = y.shape[-1]
    xb = x.unsqueeze(-3).expand(*x.shape[:-2], n_out, *x.shape[-2:])
    return xb, y.transpose(-1, -2)


def initial_hyperparameters(
    x: torch.Tensor, y: torch.Tensor, param_shape: tuple[int, ...] | None = None
) -> Hyperparameters:
    """A data-driven starting point: ℓ_d = std of input d, σ_f² = var(y), σ_n² = var(y)/10.

    With shared parameters (``param_shape`` smaller than the data's batch shape) the
    statistics are averaged over the shared batch dimensions.
    """
    batch = tuple(x.shape[:-2])
    shape = batch if param_shape is None else tuple(param_shape)
    ls = x.std(-2).clamp_min(1e-12)
    var = y.var(-1).clamp_min(1e-30)
    ls, var = _reduce_to(ls, shape, extra=1), _reduce_to(var, shape, extra=0)
    return Hyperparameters(ls.clone(), var.clone(), 0.1 * var.clone())


def _reduce_to(t: torch.Tensor, shape: tuple[int, ...], extra: int) -> torch.Tensor:
    """Mean over the batch dimensions in which ``shape`` is 1 (or missing), keeping ``extra``
    trailing dimensions."""
    batch_dims = t.dim() - extra
    lead = batch_dims - len(shape)
    if lead < 0:
        raise HarnessError(f"parameter shape {shape} has more dimensions than the data batch")
    dims = list(range(lead))
    for i, s in enumerate(shape):
        if s == 1 and t.shape[lead + i] != 1:
            dims.append(lead + i)
        elif s not in (1, t.shape[lead + i]):
            raise HarnessError(
                f"parameter shape {shape} does not broadcast to data batch {tuple(t.shape)}"
            )
    out = t.mean(dim=dims, keepdim=True) if dims else t
    return out.reshape(*shape, *t.shape[batch_dims:])


@dataclass(frozen=True)
class FitSettings:
    """Settings of the marginal-likelihood fit (Adam on log σ_f², log σ_n², log ℓ).

    The start is data-driven (:func:`initial_hyperparameters`) and scaled by the ``init_*``
    factors; Adam moves about ``learning_rate`` log-units per step, so ``iterations`` must
    allow the parameters to travel from there (a noise variance 1e-3 × var(y) below its
    start needs ~7 / learning_rate steps).
    """

    iterations: int = 200
    learning_rate: float = 0.1
    init_lengthscale: float = 1.0  # × input std
    init_noise_ratio: float = 1e-2  # × var(y)
    # Bounds (relative to the data's scales) keep the fit away from degenerate optima:
    # ℓ within [1e-2, 1e2] × input std, σ_n² at least 1e-6 × var(y) (and an absolute floor).
    min_lengthscale: float = 1e-2
    max_lengthscale: float = 1e2
    min_noise_ratio: float = 1e-6
    noise_floor: float = 1e-14


def lml_and_grad(
    x: torch.Tensor,
    y: torch.Tensor,
    hyper: Hyperparameters,
    mean: str | torch.Tensor = "empirical",
    point_noise: torch.Tensor | None = None,
) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """Log marginal likelihood per GP and its gradient with respect to the log-parameters.

    Closed form, ∂ log p / ∂θ = ½ tr((ααᵀ - K⁻¹) ∂K/∂θ) (Rasmussen & Williams Eq. 5.9), with
    the length-scale terms reduced to one batched product ``P @ X`` (P = (ααᵀ - K⁻¹) ∘ K_f).
    Autograd through the Cholesky factorisation gives the same numbers but makes several
    more passes over the N × N tensors, which bound the run time here (memory traffic).
    Returns ``lml`` (data batch shape) and the gradients (log ℓ: B+(D,), log σ_f², log σ_n²:
    B), not yet summed over shared dimensions.
    """
    batch = tuple(x.shape[:-2])
    n = x.shape[-2]
    h = hyper.expand(batch)
    kf = se_ard_kernel(x, x, h.lengthscale, h.signal_var)
    diag = h.noise_var.unsqueeze(-1).expand(*batch, n)
    if point_noise is not None:
        diag = diag + point_noise
    k = kf + torch.diag_embed(diag)
    chol = cholesky_jitter(k, h.signal_var)
    resid = (y - _prior_mean(y, mean).unsqueeze(-1)).unsqueeze(-1)
    alpha = torch.cholesky_solve(resid, chol)
    lml = (
        -0.5 * (resid * alpha).sum((-1, -2))
        - torch.log(torch.diagonal(chol, dim1=-2, dim2=-1)).sum(-1)
        - 0.5 * n * math.log(2.0 * math.pi)
    )
    q = torch.cholesky_inverse(chol)
    q.neg_().add_(alpha @ alpha.transpose(-1, -2))  # Q = ααᵀ - K⁻¹, in place
    g_noise = 0.5 * h.noise_var * torch.diagonal(q, dim1=-2, dim2=-1).sum(-1)
    q.mul_(kf)  # P = Q ∘ K_f
    g_signal = 0.5 * q.sum((-1, -2))
    xs = x / h.lengthscale.unsqueeze(-2)
    # ½ Σ_ij P_ij (x_id - x_jd)² / ℓ_d² = Σ_i r_i x̃_id² - Σ_ij x̃_id P_ij x̃_jd (P symmetric)
    rows = q.sum(-1)
    g_ls = (rows.unsqueeze(-1) * xs * xs).sum(-2) - (xs * (q @ xs)).sum(-2)
    return lml, (g_ls, g_signal, g_noise)


def fit_hyperparameters(
    x: torch.Tensor,
    y: torch.Tensor,
    settings: FitSettings | None = None,
    param_shape: tuple[int, ...] | None = None,
    init: Hyperparameters | None = None,
    mean: str | torch.Tensor = "empirical",
    point_noise: torch.Tensor | None = None,
) -> Hyperparameters:
    """Maximise the log marginal likelihood of every GP in the batch.

    ``param_shape`` None: one set of hyperparameters per batch element. Otherwise a shape
    that broadcasts to the data's batch shape: its size-1 dimensions are shared (their
    likelihoods are summed). Deterministic: no randomness is involved.
    """
    settings = settings or FitSettings()
    _check_data(x, y)
    batch = tuple(x.shape[:-2])
    shape = batch if param_shape is None else tuple(param_shape)
    ref = initial_hyperparameters(x, y, shape)
    start = init or Hyperparameters(
        ref.lengthscale * settings.init_lengthscale,
        ref.signal_var,
        ref.signal_var * settings.init_noise_ratio,
    )
    log_ls = torch.log(start.lengthscale.to(x.dtype)).clone()
    log_sf = torch.log(start.signal_var.to(x.dtype)).clone()
    log_sn = torch.log(start.noise_var.to(x.dtype)).clone()
    lo_ls = torch.log(ref.lengthscale * settings.min_lengthscale)
    hi_ls = torch.log(ref.lengthscale * settings.max_lengthscale)
    lo_sn = torch.log(ref.signal_var * settings.min_noise_ratio + settings.noise_floor)
    params = [log_ls, log_sf, log_sn]
    for p in params:
        p.requires_grad_(True)
    # Normalised by the number of targets per parameter set so that the learning rate means
    # the same for any data size (Adam is nearly invariant to the scale anyway).
    n_shared = float(y.numel()) / max(1, log_sf.numel())

    opt = torch.optim.Adam(params, lr=settings.learning_rate)
    for _ in range(settings.iterations):
        with torch.no_grad():
            hyper = Hyperparameters(torch.exp(log_ls), torch.exp(log_sf), torch.exp(log_sn))
            _, grads = lml_and_grad(x, y, hyper, mean=mean, point_noise=point_noise)
        for p, g in zip(params, grads, strict=True):
            # Minimising -lml; shared parameters collect the gradient of every GP they serve.
            p.grad = -g.sum_to_size(p.shape) / n_shared
        opt.step()
        with torch.no_grad():  # projected steps keep the parameters inside the bounds
            log_ls.copy_(torch.maximum(torch.minimum(log_ls, hi_ls), lo_ls))
            log_sn.copy_(torch.maximum(log_sn, lo_sn))
    return Hyperparameters(
        torch.exp(log_ls).detach(), torch.exp(log_sf).detach(), torch.exp(log_sn).detach()
    )


__all__ = [
    "DTYPE",
    "ExactGP",
    "FitSettings",
    "Hyperparameters",
    "cholesky_jitter",
    "fit_hyperparameters",
    "initial_hyperparameters",
    "lml_and_grad",
    "outputs_to_batch",
    "se_ard_kernel",
]

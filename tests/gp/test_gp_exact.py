"""The batched exact GP (gp.exact) against scikit-learn, autograd and known length scales."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from gp.exact import (
    DTYPE,
    ExactGP,
    FitSettings,
    Hyperparameters,
    fit_hyperparameters,
    lml_and_grad,
    outputs_to_batch,
    se_ard_kernel,
)
from harness.common.errors import HarnessError


def _problem(seed: int, b: int = 5, n: int = 40, d: int = 3, m: int = 30):
    g = torch.Generator().manual_seed(seed)
    x = torch.rand(b, n, d, generator=g, dtype=DTYPE) * 4.0
    y = torch.sin(x).sum(-1) + 0.1 * torch.randn(b, n, generator=g, dtype=DTYPE) + 2.0
    xs = torch.rand(b, m, d, generator=g, dtype=DTYPE) * 4.0
    hyper = Hyperparameters(
        lengthscale=torch.rand(b, d, generator=g, dtype=DTYPE) + 0.5,
        signal_var=torch.rand(b, generator=g, dtype=DTYPE) + 0.5,
        noise_var=torch.rand(b, generator=g, dtype=DTYPE) * 0.1 + 0.01,
    )
    return x, y, xs, hyper


def _sklearn(x, y, xs, hyper, b):
    """Reference prediction of GP ``b``: latent mean and variance (noise removed)."""
    kernel = ConstantKernel(float(hyper.signal_var[b]), "fixed") * RBF(
        hyper.lengthscale[b].numpy(), "fixed"
    ) + WhiteKernel(float(hyper.noise_var[b]), "fixed")
    reg = GaussianProcessRegressor(kernel, alpha=0.0, optimizer=None, normalize_y=False)
    reg.fit(x[b].numpy(), y[b].numpy())
    mean, std = reg.predict(xs[b].numpy(), return_std=True)
    # sklearn's predictive variance includes the WhiteKernel's noise on k(x*, x*).
    return mean, std**2 - float(hyper.noise_var[b])


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def test_batched_prediction_matches_sklearn():
    x, y, xs, hyper = _problem(0)
    gp = ExactGP(x, y, hyper, mean="zero")
    mean, var = gp.predict(xs, chunk=7)  # chunks of test points must not change anything
    worst_mean = worst_var = 0.0
    for b in range(x.shape[0]):
        ref_mean, ref_var = _sklearn(x, y, xs, hyper, b)
        worst_mean = max(worst_mean, _rel(mean[b].numpy(), ref_mean))
        worst_var = max(worst_var, _rel(var[b].numpy(), ref_var))
    assert worst_mean < 1e-6
    assert worst_var < 1e-6
    # With the noise: sklearn's own predictive variance.
    _, var_noisy = gp.predict(xs, include_noise=True)
    np.testing.assert_allclose(var_noisy - var, hyper.noise_var[:, None].expand_as(var))


def test_empirical_prior_mean_is_sklearn_on_centred_targets():
    x, y, xs, hyper = _problem(1)
    gp = ExactGP(x, y, hyper, mean="empirical")
    mean, var = gp.predict(xs)
    centre = y.mean(-1)
    for b in range(x.shape[0]):
        ref_mean, ref_var = _sklearn(x, y - centre[:, None], xs, hyper, b)
        assert _rel(mean[b].numpy() - float(centre[b]), ref_mean) < 1e-6
        assert _rel(var[b].numpy(), ref_var) < 1e-6


def test_training_point_prediction_reuses_the_kernel():
    x, y, _, hyper = _problem(2)
    gp = ExactGP(x, y, hyper)
    m1, v1 = gp.predict(x)
    m2, v2 = gp.predict_train()
    torch.testing.assert_close(m1, m2)
    torch.testing.assert_close(v1, v2)


def test_multi_output_batch_equals_separate_gps():
    x, _, xs, _ = _problem(3, b=2)
    y2 = torch.stack([torch.sin(x[..., 0]), torch.cos(x[..., 1])], dim=-1)  # (B, N, 2)
    xb, yb = outputs_to_batch(x, y2)
    assert xb.shape == (2, 2, x.shape[1], x.shape[2]) and yb.shape == (2, 2, x.shape[1])
    h = Hyperparameters(
        torch.full((2, 2, 3), 0.8, dtype=DTYPE),
        torch.tensor([[1.0, 2.0], [0.5, 1.5]], dtype=DTYPE),
        torch.full((2, 2), 0.01, dtype=DTYPE),
    )
    mean, var = ExactGP(xb, yb, h).predict(xs.unsqueeze(1).expand(-1, 2, -1, -1))
    for b in range(2):
        for out in range(2):
            hb = Hyperparameters(h.lengthscale[b, out], h.signal_var[b, out], h.noise_var[b, out])
            m1, v1 = ExactGP(x[b], y2[b, :, out], hb).predict(xs[b])
            torch.testing.assert_close(mean[b, out], m1)
            torch.testing.assert_close(var[b, out], v1)


def test_closed_form_gradient_matches_autograd():
    x, y, _, hyper = _problem(4, n=25)
    point_noise = torch.rand(y.shape, dtype=DTYPE, generator=torch.Generator().manual_seed(9))
    log_ls = torch.log(hyper.lengthscale).requires_grad_(True)
    log_sf = torch.log(hyper.signal_var).requires_grad_(True)
    log_sn = torch.log(hyper.noise_var).requires_grad_(True)
    h = Hyperparameters(log_ls.exp(), log_sf.exp(), log_sn.exp())
    lml = ExactGP(x, y, h, point_noise=0.01 * point_noise).log_marginal_likelihood()
    lml.sum().backward()
    lml2, (g_ls, g_sf, g_sn) = lml_and_grad(x, y, hyper, point_noise=0.01 * point_noise)
    torch.testing.assert_close(lml.detach(), lml2)
    torch.testing.assert_close(g_ls, log_ls.grad, rtol=1e-6, atol=1e-8)
    torch.testing.assert_close(g_sf, log_sf.grad, rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(g_sn, log_sn.grad, rtol=1e-6, atol=1e-8)


def _prior_samples(lengthscale, b, n, noise_sd, seed):
    g = torch.Generator().manual_seed(seed)
    d = len(lengthscale)
    x = torch.rand(b, n, d, generator=g, dtype=DTYPE) * 3.0
    ls = torch.tensor(lengthscale, dtype=DTYPE).expand(b, d)
    k = se_ard_kernel(x, x, ls, torch.ones(b, dtype=DTYPE)) + 1e-8 * torch.eye(n, dtype=DTYPE)
    f = (torch.linalg.cholesky(k) @ torch.randn(b, n, 1, generator=g, dtype=DTYPE)).squeeze(-1)
    return x, f + noise_sd * torch.randn(b, n, generator=g, dtype=DTYPE)


def test_fit_recovers_known_length_scales():
    """Functions drawn from a GP prior with ℓ = (0.3, 0.9) on [0, 3]², σ_f² = 1, σ_n = 0.1;
    150 points each. Tolerance: every GP's ℓ within 30 % (the spread of a maximum-likelihood
    estimate from 150 points), the batch's geometric mean within 10 %, σ_n² within a factor
    1.6 (an estimate from 150 points has a relative sd of about 12 %, and it trades off
    against ℓ)."""
    true = (0.3, 0.9)
    x, y = _prior_samples(true, b=8, n=150, noise_sd=0.1, seed=5)
    h = fit_hyperparameters(x, y, FitSettings(iterations=200), mean="zero")
    ratio = h.lengthscale / torch.tensor(true, dtype=DTYPE)
    assert ((ratio > 0.7) & (ratio < 1.3)).all(), ratio
    geo = torch.exp(torch.log(ratio).mean(0))
    assert ((geo > 0.9) & (geo < 1.1)).all(), geo
    noise_ratio = h.noise_var / 0.01
    assert ((noise_ratio > 1 / 1.6) & (noise_ratio < 1.6)).all(), noise_ratio
    # The fit improves the likelihood of every GP over its start.
    start = fit_hyperparameters(x, y, FitSettings(iterations=0), mean="zero")  # the start
    before = ExactGP(x, y, start, mean="zero").log_marginal_likelihood()
    after = ExactGP(x, y, h, mean="zero").log_marginal_likelihood()
    assert (after > before).all()


def test_shared_hyperparameters_are_one_model_over_the_batch():
    true = (0.4, 1.2)
    x, y = _prior_samples(true, b=6, n=80, noise_sd=0.05, seed=6)
    h = fit_hyperparameters(x, y, FitSettings(iterations=200), param_shape=(1,), mean="zero")
    assert h.lengthscale.shape == (1, 2) and h.signal_var.shape == (1,)
    ratio = h.lengthscale[0] / torch.tensor(true, dtype=DTYPE)
    assert ((ratio > 0.85) & (ratio < 1.15)).all(), ratio


def test_bad_data_is_a_harness_error():
    x, y, _, hyper = _problem(7)
    bad = y.clone()
    bad[0, 3] = float("nan")
    with pytest.raises(HarnessError, match="NaN"):
        ExactGP(x, bad, hyper)
    with pytest.raises(HarnessError, match="shapes"):
        ExactGP(x, y[:, :-1], hyper)
    with pytest.raises(HarnessError, match="prior mean"):
        ExactGP(x, y, hyper, mean="median")


def test_duplicate_inputs_are_factorised_with_jitter():
    """Exact duplicates with tiny noise make K singular up to rounding; jitter handles it."""
    x = torch.zeros(1, 10, 2, dtype=DTYPE)
    y = torch.ones(1, 10, dtype=DTYPE)
    h = Hyperparameters(
        torch.ones(1, 2, dtype=DTYPE), torch.ones(1, dtype=DTYPE), torch.zeros(1, dtype=DTYPE)
    )
    mean, var = ExactGP(x, y, h, mean="zero").predict(torch.zeros(1, 1, 2, dtype=DTYPE))
    assert torch.isfinite(mean).all() and torch.isfinite(var).all()
    assert abs(float(mean) - 1.0) < 1e-3

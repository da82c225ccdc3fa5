"""The in-place filter step is filterpy's ``KalmanFilter.predict`` + ``update``, bit for bit."""

from __future__ import annotations

import numpy as np

from harness.sensing.kalman import KalmanTuning, StateFilter


def _reference_step(ref: StateFilter, h, z, valid, R_cop):
    """The step as filterpy's own methods compute it (the code before issue 19)."""
    kf = ref.kf
    if not ref.started:
        ref._start(z, valid, R_cop)
        kf.x, kf.P = kf.x.copy(), kf.P.copy()
        return
    if h != ref._h:
        ref._set_step(h)
    kf.predict()
    zc = np.array(z, dtype=float).reshape(6, 1)
    if valid and not ref._cop_fresh:
        ref._R_cop_block[...] = R_cop
        kf.update(zc, H=ref._H)
    else:
        if valid:
            ref._start_cop(z, R_cop)
        else:
            ref._cop_fresh = True
        kf.update(zc[2:], R=ref._R_ankles, H=ref._H_ankles)


def test_in_place_step_equals_filterpy_predict_update_bit_for_bit():
    rng = np.random.default_rng(7)
    fast = StateFilter(KalmanTuning(), 1.2e-6, 0.047)
    ref = StateFilter(KalmanTuning(), 1.2e-6, 0.047)
    truth = np.zeros(6)
    for k in range(600):
        truth += rng.normal(0.0, [2e-4, 2e-4, 1e-3, 1e-2, 1e-3, 1e-2])
        z = (truth + rng.normal(0.0, [1e-3, 1e-3, 1e-3, 0.2, 1e-3, 0.2])).tolist()
        valid = not (200 <= k < 230 or k == 400)  # a gap and a single dropped CoP
        a = rng.uniform(1e-7, 4e-6)
        R_cop = np.array([[a, 0.3 * a], [0.3 * a, 1.5 * a]])
        h = 0.01 if k < 500 else 0.02  # a change of step rebuilds F and Q
        est = fast.step(h, z, valid, R_cop)
        _reference_step(ref, h, z, valid, R_cop.copy())
        x = ref.kf.x[:, 0]
        assert est == [x[0], x[2], x[4], x[5], x[6], x[7]], k
        assert np.array_equal(fast.kf.P, ref.kf.P), k


def test_white_noise_q_is_filterpys_bit_for_bit():
    from filterpy.common import Q_discrete_white_noise

    from harness.sensing.kalman import white_noise_q

    for dt in (0.01, 0.02, 0.0025, 0.1, 1 / 3):
        for var in (0.09, 100.0, 1e-6, 2.0 / 7.0):
            assert np.array_equal(white_noise_q(dt, var), Q_discrete_white_noise(2, dt, var))


def test_filterpy_is_imported_without_scipy_stats():
    """The heavy SciPy parts filterpy imports are deferred; filterpy works afterwards."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import harness.sensing.sensors\n"
        "heavy = [m for m in ('scipy.stats', 'scipy.sparse', 'scipy.ndimage', 'scipy.linalg')"
        " if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "import filterpy.stats, scipy.stats\n"
        "assert abs(filterpy.stats.norm.pdf(0.0) - 0.3989422804014327) < 1e-15\n"
        "from filterpy.kalman import KalmanFilter\n"
        "kf = KalmanFilter(2, 1); kf.update([1.0]); assert kf.log_likelihood < 0\n"
        "import filterpy.common as c\n"
        "assert c.block_diag([[1.0]], [[2.0]]).shape == (2, 2)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr

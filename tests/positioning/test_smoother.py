"""The Kalman/RTS smoother against the batch least-squares problem it solves."""

import os
import subprocess
import sys

import numpy as np
import pytest

from processing import SurveyError
from processing.positioning import robust_rts_smooth, rts_smooth


def batch_smooth(z, r, q, reset, p0_pos=1e6, p0_vel=1e2):
    """Brute force: minimise the whole quadratic cost in one dense solve.

    The RTS smoother's output is the mean of the joint Gaussian posterior of all
    states, i.e. the minimiser of prior + dynamics + measurement costs.
    """
    n = len(z)
    dim = 2 * n
    a = np.zeros((dim, dim))
    b = np.zeros(dim)
    first = np.flatnonzero(np.isfinite(z))[0]
    p0inv = np.diag([1 / p0_pos, 1 / p0_vel])
    a[:2, :2] += p0inv
    b[:2] += p0inv @ np.array([z[first], 0.0])
    f = np.array([[1.0, 1.0], [0.0, 1.0]])
    for i in range(1, n):
        qi = q[i] * np.array([[1 / 3, 1 / 2], [1 / 2, 1]]) + np.diag([0, reset[i]])
        qinv = np.linalg.inv(qi)
        # residual x_i - F x_{i-1}: block row [ -F, I ]
        g = np.zeros((2, dim))
        g[:, 2 * (i - 1) : 2 * i] = -f
        g[:, 2 * i : 2 * i + 2] = np.eye(2)
        a += g.T @ qinv @ g
    for i in range(n):
        if np.isfinite(z[i]):
            a[2 * i, 2 * i] += 1 / r[i]
            b[2 * i] += z[i] / r[i]
    return np.linalg.solve(a, b)[0::2]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rts_equals_batch_least_squares(seed):
    rng = np.random.default_rng(seed)
    n = 60
    z = np.cumsum(rng.normal(0.05, 0.01, n)) + rng.normal(scale=0.01, size=n)
    z[[7, 8, 30]] = np.nan  # gaps are predicted through
    r = rng.uniform(0.5e-4, 2e-4, n)
    q = rng.uniform(1e-8, 1e-4, n)
    reset = np.where(rng.random(n) < 0.1, 0.01, 0.0)
    ours = rts_smooth(z, sigma=np.sqrt(r), process=q, reset=reset)
    np.testing.assert_allclose(ours, batch_smooth(z, r, q, reset), rtol=0, atol=1e-8)


def test_rigid_smoother_is_the_least_squares_line():
    rng = np.random.default_rng(3)
    m = np.arange(80.0)
    z = 0.05 * m + 2 + rng.normal(scale=0.02, size=m.size)
    line = np.polyval(np.polyfit(m, z, 1), m)
    # the wide prior leaves a ~1e-6 pull; far below any survey tolerance
    np.testing.assert_allclose(rts_smooth(z, sigma=0.02, process=0.0), line, atol=1e-5)


def test_huber_reweighting_resists_outliers():
    rng = np.random.default_rng(4)
    m = np.arange(200.0)
    truth = 0.05 * m
    z = truth + rng.normal(scale=0.01, size=m.size)
    z[rng.choice(200, 10, replace=False)] += rng.choice([-1, 1], 10) * 0.5
    plain = rts_smooth(z, sigma=0.01, process=1e-7)
    robust = robust_rts_smooth(z, sigma=0.01, process=1e-7)
    rms = lambda e: float(np.sqrt(np.mean(e**2)))  # noqa: E731
    assert rms(robust - truth) < 0.3 * rms(plain - truth)
    assert rms(robust - truth) < 0.005


def test_bad_parameters_are_clear():
    with pytest.raises(SurveyError, match="sigma must be > 0"):
        rts_smooth(np.zeros(5), sigma=0.0, process=0.0)
    with pytest.raises(SurveyError, match="process must be finite and >= 0"):
        rts_smooth(np.zeros(5), sigma=1.0, process=-1.0)


def test_kernel_runs_as_plain_python():
    code = (
        "import numpy as np; from processing.positioning._smoother import rts_smooth;"
        "z=np.sin(np.arange(30)/5.0); print(float(rts_smooth(z, sigma=0.1, process=1e-3).sum()))"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    plain = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert plain.returncode == 0, plain.stderr
    z = np.sin(np.arange(30) / 5.0)
    assert float(plain.stdout) == pytest.approx(rts_smooth(z, sigma=0.1, process=1e-3).sum())

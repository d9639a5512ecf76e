"""Standard error of correlated series and the steady-state test (analysis.model.steady_state)."""
import math

import numpy as np

from analysis.model.steady_state import is_steady, standard_error


def test_standard_error_of_white_noise_is_sigma_over_sqrt_n():
    rng = np.random.default_rng(0)
    ses = [standard_error(rng.normal(50, 2.0, 400)) for _ in range(50)]
    assert abs(np.mean(ses) - 2.0 / math.sqrt(400)) < 0.015


def test_standard_error_grows_with_autocorrelation_as_ar1_predicts():
    rng = np.random.default_rng(1)
    phi, n = 0.8, 4000
    e = rng.normal(0, 1, n)
    x = np.empty(n)
    x[0] = 0
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    sd = x.std(ddof=1)
    expected = sd / math.sqrt(n * (1 - phi) / (1 + phi))
    assert abs(standard_error(x) / expected - 1) < 0.15
    assert standard_error(x) > 2.5 * sd / math.sqrt(n)
    assert standard_error([1.0, 2.0]) == math.inf


def test_is_steady_accepts_a_noisy_plateau_and_rejects_a_ramp():
    rng = np.random.default_rng(2)
    plateau = 52 + rng.normal(0, 1.0, 20)
    assert is_steady(plateau[:10], plateau[10:], tol_deg=1.0)
    ramp = np.linspace(20, 50, 20) + rng.normal(0, 0.3, 20)
    assert not is_steady(ramp[:10], ramp[10:], tol_deg=1.0)
    slow = np.linspace(48, 52, 20)              # 4 deg over the windows: a slow drift is not steady
    assert not is_steady(slow[:10], slow[10:], tol_deg=1.0)

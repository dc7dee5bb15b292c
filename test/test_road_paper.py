"""The paper's road (eq. 29): exact held-noise statistics, stationary start, determinism."""

import numpy as np
import pytest

from road_generator import held_noise_variance, lag_pole, paper_road, paper_roads

GAIN = 1.0e-3  # k_road [m]
CUTOFF = 30.0  # f [Hz]


def continuous_noise_variance(power, gain, cutoff_hz):
    """k_road^2 pi f P: the t_c -> 0 limit, which the generator must NOT reproduce at 10 ms."""
    return gain**2 * np.pi * cutoff_hz * power


def ar1_variance_tolerance(a, n_samples, sigmas=5.0):
    """Relative tolerance on the sample variance of a Gaussian AR(1) series of pole a.

    Var(s^2) / sigma^4 = (2 / N) (1 + a^2) / (1 - a^2) for large N (Bartlett); `sigmas` standard
    deviations of that.
    """
    return sigmas * np.sqrt(2.0 * (1.0 + a**2) / (n_samples * (1.0 - a**2)))


def test_shape_and_tick_count():
    road = paper_road(1.0e-2, duration=0.5, sample_time=1.0e-3, seed=4)
    assert road.shape == (501, 4)
    assert road.dtype == np.float64
    assert paper_road(1.0e-2, duration=0.0, sample_time=1.0e-3, seed=4).shape == (1, 4)


def test_exact_variance_formula_limits():
    # Continuous limit for t_c << T, and the 0.3 % / 22 % gaps quoted in docs/model.md "Road (eq. 29)".
    power = 0.3
    limit = continuous_noise_variance(power, GAIN, CUTOFF)
    assert held_noise_variance(power, 1.0e-7, GAIN, CUTOFF) == pytest.approx(limit, rel=1e-5)
    assert 1.0 - held_noise_variance(power, 1.0e-3, GAIN, CUTOFF) / limit == pytest.approx(0.003, abs=0.0005)
    assert 1.0 - held_noise_variance(power, 1.0e-2, GAIN, CUTOFF) / limit == pytest.approx(0.22, abs=0.005)


@pytest.mark.parametrize("sample_time, n_ticks", [(1.0e-2, 200_000), (1.0e-3, 500_000)])
def test_long_run_variance_matches_exact_held_noise_formula(sample_time, n_ticks):
    power = 0.5
    road = paper_road(power, duration=n_ticks * sample_time, sample_time=sample_time, gain=GAIN,
                      cutoff_hz=CUTOFF, seed=2021)
    exact = held_noise_variance(power, sample_time, GAIN, CUTOFF)
    a = lag_pole(sample_time, CUTOFF)
    # Four independent wheels: the pooled variance has a quarter of one wheel's variance.
    tol = ar1_variance_tolerance(a, 4 * road.shape[0])
    measured = road.var(axis=0).mean()
    assert abs(measured / exact - 1.0) < tol
    if sample_time == 1.0e-2:
        # At 10 ms the continuous-noise formula is 28 % high; the test must be able to tell.
        approx = continuous_noise_variance(power, GAIN, CUTOFF)
        assert abs(measured / approx - 1.0) > 10 * tol


def test_lag_one_autocorrelation_is_the_exact_pole():
    sample_time, n_ticks = 1.0e-3, 400_000
    road = paper_road(0.1, duration=n_ticks * sample_time, sample_time=sample_time, seed=7)
    a = lag_pole(sample_time, CUTOFF)
    z = road - road.mean(axis=0)
    rho1 = (z[1:] * z[:-1]).sum(axis=0) / (z * z).sum(axis=0)
    # Bartlett: std of the lag-1 estimate of an AR(1) is sqrt((1 - a^2) / N); pooled over 4 wheels.
    assert abs(rho1.mean() - a) < 5.0 * np.sqrt((1.0 - a**2) / (4 * n_ticks))


def test_wheels_are_independent():
    road = paper_road(0.1, duration=200.0, sample_time=1.0e-3, seed=11)
    a = lag_pole(1.0e-3, CUTOFF)
    corr = np.corrcoef(road.T)
    off_diagonal = corr[~np.eye(4, dtype=bool)]
    # Cross-correlation of two independent AR(1) series: std sqrt((1 + a^2) / ((1 - a^2) N)).
    assert np.all(np.abs(off_diagonal) < 5.0 * np.sqrt((1.0 + a**2) / ((1.0 - a**2) * road.shape[0])))


def test_first_sample_has_the_stationary_variance():
    seeds = range(2000)
    power, sample_time = 1.0, 1.0e-3
    roads = paper_roads([power] * len(seeds), seeds, duration=0.01, sample_time=sample_time)
    exact = held_noise_variance(power, sample_time, GAIN, CUTOFF)
    for k in (0, 1, 10):
        samples = roads[:, k, :].ravel()
        # Sample variance of M independent Gaussians: relative std sqrt(2 / M).
        assert abs(np.mean(samples**2) / exact - 1.0) < 5.0 * np.sqrt(2.0 / samples.size)


def test_same_seed_same_road_bit_for_bit_and_documented_stream():
    power, sample_time, duration, seed = 0.02, 1.0e-3, 0.2, 5
    road = paper_road(power, duration, sample_time, GAIN, CUTOFF, seed)
    assert not np.array_equal(road, paper_road(power, duration, sample_time, GAIN, CUTOFF, seed + 1))

    # The construction the module docstring promises, written out as a plain loop.
    a = lag_pole(sample_time, CUTOFF)
    n = road.shape[0] - 1
    expected = np.empty_like(road)
    for i, child in enumerate(np.random.SeedSequence(seed).spawn(4)):
        e = np.random.default_rng(child).standard_normal(n + 1)
        z = np.sqrt(held_noise_variance(power, sample_time, GAIN, CUTOFF)) * e[0]
        expected[0, i] = z
        for k in range(n):
            z = a * z + (1.0 - a) * GAIN * (np.sqrt(power / sample_time) * e[k + 1])
            expected[k + 1, i] = z
    # Bit for bit: the generator's recursion does the same two roundings per step as this loop.
    assert np.array_equal(road, expected)


def test_batch_roads_are_scipy_lfilter_bit_for_bit():
    """The recursion the generator runs in numpy (not to import scipy.signal in the road node)
    gives what scipy.signal.lfilter of the same drive gives, which made these roads before."""
    from scipy.signal import lfilter
    powers, seeds, duration, sample_time = [1.0e-2, 1.0, 0.0], [2, 7, 4], 2.0, 2.0e-3
    roads = paper_roads(powers, seeds, duration, sample_time, GAIN, CUTOFF)
    a, n = lag_pole(sample_time, CUTOFF), roads.shape[1] - 1
    for b, (power, seed) in enumerate(zip(powers, seeds)):
        e = np.array([np.random.default_rng(c).standard_normal(n + 1) for c in np.random.SeedSequence(seed).spawn(4)])
        z0 = np.sqrt(held_noise_variance(power, sample_time, GAIN, CUTOFF)) * e[:, 0]
        drive = (1.0 - a) * GAIN * (np.sqrt(power / sample_time) * e[:, 1:])
        rest, _ = lfilter([1.0], [1.0, -a], drive, axis=-1, zi=(a * z0)[:, None])
        assert np.array_equal(roads[b], np.column_stack([z0, rest]).T)


def test_batch_rows_equal_single_calls_bit_for_bit():
    powers = [1.0e-4, 1.0e-2, 1.0, 1.0e-2, 0.0]
    seeds = [3, 3, 9, 12, 1]
    batch = paper_roads(powers, seeds, duration=0.3, sample_time=1.0e-3, gain=2.0e-3, cutoff_hz=25.0)
    assert batch.shape == (5, 301, 4)
    for b, (power, seed) in enumerate(zip(powers, seeds)):
        single = paper_road(power, 0.3, 1.0e-3, gain=2.0e-3, cutoff_hz=25.0, seed=seed)
        assert np.array_equal(batch[b], single)
    # Same seed, different power: the same realisation scaled by sqrt(P).
    np.testing.assert_allclose(batch[1], 10.0 * batch[0], rtol=1e-12)
    assert np.all(batch[4] == 0.0)


@pytest.mark.parametrize("kwargs", [dict(seed=-1), dict(seed=None), dict(seed=1.5), dict(power=-1.0),
                                    dict(cutoff_hz=0.0), dict(sample_time=0.0)])
def test_bad_arguments_raise(kwargs):
    args = dict(power=0.1, duration=0.1, sample_time=1.0e-3, seed=1) | kwargs
    with pytest.raises(ValueError):
        paper_road(**args)

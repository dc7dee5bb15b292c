"""ISO 8608 roads: PSD against the class line, wheelbase delay, left/right coherence."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import coherence, welch

from road_generator import class_level, displacement_psd, iso8608_road, track_coherence

CORNER_X = [1.0, 1.0, -1.4, -1.4]  # fr, fl, rl, rr [m], Table 1
CORNER_Y = [-0.6, 0.8, 0.8, -0.6]
TRACK_WIDTH = 1.4  # |y_fl - y_fr| [m]
SPEED = 20.0  # [m/s]
TICK = 1.0e-3  # [s]
STEP = SPEED * TICK  # road length per sample [m]
COHERENCE_LENGTH = 5.0  # L_c [m]


def long_road(iso_class, seed):
    """100 s at 20 m/s: 2 km of road, 100001 samples per wheel."""
    return iso8608_road(iso_class, SPEED, 100.0, TICK, CORNER_X, CORNER_Y, COHERENCE_LENGTH, seed=seed)


def test_class_levels():
    assert class_level("A") == pytest.approx(16e-6)
    assert class_level("B") == pytest.approx(64e-6)
    assert class_level("c") == pytest.approx(256e-6)
    assert class_level("H") == pytest.approx(16e-6 * 4**7)
    assert displacement_psd(0.2, "A") == pytest.approx(4e-6)
    for bad in ("I", "", "AB", 3, None):
        with pytest.raises(ValueError, match="iso_class"):
            class_level(bad)


@pytest.mark.parametrize("iso_class, seed", [("A", 3), ("C", 8), ("E", 21)])
def test_welch_psd_follows_the_class_line(iso_class, seed):
    road = long_road(iso_class, seed)
    n, psd = welch(road[:, :2], fs=1.0 / STEP, nperseg=8192, axis=0)  # n [cycles/m], one-sided
    psd = psd.mean(axis=1)  # right and left tracks
    mid = (n >= 0.1) & (n < 5.0)
    # Log-log slope of ISO 8608's unevenness w = 2; over 30 seeds its spread was 0.01.
    slope = np.polyfit(np.log(n[mid]), np.log(psd[mid]), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.05)
    # Band averages of PSD / class line; over 30 seeds the lowest band spread 7.5 %, so 0.3 is
    # 4 sigma there, and a neighbouring class (a factor 4 off) fails every band.
    edges = np.logspace(-1, np.log10(5.0), 7)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (n >= lo) & (n < hi)
        ratio = np.mean(psd[band] / displacement_psd(n[band], iso_class))
        assert abs(ratio - 1.0) < 0.3, (lo, hi, ratio)


def test_outside_the_band_there_is_no_power():
    road = iso8608_road("D", SPEED, 50.0, TICK, CORNER_X, CORNER_Y, seed=2, band=(0.05, 2.0))
    n, psd = welch(road[:, 0], fs=1.0 / STEP, nperseg=4096)
    inside = psd[(n > 0.2) & (n < 1.5)].mean()
    assert psd[(n > 5.0)].max() < 1e-6 * inside


def test_rear_wheels_follow_their_own_side_one_wheelbase_later():
    road = iso8608_road("C", SPEED, 5.0, TICK, CORNER_X, CORNER_Y, seed=1)
    delay = round((CORNER_X[0] - CORNER_X[3]) / SPEED / TICK)  # 2.4 m / 20 m/s = 120 ticks
    scale = road.std()
    # rr follows fr, rl follows fl: the same sinusoids, evaluated one wheelbase back.
    np.testing.assert_allclose(road[delay:, 3], road[:-delay, 0], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(road[delay:, 2], road[:-delay, 1], rtol=0, atol=1e-12 * scale)
    # ...and not the other side, nor without delay.
    assert np.abs(road[delay:, 3] - road[:-delay, 1]).max() > 0.1 * scale
    assert np.abs(road[:, 3] - road[:, 0]).max() > 0.1 * scale


def test_rear_delay_scales_with_speed_and_wheelbase():
    corner_x = [1.5, 1.5, -1.5, -1.5]  # 3 m wheelbase
    road = iso8608_road("B", 10.0, 3.0, TICK, corner_x, CORNER_Y, seed=6)
    delay = 300  # 3 m / 10 m/s
    np.testing.assert_allclose(road[delay:, 3], road[:-delay, 0], rtol=0, atol=1e-12 * road.std())
    assert np.abs(road[delay + 10:, 3] - road[:-delay - 10, 0]).max() > 0.1 * road.std()


def test_left_right_coherence_high_at_long_wavelengths_low_at_short():
    road = long_road("C", 5)
    right, left = road[:, 0], road[:, 1]
    n, msc = coherence(right, left, fs=1.0 / STEP, nperseg=8192)
    model = track_coherence(n, TRACK_WIDTH, COHERENCE_LENGTH) ** 2  # magnitude-squared
    long_waves = (n >= 0.02) & (n < 0.05)  # 50 .. 20 m
    short_waves = (n >= 1.0) & (n < 3.0)  # 1 .. 0.33 m
    # Over 30 seeds the long-wave band average scattered by 0.033 around the model.
    assert msc[long_waves].mean() == pytest.approx(model[long_waves].mean(), abs=0.15)
    # The model is ~0 here; a Welch MSC estimate is biased up by about 1 / (segments) ~ 0.05.
    assert msc[short_waves].mean() < 0.15
    assert msc[long_waves].mean() > msc[short_waves].mean() + 0.5

    # Pointwise correlation: between 0 and 1, near the PSD-weighted coherence of the band.
    rho = np.corrcoef(right, left)[0, 1]
    expected = (quad(lambda f: track_coherence(f, TRACK_WIDTH, COHERENCE_LENGTH) / f**2, 0.01, 10.0, limit=200)[0]
                / quad(lambda f: f**-2.0, 0.01, 10.0, limit=200)[0])
    assert 0.0 < rho < 1.0
    # 30 seeds: mean 0.882, std 0.013 around the expected 0.889.
    assert rho == pytest.approx(expected, abs=0.06)


def test_coherence_model_shape():
    n = np.array([1e-3, 0.1, 1.0, 10.0])
    gamma = track_coherence(n, TRACK_WIDTH, COHERENCE_LENGTH)
    assert np.all(np.diff(gamma) < 0) and gamma[0] > 0.99 and gamma[-1] < 1e-6
    # A longer coherence length keeps the tracks alike to shorter wavelengths.
    assert track_coherence(1.0, TRACK_WIDTH, 50.0) > track_coherence(1.0, TRACK_WIDTH, 5.0)


def test_determinism_and_class_scaling():
    a = iso8608_road("A", SPEED, 2.0, TICK, CORNER_X, CORNER_Y, seed=12)
    assert a.shape == (2001, 4)
    assert np.array_equal(a, iso8608_road("A", SPEED, 2.0, TICK, CORNER_X, CORNER_Y, seed=12))
    assert not np.array_equal(a, iso8608_road("A", SPEED, 2.0, TICK, CORNER_X, CORNER_Y, seed=13))
    # Same seed, class C: the same realisation with sqrt(4^2) = 4 times the height.
    c = iso8608_road("C", SPEED, 2.0, TICK, CORNER_X, CORNER_Y, seed=12)
    np.testing.assert_allclose(c, 4.0 * a, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("kwargs", [dict(speed=0.0), dict(iso_class="Z"), dict(seed=-3),
                                    dict(coherence_length=0.0), dict(band=(1.0, 0.5)),
                                    dict(corner_x=[1.0, 1.0, 1.4, -1.4]), dict(corner_y=[0.8, -0.6, 0.8, -0.6])])
def test_bad_arguments_raise(kwargs):
    args = dict(iso_class="C", speed=SPEED, duration=1.0, sample_time=TICK, corner_x=CORNER_X,
                corner_y=CORNER_Y, seed=1) | kwargs
    with pytest.raises(ValueError):
        iso8608_road(**args)

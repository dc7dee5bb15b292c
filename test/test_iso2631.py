"""ISO 2631-1 Wk weighting: analog magnitude and digital filter against the standard's Table 3."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import signal as sps

from metrics.iso2631 import wk_filter, wk_magnitude, wk_rms, wk_sos

FS = 1000.0  # the bench's control rate

# ISO 2631-1:1997 Table 3, Wk column (published factor / 1000) at nominal band frequencies.
TABLE_3 = [(1.0, 0.482), (6.3, 1.054), (31.5, 0.405)]
TABLE_3_EDGES = [(0.4, 0.352), (100.0, 0.0887)]


def _steady_gain(freq_hz, fs=FS, duration_s=30.0, settle_s=10.0):
    """Amplitude ratio of wk_filter on a unit sine, by least squares on the settled part."""
    t = np.arange(int(duration_s * fs)) / fs
    y = wk_filter(np.sin(2.0 * math.pi * freq_hz * t), fs)
    keep = t >= settle_s
    basis = np.column_stack([np.sin(2.0 * math.pi * freq_hz * t[keep]),
                             np.cos(2.0 * math.pi * freq_hz * t[keep])])
    coef, *_ = np.linalg.lstsq(basis, y[keep], rcond=None)
    return float(np.hypot(*coef))


@pytest.mark.parametrize("freq_hz, published", TABLE_3 + TABLE_3_EDGES)
def test_analog_magnitude_matches_table_3(freq_hz, published):
    assert wk_magnitude(freq_hz) == pytest.approx(published, rel=0.02)
    # Three digits of the table are reproduced, not only the 2% band.
    assert abs(wk_magnitude(freq_hz) - published) < 0.0006 + 0.0005 * published


@pytest.mark.parametrize("freq_hz, published", TABLE_3)
def test_digital_filter_steady_state_matches_table_3(freq_hz, published):
    assert _steady_gain(freq_hz) == pytest.approx(published, rel=0.02)


def test_digital_matches_analog_over_the_band():
    f = np.geomspace(0.1, 80.0, 300)
    _, h = sps.sosfreqz(wk_sos(FS), worN=f, fs=FS)
    ratio = np.abs(h) / wk_magnitude(f)
    assert np.all(np.abs(ratio[f <= 40.0] - 1.0) < 0.005)
    assert np.all(np.abs(ratio - 1.0) < 0.02)


def test_prewarped_sections_are_exact_at_their_frequencies():
    # The band-limit low-pass is pre-warped at f2: there H_l's phase is exactly -90 degrees
    # whatever the sampling, which the unwarped bilinear transform would miss by ~3.4% in f.
    sos_lowpass = wk_sos(FS)[1]
    _, h = sps.sosfreqz(sos_lowpass[None, :], worN=[100.0], fs=FS)
    assert np.angle(h[0]) == pytest.approx(-math.pi / 2.0, abs=1e-9)
    assert abs(h[0]) == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-9)


def test_dc_is_removed():
    # A constant acceleration (e.g. an uncompensated g) carries no weighted vibration.
    t = np.arange(int(20.0 * FS)) / FS
    assert wk_rms(np.full_like(t, 9.81), FS, skip_s=15.0) < 1e-6


def test_wk_rms_of_a_sine_is_weighted_amplitude_over_sqrt2():
    amplitude, f = 2.0, 6.3
    t = np.arange(int(20.0 * FS)) / FS
    expected = amplitude * float(wk_magnitude(f)) / math.sqrt(2.0)
    assert wk_rms(amplitude * np.sin(2.0 * math.pi * f * t), FS, skip_s=10.0) == pytest.approx(expected, rel=2e-3)


def test_low_sample_rate_is_refused():
    with pytest.raises(ValueError, match="200 Hz"):
        wk_filter(np.zeros(10), 100.0)


def test_skip_longer_than_signal_is_refused():
    with pytest.raises(ValueError, match="no samples"):
        wk_rms(np.zeros(100), FS, skip_s=1.0)


@pytest.mark.parametrize("fs", [250.0, FS, 4000.0])
def test_filter_is_scipy_sosfilt_bit_for_bit(fs):
    # the compiled cascade stands in for scipy.signal.sosfilt so that the Wk of every run keeps its last bit
    rng = np.random.default_rng(int(fs))
    for n in (1, 3, 20_000):
        x = rng.standard_normal(n) * 10.0 ** rng.uniform(-4.0, 2.0)
        assert np.array_equal(wk_filter(x, fs), sps.sosfilt(wk_sos(fs), x))
    strided = rng.standard_normal(2_000)[::3]
    assert np.array_equal(wk_filter(strided, fs), sps.sosfilt(wk_sos(fs), strided))


def test_weighting_and_the_cli_leave_scipy_signal_unimported():
    # scipy.signal pulls in scipy.stats, which no sweep worker or command needs at its start
    code = ("import sys, numpy as np; import suspension_sil.commands; from metrics.iso2631 import wk_rms; "
            "wk_rms(np.ones(500), 1000.0); assert 'scipy.signal' not in sys.modules, 'scipy.signal imported'")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)

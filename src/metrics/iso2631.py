"""ISO 2631-1:1997 frequency weighting Wk (vertical whole-body vibration), Annex A.

The weighting is the product of four analog sections, with p = j 2 pi f and omega_i = 2 pi f_i:

    H_h = 1 / (1 + sqrt(2) omega1/p + (omega1/p)^2)                      band limit, high-pass
    H_l = 1 / (1 + sqrt(2) p/omega2 + (p/omega2)^2)                      band limit, low-pass
    H_t = (1 + p/omega3) / (1 + p/(Q4 omega4) + (p/omega4)^2)           acceleration-velocity
    H_s = (1 + p/(Q5 omega5) + (p/omega5)^2) / (1 + p/(Q6 omega6) + (p/omega6)^2) (omega5/omega6)^2
                                                                         upward step

with f1 = 0.4 Hz, f2 = 100 Hz (Q1 = Q2 = 1/sqrt(2)), f3 = f4 = 12.5 Hz, Q4 = 0.63, f5 = 2.37 Hz,
Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91. The factor (omega5/omega6)^2 sets the step's gain to 1/2 below
f5 and 1 above f6; it is what brings |Wk| to the standard's 0.482 at 1 Hz.

The digital filter maps each section by the bilinear transform pre-warped at that section's own
frequency (H_s at sqrt(f5 f6)), the method of Rimell & Mansfield (2007, Industrial Health 45,
512-519) for weighting filters. Every section frequency must lie below Nyquist, so the sample rate
must exceed 2 f2 = 200 Hz. At the bench's 1 kHz control rate the digital magnitude stays within
0.4% of the analog one up to 40 Hz, 1.4% at 80 Hz and 3.3% at 100 Hz, where the sections tuned to
low frequencies feel the warping of the frequency axis (checked in test/test_iso2631.py).
"""

import math

import numpy as np

# Annex A, Table A.1, row Wk. Named here once; nothing else in the project repeats them.
F1_HZ = 0.4
F2_HZ = 100.0
Q_BAND = 1.0 / math.sqrt(2.0)
F3_HZ = 12.5
F4_HZ = 12.5
Q4 = 0.63
F5_HZ = 2.37
Q5 = 0.91
F6_HZ = 3.35
Q6 = 0.91


def _sections():
    """Analog sections as (numerator, denominator, pre-warp frequency [Hz]).

    Polynomials are in descending powers of s [rad/s], both of degree 2, so each section is one
    biquad after the bilinear transform.
    """
    w1, w2, w3, w4, w5, w6 = (2.0 * math.pi * f for f in (F1_HZ, F2_HZ, F3_HZ, F4_HZ, F5_HZ, F6_HZ))
    step_gain = (w5 / w6) ** 2
    return (
        ((1.0, 0.0, 0.0), (1.0, w1 / Q_BAND, w1 * w1), F1_HZ),
        ((0.0, 0.0, 1.0), (1.0 / (w2 * w2), 1.0 / (Q_BAND * w2), 1.0), F2_HZ),
        ((0.0, 1.0 / w3, 1.0), (1.0 / (w4 * w4), 1.0 / (Q4 * w4), 1.0), F4_HZ),
        (tuple(step_gain * c for c in (1.0 / (w5 * w5), 1.0 / (Q5 * w5), 1.0)),
         (1.0 / (w6 * w6), 1.0 / (Q6 * w6), 1.0), math.sqrt(F5_HZ * F6_HZ)),
    )


def wk_response(freq_hz):
    """Complex analog Wk response H_h H_l H_t H_s at `freq_hz` [Hz] (scalar or array, any shape)."""
    s = 2j * math.pi * np.asarray(freq_hz, dtype=float)
    h = np.ones_like(s)
    for num, den, _ in _sections():
        h = h * np.polyval(num, s) / np.polyval(den, s)
    return h


def wk_magnitude(freq_hz):
    """Analog |Wk| [-] at `freq_hz` [Hz]; ISO 2631-1 Table 3 gives 0.482 at 1 Hz, 1.054 at 6.3 Hz."""
    return np.abs(wk_response(freq_hz))


def _bilinear_biquad(num, den, prewarp_hz, sample_rate_hz):
    """One second-order analog section -> one SOS row [b0 b1 b2 1 a1 a2].

    s = K (1 - z^-1) / (1 + z^-1) with K = omega_c / tan(omega_c T / 2), so the digital response
    at the pre-warp frequency equals the analog one exactly.
    """
    wc = 2.0 * math.pi * prewarp_hz
    k = wc / math.tan(wc / (2.0 * sample_rate_hz))
    basis = np.array([[1.0, -2.0, 1.0], [1.0, 0.0, -1.0], [1.0, 2.0, 1.0]])  # (1-z)^2, (1-z)(1+z), (1+z)^2
    scale = np.array([k * k, k, 1.0])
    b = (np.asarray(num) * scale) @ basis
    a = (np.asarray(den) * scale) @ basis
    return np.concatenate([b / a[0], a / a[0]])


def wk_sos(sample_rate_hz):
    """Digital Wk as second-order sections, shape (4, 6), rows [b0 b1 b2 1 a1 a2] (the layout of
    `scipy.signal.sosfilt`).

    Raises ValueError unless sample_rate_hz > 2 f2 = 200 Hz (the band limit must lie below Nyquist).
    """
    fs = float(sample_rate_hz)
    if not fs > 2.0 * F2_HZ:
        raise ValueError(f"Wk needs a sample rate above {2.0 * F2_HZ:g} Hz (f2 = {F2_HZ:g} Hz "
                         f"below Nyquist); got {fs:g} Hz")
    return np.array([_bilinear_biquad(n, d, f, fs) for n, d, f in _sections()])


def wk_filter(signal, sample_rate_hz):
    """Wk-weighted acceleration a_w [m/s^2], shape (n,), from acceleration `signal` [m/s^2], (n,).

    Causal filtering from rest, as a recorder would do; the 0.4 Hz high-pass settles in about
    2 s (time constant 1/(zeta omega1) = 0.56 s), so skip a settling window before taking RMS.
    """
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"signal must be 1-D, got shape {x.shape}")
    from .biquads import sosfilt  # at use: importing the metrics loads no compiler
    return sosfilt(wk_sos(sample_rate_hz), x)


def wk_rms(signal, sample_rate_hz, skip_s=0.0):
    """Weighted RMS acceleration a_w [m/s^2] (ISO 2631-1 eq. 1) of `signal` [m/s^2], (n,).

    The whole signal is filtered, then the first `skip_s` seconds [s] are left out of the RMS
    (samples at t_i = i / sample_rate_hz >= skip_s are kept) so the filter's start-up transient
    can be excluded.
    """
    a_w = wk_filter(signal, sample_rate_hz)
    start = int(math.ceil(skip_s * float(sample_rate_hz) - 1e-9))
    if skip_s < 0.0 or start >= a_w.size:
        raise ValueError(f"skip_s = {skip_s} s leaves no samples of a {a_w.size}-sample signal")
    return float(np.sqrt(np.mean(a_w[start:] ** 2)))

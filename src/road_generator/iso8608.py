"""ISO 8608 random roads, classes A to H, driven at a constant speed.

Displacement PSD (one-sided, per track), spatial frequency n [cycles/m]:

    Gd(n) = Gd(n0) (n / n0)^-2,   n0 = 0.1 cycles/m,   Gd(n0) = 16e-6 m^3 * 4^class_index

(A 16e-6, B 64e-6, C 256e-6, ... H 16e-6 * 4^7: the geometric mean of each class), kept on a
band of spatial frequencies (default 0.01 .. 10 cycles/m, i.e. wavelengths 100 m .. 0.1 m) and
zero outside it.

Generation: two tracks (right, left) are each a sum of sinusoids on the frequency grid
n_j = j / L_grid with complex Gaussian amplitudes C_j, E|C_j|^2 = 2 Gd(n_j) dn (a stationary
Gaussian road, FFT-synthesised). Each wheel samples its track exactly at its own road position
s_i(t_k) = V t_k + (x_i - x_front): one inverse real FFT per wheel with the sinusoids' phases
shifted by the wheel's offset, so there is no interpolation and a rear wheel sees precisely the
front wheel's track of its side, (x_front - x_rear) / V later. L_grid = N V t_c with N the
next fast FFT length >= n + 1 + wheelbase / (V t_c): the profile repeats every L_grid metres,
and that padding keeps the stretch the rear wheels see at t < wheelbase / V apart from the
stretch the front wheels see during the run.

Left/right coherence [reconstructed; documented choice]: the left track's amplitudes are
C_L = gamma C_R + sqrt(1 - gamma^2) D with D independent, so gamma(n) is the (real, zero-phase)
coherence function of the two tracks (magnitude-squared coherence gamma^2), with

    gamma(n) = exp(-B / l(n)),   l(n) = L_c n0 / n,

B the track width |y_fl - y_fr| and L_c = track_coherence_length: each wavelength lambda = 1/n
decorrelates across the road over a length l proportional to it, and L_c is that length at
ISO 8608's reference wavelength 1/n0 = 10 m. gamma -> 1 for wavelengths long against the track
width, -> 0 for short ones (gamma = 0.5 at n ~ 0.25 cycles/m for B = 1.4 m, L_c = 5 m). This is
an exponential fit of the shape measured on real roads, not the isotropic-surface model.

Determinism: seed -> numpy.random.SeedSequence(seed) -> spawn(2) -> default_rng (PCG64):
child 0 draws the right track's amplitudes, child 1 the independent part D of the left one
(real parts then imaginary parts, increasing n_j). One seed gives one road bit for bit for
given class, speed, duration, sample time, geometry and band; the realisation changes when any
of those change (the frequency grid depends on the road length).
"""

import numpy as np
from scipy.fft import irfft, next_fast_len

from ._common import TRACK_OF_CORNER, check_seed, corner_geometry, road_offsets, tick_count

ISO_CLASSES = "ABCDEFGH"
REFERENCE_FREQUENCY = 0.1  # n0 [cycles/m]
CLASS_A_LEVEL = 16.0e-6  # Gd(n0) [m^3], geometric mean of class A
DEFAULT_BAND = (0.01, 10.0)  # [cycles/m]


def class_level(iso_class):
    """Gd(n0) [m^3] of ISO 8608 class 'A'..'H' (class geometric mean)."""
    if not isinstance(iso_class, str) or iso_class.upper() not in ISO_CLASSES or len(iso_class) != 1:
        raise ValueError(f"iso_class must be one of {', '.join(ISO_CLASSES)}, got {iso_class!r}")
    return CLASS_A_LEVEL * 4.0 ** ISO_CLASSES.index(iso_class.upper())


def displacement_psd(n, iso_class):
    """One-sided displacement PSD Gd(n) [m^3] at spatial frequency n [cycles/m], unbounded band."""
    n = np.asarray(n, dtype=float)
    return class_level(iso_class) * (n / REFERENCE_FREQUENCY) ** -2.0


def track_coherence(n, track_width, coherence_length):
    """Coherence gamma(n) = exp(-B n / (L_c n0)) of the left and right tracks (see module doc)."""
    if not np.isfinite(coherence_length) or coherence_length <= 0.0:
        raise ValueError(f"track_coherence_length must be positive, got {coherence_length!r}")
    n = np.asarray(n, dtype=float)
    return np.exp(-track_width * n / (coherence_length * REFERENCE_FREQUENCY))


def iso8608_road(iso_class, speed, duration, sample_time, corner_x, corner_y,
                 coherence_length=5.0, seed=1, band=DEFAULT_BAND):
    """ISO 8608 road z_r, shape (n + 1, 4) [m] at t_k = k * sample_time, corners fr, fl, rl, rr.

    iso_class 'A'..'H'; speed V [m/s]; duration, sample_time [s]; corner_x, corner_y (4,) [m];
    coherence_length L_c [m]; seed a non-negative int; band (n_low, n_high) [cycles/m], capped
    below the Nyquist frequency 1 / (2 V t_c) of the sampled road.
    """
    level = class_level(iso_class)
    seed = check_seed(seed)
    if not np.isfinite(speed) or speed <= 0.0:
        raise ValueError(f"speed must be positive for an ISO 8608 road, got {speed!r}")
    n_low, n_high = (float(b) for b in band)
    if not 0.0 < n_low < n_high:
        raise ValueError(f"band must be 0 < n_low < n_high cycles/m, got {band!r}")
    x, y = corner_geometry(corner_x, corner_y)
    n_ticks = tick_count(duration, sample_time)
    offsets = road_offsets(x)
    step = speed * sample_time  # road travelled per tick [m]

    # Pad so the profile period exceeds the run plus the wheelbase (see module doc).
    size = next_fast_len(n_ticks + 1 + int(np.ceil(-offsets.min() / step)) + 1, real=True)
    dn = 1.0 / (size * step)
    j = np.arange(size // 2 + 1)
    freq = j * dn
    # j = size/2 is the Nyquist bin, where a sinusoid's phase cannot be represented: leave it out.
    keep = (freq >= n_low) & (freq <= n_high) & (j > 0) & (2 * j < size)
    sigma = np.zeros(j.size)
    sigma[keep] = np.sqrt(level * (freq[keep] / REFERENCE_FREQUENCY) ** -2.0 * dn)

    right_rng, indep_rng = (np.random.default_rng(c) for c in np.random.SeedSequence(seed).spawn(2))
    count = int(keep.sum())

    def amplitudes(rng):
        c = np.zeros(j.size, dtype=complex)
        g = rng.standard_normal(2 * count)
        c[keep] = g[:count] + 1j * g[count:]
        return c * sigma

    right = amplitudes(right_rng)
    gamma = track_coherence(freq, abs(y[1] - y[0]), coherence_length)
    left = gamma * right + np.sqrt(1.0 - gamma**2) * amplitudes(indep_rng)
    tracks = (right, left)

    road = np.empty((n_ticks + 1, 4))
    for i in range(4):
        shifted = tracks[TRACK_OF_CORNER[i]] * np.exp(2j * np.pi * freq * offsets[i])
        # irfft's 1/size and its doubling of bins 1..size/2-1 turn (size/2) C_j into Re sum C_j e^{...}.
        road[:, i] = irfft(shifted * (size / 2.0), n=size)[: n_ticks + 1]
    return road

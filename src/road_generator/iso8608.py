"""ISO 8608 random roads, classes A to H, driven at a constant speed.

Displacement PSD (one-sided, per track), spatial frequency n [cycles/m]:

    Gd(n) = Gd(n0) (n / n0)^-2,   n0 = 0.1 cycles/m,   Gd(n0) = 16e-6 m^3 * 4^class_index

(A 16e-6, B 64e-6, C 256e-6, ... H 16e-6 * 4^7: the geometric mean of each class), kept on a
band of spatial frequencies (default 0.01 .. 10 cycles/m, i.e. wavelengths 100 m .. 0.1 m) and
zero outside it.

Generation: two tracks (right, left), each a sum of independent blocks along the road. Block b
covers road positions b H <= s < b H + 2 H (H = BLOCK_LENGTH rounded up to a whole, FFT-friendly
number of samples V t_c) with a stationary Gaussian profile of period 2 H, a sum of sinusoids on
the grid n_j = j / (2 H) with complex Gaussian amplitudes C_j, E|C_j|^2 = 2 Gd(n_j) dn, weighted
by the window sin(pi (s - b H) / (2 H)). Neighbouring windows overlap by half and their squares
add to 1, so the variance is the same everywhere and the spectrum is that of the class, blurred
by 1 / (2 H) (0.0005 cycles/m, against a band starting at 0.01). Each wheel samples the blocks
exactly at its own road position s_i(t_k) = V t_k + (x_i - x_front) (one inverse real FFT per
wheel and block with the sinusoids' phases shifted by the wheel's position within the block), so
there is no interpolation and a rear wheel sees precisely the front wheel's track of its side,
(x_front - x_rear) / V later. A block's amplitudes depend on the seed and the block's index
alone, so the first T seconds of a road are the same whatever its duration.

Left/right coherence [reconstructed; documented choice]: the left track's amplitudes are
C_L = gamma C_R + sqrt(1 - gamma^2) D with D independent, so gamma(n) is the (real, zero-phase)
coherence function of the two tracks (magnitude-squared coherence gamma^2), with

    gamma(n) = exp(-B / l(n)),   l(n) = L_c n0 / n,

B the track width |y_fl - y_fr| and L_c = track_coherence_length: each wavelength lambda = 1/n
decorrelates across the road over a length l proportional to it, and L_c is that length at
ISO 8608's reference wavelength 1/n0 = 10 m. gamma -> 1 for wavelengths long against the track
width, -> 0 for short ones (gamma = 0.5 at n ~ 0.25 cycles/m for B = 1.4 m, L_c = 5 m). This is
an exponential fit of the shape measured on real roads, not the isotropic-surface model.

Determinism: block b (b >= -2; block -2 starts two block lengths before the front wheels' start)
draws from numpy.random.SeedSequence(seed, spawn_key=(b + 2,)) -> spawn(2) -> default_rng
(PCG64): child 0 the right track's amplitudes, child 1 the independent part D of the left one
(real parts then imaginary parts, increasing n_j). One seed gives one road bit for bit for given
class, speed, sample time, geometry and band, and a longer run continues a shorter one.
"""

import numpy as np

from ._common import TRACK_OF_CORNER, check_seed, corner_geometry, road_offsets, tick_count

#: road length [m] between the starts of neighbouring synthesis blocks (each spans twice that)
BLOCK_LENGTH = 1000.0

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
    from scipy.fft import irfft, next_fast_len  # at use: a node that makes no road starts faster
    x, y = corner_geometry(corner_x, corner_y)
    n_ticks = tick_count(duration, sample_time)
    step = speed * sample_time  # road travelled per tick [m]
    # wheel positions in ticks of road behind the front wheels' start
    positions = road_offsets(x) / step
    half = next_fast_len(int(np.ceil(BLOCK_LENGTH / step)), real=True)  # samples from block to block
    size = 2 * half  # samples in a block: one period of its sinusoids
    if -positions.min() >= half:
        raise ValueError(f"the wheelbase {-road_offsets(x).min()} m must be shorter than a block, {half * step} m")

    dn = 1.0 / (size * step)
    j = np.arange(size // 2 + 1)
    freq = j * dn
    # j = size/2 is the Nyquist bin, where a sinusoid's phase cannot be represented: leave it out.
    keep = (freq >= n_low) & (freq <= n_high) & (j > 0) & (2 * j < size)
    sigma = np.zeros(j.size)
    sigma[keep] = np.sqrt(level * (freq[keep] / REFERENCE_FREQUENCY) ** -2.0 * dn)
    gamma = track_coherence(freq, abs(y[1] - y[0]), coherence_length)
    count = int(keep.sum())

    def amplitudes(rng):
        c = np.zeros(j.size, dtype=complex)
        g = rng.standard_normal(2 * count)
        c[keep] = g[:count] + 1j * g[count:]
        return c * sigma

    road = np.zeros((n_ticks + 1, 4))
    ticks = np.arange(size)
    for b in range(-2, int(np.floor((n_ticks + positions.max()) / half)) + 1):
        right_rng, indep_rng = (np.random.default_rng(c)
                                for c in np.random.SeedSequence(seed, spawn_key=(b + 2,)).spawn(2))
        right = amplitudes(right_rng)
        left = gamma * right + np.sqrt(1.0 - gamma**2) * amplitudes(indep_rng)
        tracks = (right, left)
        for i in range(4):
            # tick k puts wheel i at k + positions[i] - b half samples into the block
            first = int(np.ceil(b * half - positions[i]))
            phase = first + positions[i] - b * half  # in [0, 1): the wheel's position between samples
            lo, hi = max(first, 0), min(first + size, n_ticks + 1)
            if lo >= hi:
                continue
            shifted = tracks[TRACK_OF_CORNER[i]] * np.exp(2j * np.pi * freq * phase * step)
            # irfft's 1/size and its doubling of bins 1..size/2-1 turn (size/2) C_j into Re sum C_j e^{...}.
            profile = irfft(shifted * (size / 2.0), n=size)[lo - first:hi - first]
            road[lo:hi, i] += np.sin(np.pi * (ticks[lo - first:hi - first] + phase) / size) * profile
    return road

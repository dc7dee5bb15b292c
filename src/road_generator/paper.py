"""The paper's road (Veselov & Sinicyn 2021, eq. 29; docs/model.md "Road (eq. 29)").

Each wheel i gets an independent first-order lag of band-limited white noise:

    T z_r' + z_r = k_road xi,        T = 1 / (2 pi f)

with ``xi`` the output of Simulink's Band-Limited White Noise block: Gaussian samples held for
the sample time t_c, variance P / t_c, where P is the "noise power" the paper plots (the height
of a two-sided PSD). For a held input the lag is discretised exactly,

    z_{k+1} = a z_k + (1 - a) k_road xi_k,    a = exp(-t_c / T),

so at the ticks the road is an AR(1) sequence with the stationary variance of
``held_noise_variance`` (not the continuous-noise value k_road^2 pi f P, which it approaches
only for t_c << T). The first sample is drawn from that stationary distribution, so the road
has no start-up transient.

Determinism: seed -> numpy.random.SeedSequence(seed) -> spawn(4), one child per corner in the
order fr, fl, rl, rr -> numpy.random.default_rng(child) (PCG64). Each corner draws n + 1
standard normals in one call: the first sets z_0, the next n are xi_0 .. xi_{n-1}. One
(seed, power, duration, sample_time, gain, cutoff_hz) gives one road, bit for bit, alone or
inside a batch (the numbers depend on the pinned numpy version), and a longer road continues a
shorter one: the normals are drawn one after the other and the filter is causal.
"""

import numpy as np

from ._common import check_seed, tick_count


def lag_pole(sample_time, cutoff_hz):
    """a = exp(-t_c / T) with T = 1 / (2 pi f): the exact one-tick decay of eq. 29's lag."""
    if not np.isfinite(cutoff_hz) or cutoff_hz <= 0.0:
        raise ValueError(f"cutoff_hz must be positive, got {cutoff_hz!r}")
    if not np.isfinite(sample_time) or sample_time <= 0.0:
        raise ValueError(f"sample_time must be positive, got {sample_time!r}")
    return float(np.exp(-sample_time * 2.0 * np.pi * cutoff_hz))


def held_noise_variance(power, sample_time, gain, cutoff_hz):
    """Exact stationary variance of z_r [m^2] at the ticks: k_road^2 P (1 - a) / (t_c (1 + a)).

    power P [W, two-sided PSD height of xi], sample_time t_c [s], gain k_road [m], cutoff_hz f [Hz].
    """
    a = lag_pole(sample_time, cutoff_hz)
    return gain**2 * power * (1.0 - a) / (sample_time * (1.0 + a))


def paper_roads(powers, seeds, duration, sample_time, gain=1.0e-3, cutoff_hz=30.0):
    """Many paper roads at once, shape (B, n + 1, 4) [m]; row b uses powers[b] and seeds[b].

    Row b equals ``paper_road(powers[b], ..., seed=seeds[b])`` bit for bit. B = len(powers) =
    len(seeds); n = round(duration / sample_time); corners fr, fl, rl, rr.
    """
    powers = np.asarray(powers, dtype=float).reshape(-1)
    seeds = [check_seed(s) for s in np.asarray(seeds, dtype=object).reshape(-1)]
    if len(seeds) != powers.size:
        raise ValueError(f"need one seed per power, got {powers.size} powers and {len(seeds)} seeds")
    if np.any(~np.isfinite(powers)) or np.any(powers < 0.0):
        raise ValueError(f"power P must be finite and non-negative, got {powers.tolist()}")
    if not np.isfinite(gain):
        raise ValueError(f"gain k_road must be finite, got {gain!r}")
    n = tick_count(duration, sample_time)
    a = lag_pole(sample_time, cutoff_hz)

    normals = np.empty((powers.size, 4, n + 1))
    for b, seed in enumerate(seeds):
        for i, child in enumerate(np.random.SeedSequence(seed).spawn(4)):
            normals[b, i] = np.random.default_rng(child).standard_normal(n + 1)

    # Every operation below is elementwise, so a row never depends on the other rows of the batch.
    stationary_std = np.sqrt(held_noise_variance(powers, sample_time, gain, cutoff_hz))[:, None, None]
    noise_std = np.sqrt(powers / sample_time)[:, None, None]
    drive = ((1.0 - a) * gain * (noise_std * normals[..., 1:])).transpose(2, 0, 1)  # (n, B, 4)
    roads = np.empty((n + 1,) + normals.shape[:2])
    z = roads[0] = stationary_std[..., 0] * normals[..., 0]
    # the recursion one tick at a time over the whole batch: the same two roundings per step as
    # scipy.signal.lfilter([1], [1, -a]), which gave these roads before, bit for bit, without
    # importing scipy.signal (about 0.5 s of CPU of the road generator node's start, for a loop of
    # a few microseconds per tick)
    for k in range(n):
        z = roads[k + 1] = a * z + drive[k]
    return np.ascontiguousarray(roads.transpose(1, 0, 2))


def paper_road(power, duration, sample_time, gain=1.0e-3, cutoff_hz=30.0, seed=1):
    """One paper road z_r, shape (n + 1, 4) [m] at t_k = k * sample_time, corners fr, fl, rl, rr.

    power P [W], duration [s], sample_time t_c [s] (the noise hold time, also the tick), gain
    k_road [m], cutoff_hz f [Hz], seed a non-negative int (see the module docstring).
    """
    return paper_roads([power], [seed], duration, sample_time, gain, cutoff_hz)[0]

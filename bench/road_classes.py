"""Which ISO 8608 road each noise power P of the paper road (eq. 29) is, on a preset's road gain.

For P = 1e-4 ... 1 prints the RMS road height (closed form, `held_noise_variance`), its RMS over
the car's band f1 .. f2 (default 0.5 .. 30 Hz) and the ISO 8608 class of the same band RMS at
the preset's `road_generator.speed` V, and the classes whose displacement PSD equals the paper
road's at the body heave and at the wheel-hop frequency. Closed forms, no simulation:

* paper road at the ticks: AR(1) z_{k+1} = a z_k + e_k, e_k of variance (1 - a)^2 k_road^2 P / t_c,
  one-sided PSD G(f) = 2 t_c var(e) / |1 - a exp(-j 2 pi f t_c)|^2;
* ISO 8608 at speed V: G(f) = Gd(n0) n0^2 V / f^2, band variance Gd(n0) n0^2 V (1/f1 - 1/f2);
* a class spans a factor 4 of Gd(n0) around its geometric mean 16e-6 m^3 * 4^index, so the class
  of a level is round(log4(Gd(n0) / 16e-6)) (class A: everything below 32e-6).

    python bench/road_classes.py [--preset paper] [--band 0.5 30] [--body-hz 1.4] [--hop-hz 12]
"""

import argparse

import numpy as np
from _common import preset

from road_generator.iso8608 import ISO_CLASSES, REFERENCE_FREQUENCY, class_level
from road_generator.paper import held_noise_variance, lag_pole

POWERS = (1e-4, 1e-3, 1e-2, 1e-1, 1.0)  # [W] the sweep's decades


def paper_psd(f, power, sample_time, gain, cutoff_hz):
    """One-sided PSD [m^2/Hz] of the paper road at the ticks (AR(1), see the module doc)."""
    a = lag_pole(sample_time, cutoff_hz)
    innovation = (1.0 - a) ** 2 * gain**2 * power / sample_time
    return 2.0 * sample_time * innovation / np.abs(1.0 - a * np.exp(-2j * np.pi * f * sample_time)) ** 2


def iso_class(level):
    """ISO 8608 class letter of a level Gd(n0) [m^3]."""
    return min(ISO_CLASSES, key=lambda c: abs(np.log(level / class_level(c))))  # nearest geometric mean


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--band", nargs=2, type=float, default=(0.5, 30.0), metavar=("F1", "F2"))
    parser.add_argument("--body-hz", type=float, default=1.4, help="body heave frequency [Hz]")
    parser.add_argument("--hop-hz", type=float, default=12.0, help="wheel-hop frequency [Hz]")
    args = parser.parse_args()
    config, _, dt = preset(args.preset)
    rg = config.nodes["road_generator"]
    gain, cutoff, speed = rg["gain"], rg["cutoff_hz"], rg["speed"]
    f1, f2 = args.band
    n0 = REFERENCE_FREQUENCY
    f = np.linspace(f1, f2, 100_001)
    print(f"preset {args.preset}: k_road = {gain:g} m, f = {cutoff:g} Hz, t_c = {dt:g} s, "
          f"ISO at V = {speed:g} m/s, band {f1:g}-{f2:g} Hz")
    print(f"| P [W] | RMS height [mm] | RMS {f1:g}-{f2:g} Hz [mm] | ISO class (band RMS) "
          f"| ISO class (PSD at {args.body_hz:g} / {args.hop_hz:g} Hz) |")
    print("|---|---|---|---|---|")
    for power in POWERS:
        rms = np.sqrt(held_noise_variance(power, dt, gain, cutoff))
        band_var = np.trapezoid(paper_psd(f, power, dt, gain, cutoff), f)
        band_level = band_var / (n0**2 * speed * (1.0 / f1 - 1.0 / f2))
        at = [paper_psd(fx, power, dt, gain, cutoff) * fx**2 / (n0**2 * speed) for fx in (args.body_hz, args.hop_hz)]
        print(f"| {power:g} | {1e3 * rms:.3g} | {1e3 * np.sqrt(band_var):.3g} | {iso_class(band_level)} "
              f"| {iso_class(at[0])} / {iso_class(at[1])} |")
    for cls in ISO_CLASSES[:5]:
        level = class_level(cls)
        print(f"class {cls}: band RMS {1e3 * np.sqrt(level * n0**2 * speed * (1.0 / f1 - 1.0 / f2)):.3g} mm "
              f"(class mean; bounds x/÷ {np.sqrt(2):.3g})")


if __name__ == "__main__":
    main()

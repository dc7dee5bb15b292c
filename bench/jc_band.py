"""Which frequency band dominates Jc: the share of the passive car's heave-acceleration power
below and above a split frequency (default 10 Hz: body modes below, wheel hop above), from a
Welch PSD of a 10 s passive run after the metrics' warm-up, on each preset's paper road at the
default P = 1e-2 and on ISO 8608 class C at the preset's speed.

    python bench/jc_band.py [--split-hz 10] [--power 1e-2] [--seed 1]
"""

import argparse

from _common import preset
from scipy.signal import welch

from road_generator import make_road
from suspension_sil.simulate import run

DURATION = 10.0  # [s]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--split-hz", type=float, default=10.0)
    parser.add_argument("--power", type=float, default=1e-2)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    print(f"| preset | road | heave-acc power below {args.split_hz:g} Hz | above |")
    print("|---|---|---|---|")
    for name in ("paper", "realistic"):
        for kind in ("paper", "iso8608"):
            config, _, dt = preset(name, [f"road_generator.kind={kind}", f"road_generator.power={args.power!r}",
                                          f"road_generator.seed={args.seed}"])
            road = make_road(config.nodes["road_generator"], config.shared, DURATION)[None]
            acc = run(config, "passive", road).traces["heave_acc"][0]
            acc = acc[int(round(config.nodes["metrics"]["warmup"] / dt)):]
            f, psd = welch(acc - acc.mean(), fs=1.0 / dt, nperseg=4096)
            below = psd[f < args.split_hz].sum() / psd.sum()
            road_name = f"paper P = {args.power:g}" if kind == "paper" else "ISO 8608 C"
            print(f"| {name} | {road_name} | {100 * below:.0f} % | {100 * (1 - below):.0f} % |")


if __name__ == "__main__":
    main()

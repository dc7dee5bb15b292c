"""The sliding law's digital implementation against the law as printed (docs/controllers.md
"Digital implementation"): Jc, Ja and Wk of the sliding law at P = 1e-2 (paper road, 3 seeds,
10 s) on both presets, for each combination of `stroke_rate_prediction` (half_period, none) and
`held_command` (exact, continuous) -- half_period + exact is the default, none + continuous the
law as printed -- with the preset's valve and with an ideal one (no dead zone, no hysteresis:
valve.dead_zone_left/right = 0, hysteresis.mu1 = 1, mu2 = 0).

    python bench/printed_law.py
"""

import numpy as np
from _common import seeds_run

POWER = 1e-2  # [W]
SEEDS = (1, 2, 3)
DURATION = 10.0  # [s]
IMPLEMENTATIONS = (("digital (default)", "half_period", "exact"), ("prediction only", "half_period", "continuous"),
                   ("exact hold only", "none", "exact"), ("as printed", "none", "continuous"))
VALVES = (("preset's", []), ("ideal", ["valve.dead_zone_left=0.0", "valve.dead_zone_right=0.0",
                                       "hysteresis.mu1=1.0", "hysteresis.mu2=0.0"]))


def main():
    print(f"sliding, paper road P = {POWER:g}, seeds {list(SEEDS)}, {DURATION:g} s; mean over seeds (min to max)")
    print("| preset | valve | implementation | stroke_rate_prediction | held_command | Jc | Ja | Wk |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ("paper", "realistic"):
        for valve, valve_sets in VALVES:
            for label, prediction, held in IMPLEMENTATIONS:
                sets = valve_sets + [f"strut_controller.stroke_rate_prediction={prediction}",
                                     f"strut_controller.held_command={held}"]
                results = seeds_run(name, sets, "sliding", POWER, SEEDS, DURATION)[0]
                jc = [r["Jc"] for r in results]
                print(f"| {name} | {valve} | {label} | {prediction} | {held} | {np.mean(jc):.3f} "
                      f"({min(jc):.3f} to {max(jc):.3f}) | {np.mean([r['Ja'] for r in results]):.3f} | "
                      f"{np.mean([r['Wk'] for r in results]):.3f} |", flush=True)


if __name__ == "__main__":
    main()

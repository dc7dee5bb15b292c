"""The evidence for each preset's paper-road gain k_road (`road_generator.gain`): how far the
fixed-step plant follows the reference on the top of the sweep (P = 1) as k_road grows, and when
the car starts to separate its oil columns or lift its tyres.

For each preset and gain: 1 s of the paper road at P = 1 (seed 7) with the benches' valve command
sequence, RK4 at the preset's configured `plant.substeps` and at 8 against scipy's Radau (rtol
1e-9, per-state atol) from the same rest state. Prints the RMS road height (closed form,
`held_noise_variance`), the relative RMS error of the body heave acceleration at both substep
counts, the ratio of its RMS to the reference's at the configured count (what Jc sees), and the
share of the run each corner spent cavitating and with its tyre off the road (lowest-highest
corner, configured count).

The rule: the chosen gain is the largest of the scanned round gains on which (and on every smaller
one) the configured integration stays within 1e-2 of the reference and no cylinder cavitates. Beyond it the figures
would be made on a car whose oil columns part and whose fixed-step trajectory no longer follows
the reference (a cavitating strut switches between a stiff and a free column in a step).
The last line names the gain so chosen for each preset.

    python bench/road_gain_accuracy.py [--presets paper realistic] [--gains 5e-5 1e-4 ...] [--duration 1]
"""

import argparse

import numpy as np

from _common import preset, relative_rms_error, rk4_heave_acc, rough_road, valve_commands
from road_generator.paper import held_noise_variance
from suspension_plant import model as m
from suspension_plant.equilibrium import static_state
from suspension_plant.reference import reference_run

GAINS = (5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3)  # [m] the round gains (1-2-5) from the present one up
MAX_ERROR = 1e-2  # relative RMS error of the heave acceleration the chosen gain must stay under
FINE_SUBSTEPS = 8


def shares(seconds, duration):
    """'lowest-highest %' of the corners' times [s] over the run."""
    low, high = 100.0 * seconds.min() / duration, 100.0 * seconds.max() / duration
    return "0" if high == 0.0 else f"{low:.0f}-{high:.0f} %"


def scan(name, gain, duration):
    """One row: (printed cells, whether the gain meets the rule)."""
    config, p, dt = preset(name, [f"road_generator.gain={gain!r}"])
    rg = config.nodes["road_generator"]
    road = rough_road(config, duration)
    n = road.shape[0] - 1
    commands = valve_commands(p, n, dt)
    x0, f0 = static_state(p, road=road[0])
    _, ref = reference_run(p, x0, f0, road, commands, dt)
    expected = ref[1:, m.Y_HEAVE_ACC]
    substeps = config.nodes["plant"]["substeps"]
    acc, plant = rk4_heave_acc(p, x0, f0, road, commands, dt, substeps)
    fine, _ = rk4_heave_acc(p, x0, f0, road, commands, dt, FINE_SUBSTEPS)
    error = relative_rms_error(acc, expected)
    rms = np.sqrt(held_noise_variance(1.0, dt, gain, rg["cutoff_hz"]))
    cavitation, liftoff = plant.cavitation_time[0], plant.liftoff_time[0]
    cells = (f"{gain:g}", f"{1e3 * rms:.2f}", f"{error:.1e}", f"{relative_rms_error(fine, expected):.1e}",
             f"{np.sqrt(np.mean(acc ** 2) / np.mean(expected ** 2)):.3f}",
             shares(cavitation, duration), shares(liftoff, duration))
    return cells, error < MAX_ERROR and not cavitation.any()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--presets", nargs="+", default=("paper", "realistic"))
    parser.add_argument("--gains", nargs="+", type=float, default=GAINS, help="k_road values [m]")
    parser.add_argument("--duration", type=float, default=1.0, help="seconds of road at P = 1")
    args = parser.parse_args()
    chosen = {}
    for name in args.presets:
        substeps = preset(name)[0].nodes["plant"]["substeps"]
        print(f"\npreset {name} (P = 1, {args.duration:g} s, seed 7; configured substeps {substeps})")
        print(f"| k_road [m] | RMS height [mm] | error x{substeps} | error x{FINE_SUBSTEPS} "
              f"| RMS ratio x{substeps} | cavitation | lift-off |")
        print("|---|---|---|---|---|---|---|")
        failed = False
        for gain in sorted(args.gains):
            cells, ok = scan(name, gain, args.duration)
            print("| " + " | ".join(cells) + " |", flush=True)
            failed = failed or not ok
            if not failed:  # the rule holds on this gain and every smaller one
                chosen[name] = gain
    print(f"chosen gains (largest with error < {MAX_ERROR:g} at the configured substeps and no cavitation at P = 1, "
          "on it and every smaller gain): "
          + ", ".join(f"{name} {chosen[name]:g} m" if name in chosen else f"{name} none" for name in args.presets))


if __name__ == "__main__":
    main()

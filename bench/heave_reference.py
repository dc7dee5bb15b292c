"""Absolute against ground-referenced heave for the synergetic body law (option
`body_controller.heave_reference`), with the skyhook baseline beside, on both presets:

* a +100 kg payload step: the plant's body mass raised by 100 kg at t = 0 from the nominal rest,
  the controllers' models keeping the nominal mass (flat road);
* a 5 % climb at the preset's road speed, entered sharply and through a 60 m vertical curve (the
  road-design comfort limit, about 0.3 m/s^2 at 20 m/s).

Prints, per preset, scenario and law, the largest stroke use max |s_c| / s_c,max (the static
stroke included: the paper preset's z_ref = 0 rests corner 1 at 0.44), the bump-stop time summed
over the corners (the strokes ran out when it is not zero) and how far the mean stroke has moved
by the end; draws the strokes' envelope over time (default docs/figures/heave_reference.png).

    python bench/heave_reference.py [--png PATH]
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from _common import preset  # noqa: E402
from road_generator import ramp_road  # noqa: E402
from suspension_controller.closed_loop import closed_loop_equilibrium  # noqa: E402
from suspension_sil.simulate import run  # noqa: E402

DURATION = 6.0  # [s]
PAYLOAD = 100.0  # [kg]
GRADE = 0.05
CLIMB_START = 0.5  # [s] the front wheels reach the foot of the climb
CURVE = 60.0  # [m]
LAWS = (("sliding, absolute heave", "sliding", "absolute"), ("sliding, ground heave", "sliding", "ground"),
        ("skyhook", "skyhook", "absolute"))
SCENARIOS = ("+100 kg payload step", "5 % climb, sharp entry", "5 % climb, 60 m vertical curve")


def scenario_run(name, scenario, controller, reference):
    """The RunResult of one law on one scenario, and the stroke limit."""
    sets = [f"body_controller.heave_reference={reference}"]
    config, _, dt = preset(name, sets)
    start = None
    if scenario.startswith("+"):
        road = np.zeros((1, int(round(DURATION / dt)) + 1, 4))
        x0, f0, _ = closed_loop_equilibrium(config, controller)
        start = (x0[None], f0[None])
        mass = config.shared["vehicle.body_mass"]
        config, _, _ = preset(name, sets + [f"vehicle.body_mass={mass + PAYLOAD}"] + [
            f"{section}.model.vehicle.body_mass={mass}" for section in ("body_controller", "strut_controller")])
    else:
        road = ramp_road(GRADE, config.nodes["road_generator"]["speed"], DURATION, dt,
                         config.shared["vehicle.corner_x"], event_start=CLIMB_START,
                         curve_length=0.0 if "sharp" in scenario else CURVE)[None]
    return run(config, controller, road, start=start), config.shared["strut.stroke_max"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--png", default="docs/figures/heave_reference.png", help="where the figure goes")
    args = parser.parse_args()
    fig, axes = plt.subplots(2, len(SCENARIOS), figsize=(13, 6.5), sharex=True, sharey=True, constrained_layout=True)
    for row, name in enumerate(("paper", "realistic")):
        for col, scenario in enumerate(SCENARIOS):
            ax = axes[row, col]
            for (label, controller, reference), color in zip(LAWS, ("C0", "C1", "C2")):
                result, smax = scenario_run(name, scenario, controller, reference)
                stroke = result.traces["stroke"][0]
                bump = result.counters[0, 1].sum()
                moved = 1e3 * (stroke[-1].mean() - stroke[0].mean())  # from the first tick
                print(f"{name:9s}  {scenario:31s}  {label:24s}  max |s_c|/s_c,max {np.abs(stroke).max() / smax:.2f}  "
                      f"bump-stop time {bump:.3f} s  ran out: {'yes' if bump > 0 else 'no '}  "
                      f"mean stroke moved {moved:+.1f} mm")
                t = np.arange(1, stroke.shape[0] + 1) * result.dt
                ax.plot(t, stroke.max(axis=1) / smax, color=color, label=label)
                ax.plot(t, stroke.min(axis=1) / smax, color=color, ls="--")
            for level, style in ((1.0, "-"), (0.8, ":"), (-0.8, ":"), (-1.0, "-")):
                ax.axhline(level, color="k", lw=0.8, ls=style)
            ax.set_title(f"{name}: {scenario}", fontsize=10)
            ax.set_ylim(-1.3, 1.3)
            if row == 1:
                ax.set_xlabel("t [s]")
            if col == 0:
                ax.set_ylabel("s_c / s_c,max: largest (—), smallest (--)")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    fig.savefig(args.png, dpi=100)
    print(f"figure: {args.png}")


if __name__ == "__main__":
    main()

"""Claim (i) with the boundary-layer switching term: does the sliding law beat passive down to
P = 1e-4 with a switching term whose sampled loop is stable (docs/validation.md)?

The sliding law alone, paper preset, paper road at P = 1e-4 ... 1, 3 seeds, 10 s, for the
switching term off and for settings (K [N/s], Phi [N]) with h (1/T_L + K/Phi) <= 1 (monotone
inside the layer), and the term off with T_L = 1/(1/T_L + K/Phi) of the first of them (the
same loop gain inside the layer, without the switching). Prints per P and setting the mean Jc
(min to max over seeds), Ja and Wk, and what the valve does after the metrics' warm-up, over the
four struts and the seeds: the share of ticks with the command outside the dead zone (applied
flow not 0), how often per second a strut's applied flow reverses sign (the command crosses the
whole dead zone), and the share of the applied flow's power above a quarter of the control rate
(250 Hz: a command flipping every tick puts its power at 500 Hz). The setting K = 2e5,
Phi = 100 N (h (1/T_L + K/Phi) = 2.1) is refused by the law; its line says so. Draws Jc against
P (default docs/figures/paper_switching_Jc.png).

    python bench/switching_claim.py [--settings K:PHI[:T_L] ...] [--png PATH]
"""

import argparse

import numpy as np
from _common import preset, seeds_run

from suspension_controller.closed_loop import SettingRefused
from suspension_sil.plots import ratio_figure

POWERS = (1e-4, 1e-3, 1e-2, 1e-1, 1.0)  # [W]
SEEDS = (1, 2, 3)
DURATION = 10.0  # [s]
# (K [N/s], Phi [N], T_L [s] or None: the preset's); K = 0: off
SETTINGS = ((0.0, 100.0, None), (2e5, 250.0, None), (5e4, 100.0, None), (2e4, 25.0, None), (0.0, 100.0, 1 / 900))
REFUSED = (2e5, 100.0)  # the recipe validation.md documented until 2026-12-24


def valve_activity(active, warmup):
    """(share of ticks with the applied flow not 0, sign reversals of the applied flow per second
    and strut, share of its power above a quarter of the sample rate or NaN if it is 0) over the
    ticks after `warmup` [s] of a RunResult, all seeds and struts."""
    u = active.traces["valve_flow"][:, int(round(warmup / active.dt)):]  # (B, n, 4)
    outside = u != 0.0
    reversals = 0
    for b in range(u.shape[0]):
        for c in range(u.shape[2]):
            signs = np.sign(u[b, outside[b, :, c], c])  # zeros (inside the dead zone) skipped
            reversals += np.count_nonzero(signs[1:] != signs[:-1])
    power = np.abs(np.fft.rfft(u, axis=1)) ** 2
    high = np.fft.rfftfreq(u.shape[1], active.dt) > 0.25 / active.dt
    total = power.sum()
    return (outside.mean(), reversals / (u.shape[0] * u.shape[2] * u.shape[1] * active.dt),
            power[:, high].sum() / total if total > 0.0 else np.nan)


def label(gain, layer, time_constant, period, preset_time_constant):
    own = "" if time_constant is None else f", T_L = {1e3 * time_constant:.3g} ms"
    time_constant = preset_time_constant if time_constant is None else time_constant
    if gain == 0.0:
        return "off" + own
    return (f"K = {gain:g}, Phi = {layer:g} N{own} (h(1/T_L+K/Phi) = "
            f"{period * (1 / time_constant + gain / layer):.2g})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--settings", nargs="+", metavar="K:PHI", help="switching settings to run instead of the "
                        "default ones (K [N/s]:Phi [N]; K = 0: off)")
    parser.add_argument("--png", default="docs/figures/paper_switching_Jc.png", help="where the figure goes "
                        "('' for none)")
    args = parser.parse_args()
    settings = SETTINGS if args.settings is None else [
        tuple(float(x) for x in s.split(":")) + (None,) * (3 - len(s.split(":"))) for s in args.settings]
    config, _, period = preset("paper")
    time_constant = config.nodes["strut_controller"]["time_constant"]
    warmup = config.nodes["metrics"]["warmup"]
    print(f"sliding alone, paper preset, seeds {list(SEEDS)}, {DURATION:g} s; the valve after the {warmup:g} s "
          f"warm-up (dead zone ±{config.shared['valve.dead_zone_right'] * config.shared['valve.max_flow']:.0e} m³/s)")
    print("| P [W] | switching term | Jc (seeds) | Ja | Wk | ticks outside the dead zone | flow reversals /s "
          "| flow power above 250 Hz |")
    print("|---|---|---|---|---|---|---|---|")
    curves = {}
    for gain, layer, own_time_constant in settings:
        name = label(gain, layer, own_time_constant, period, time_constant)
        sets = [f"strut_controller.switching_gain={gain!r}", f"strut_controller.boundary_layer={layer!r}"]
        if own_time_constant is not None:
            sets.append(f"strut_controller.time_constant={own_time_constant!r}")
        jc_seeds = []
        for power in POWERS:
            try:
                results, active, _ = seeds_run("paper", sets, "sliding", power, SEEDS, DURATION)
            except SettingRefused as refusal:
                print(f"| {power:g} | {name} | refused: {refusal} | | | | | |")
                break
            jc = [r["Jc"] for r in results]
            jc_seeds.append(jc)
            share, reversals, high = valve_activity(active, warmup)
            print(f"| {power:g} | {name} | {np.mean(jc):.3f} ({min(jc):.3f} to {max(jc):.3f}) | "
                  f"{np.mean([r['Ja'] for r in results]):.3f} | {np.mean([r['Wk'] for r in results]):.3f} | "
                  f"{100 * share:.1f} % | {reversals:.1f} | "
                  f"{'-' if np.isnan(high) else f'{100 * high:.0f} %'} |", flush=True)
        if len(jc_seeds) == len(POWERS):
            jc_seeds = np.array(jc_seeds).T  # (seeds, powers)
            curves[name] = (jc_seeds.mean(axis=0), jc_seeds)
    if args.settings is None:
        try:
            seeds_run("paper", [f"strut_controller.switching_gain={REFUSED[0]!r}",
                                f"strut_controller.boundary_layer={REFUSED[1]!r}"], "sliding", POWERS[0], SEEDS[:1], 0.1)
            print(f"{label(*REFUSED, None, period, time_constant)}: NOT refused")
        except SettingRefused as refusal:
            print(f"{label(*REFUSED, None, period, time_constant)}: refused: {refusal}")
    if args.png and curves:
        ratio_figure(np.array(POWERS), curves, args.png, "noise power P [W]", "Jc (active / passive)",
                     "sliding alone, paper preset: switching term", overwrite=True)
        print(f"figure: {args.png}")


if __name__ == "__main__":
    main()

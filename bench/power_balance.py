"""The evidence for `strut.transmission`: does the hydraulic power into the cylinders reach the
body and wheels? On each preset and each transmission, 2 s of the paper road at P = 1 on
k_road = 5e-5 m (0.49 mm RMS; on the realistic preset's own 5e-4 m a rear tyre leaves the road,
outside the account) with the benches' valve command sequence (5 % of u_max), the struts' power terms recomputed from
the recorded states (`suspension_plant.energy`, docs/model.md "Power balance").

Prints, per preset and transmission:
* cylinder: RMS of valve − (piston + compression + accumulator) over RMS valve, the continuity of
  eq. 8 (any ratio; what is left is the finite differences' error);
* linkage: RMS of piston − linkage over RMS piston, the power the ratio makes or loses between the
  piston and the body/wheel (0 iff the ratio is dl3/dΔz);
* the run's mean hydraulic power as the metric `mean_hydraulic_power_W` computes it (warm-up 0)
  against the mean power accounted for mechanically (linkage + compression + accumulator), their
  relative difference, and the gross power sum |p_c u| beside.

    python bench/power_balance.py
"""

import numpy as np
from _common import ACCOUNT_GAIN, preset, rough_road, valve_commands

from metrics.comfort import Trace, compute_metrics
from suspension_plant import model as m
from suspension_plant.energy import power_terms, recorded_run
from suspension_plant.equilibrium import static_state
from suspension_plant.plant import Plant

DURATION = 2.0  # [s]


def metric_power(outputs, dt):
    """The metrics' (mean, mean gross) hydraulic power [W] of the run, warm-up 0 (the passive twin
    is the run itself; the tyre and stroke metrics are not read)."""
    y = outputs[1:]
    corners = lambda col: y[:, col:col + 4]  # noqa: E731
    trace = Trace(dt, y[:, m.Y_HEAVE_ACC], y[:, m.Y_ROLL_ACC], y[:, m.Y_PITCH_ACC], corners(m.Y_STROKE),
                  corners(m.Y_TYRE_FORCE), corners(m.Y_CYL_P), corners(m.Y_VALVE_FLOW))
    metrics = compute_metrics(trace, trace, 1.0, np.zeros(4), warmup=0.0)["metrics"]
    return metrics["mean_hydraulic_power_W"], metrics["mean_abs_hydraulic_power_W"]


def main():
    for name in ("paper", "realistic"):
        for transmission in ("paper", "virtual_work"):
            config, p, dt = preset(name, sets=[f"strut.transmission={transmission}"])
            road = rough_road(config, DURATION, gain=ACCOUNT_GAIN)
            commands = valve_commands(p, road.shape[0] - 1, dt)
            x0, f0 = static_state(p, road=road[0])
            plant = Plant(p, x0, f0, road[:1], dt, config.nodes["plant"]["substeps"])
            states, outputs = recorded_run(plant, commands, road)
            terms = power_terms(states, outputs, outputs[1:, m.Y_VALVE_FLOW:m.Y_VALVE_FLOW + 4], p, dt)
            rel = lambda a, b: np.sqrt(np.mean(a ** 2) / np.mean(b ** 2))  # noqa: E731
            cylinder = rel(terms["valve"] - terms["piston"] - terms["compression"] - terms["accumulator"],
                           terms["valve"])
            linkage = rel(terms["piston"] - terms["linkage"], terms["piston"])
            hydraulic, gross = metric_power(outputs, dt)
            mechanical = np.mean(np.sum(terms["linkage"] + terms["compression"] + terms["accumulator"], axis=1))
            print(f"{name} preset, transmission {transmission}: cylinder residual {cylinder:.1e}, linkage residual "
                  f"{linkage:.1e}; mean hydraulic power {hydraulic:.2f} W (metric) against mechanical {mechanical:.2f} W: "
                  f"{(mechanical - hydraulic) / hydraulic:+.1%} (gross {gross:.0f} W)")


if __name__ == "__main__":
    main()

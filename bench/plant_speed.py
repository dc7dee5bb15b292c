"""Real-time factor of the plant stepped tick by tick through the API the plant node uses.

Paper preset, 1 kHz control, 20 s, a given valve command sequence, one scenario. The reference
is scipy's Radau at rtol 1e-9 on the same equations and inputs, timed on the first 0.5 s (20 s
of it would take minutes) and expressed as its own real-time factor.
"""

import time

import numpy as np

from _common import preset, rough_road, valve_commands
from suspension_plant.equilibrium import static_state
from suspension_plant.plant import Plant
from suspension_plant.reference import reference_run

DURATION = 20.0
REFERENCE_DURATION = 0.5


def main():
    config, p, dt = preset("paper")
    road = rough_road(config, DURATION)
    n = road.shape[0] - 1
    commands = valve_commands(p, n, dt)
    x0, f0 = static_state(p, road=road[0])
    substeps = config.nodes["plant"]["substeps"]
    Plant(p, x0, f0, road[:1], dt, substeps).step(commands[:1], road[1:2])  # compile (cached on disk)
    best = np.inf
    for _ in range(3):
        plant = Plant(p, x0, f0, road[:1], dt, substeps)
        start = time.perf_counter()
        for k in range(n):
            plant.step(commands[k:k + 1], road[k + 1:k + 2])
        best = min(best, time.perf_counter() - start)
    factor = DURATION / best
    m = int(round(REFERENCE_DURATION / dt))
    start = time.perf_counter()
    reference_run(p, x0, f0, road[:m + 1], commands[:m], dt)
    reference = REFERENCE_DURATION / (time.perf_counter() - start)
    print(f"paper preset, {1 / dt:.0f} Hz, {substeps} RK4 substeps, {DURATION:g} s in {best:.3f} s "
          f"({1e6 * best / n:.2f} us per tick, best of 3)")
    print(f"real-time factor: {factor:.0f} (solve_ivp reference: {reference:.3g}, ratio {factor / reference:.0f})")


if __name__ == "__main__":
    main()

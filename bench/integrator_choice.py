"""The evidence for the integrator: fixed-step RK4 at several substep counts against scipy's
Radau (rtol 1e-9, per-state atol) on 2 s of the top of the paper sweep (P = 1) with a valve
command sequence, for both presets; and the stiffest linearised mode, which bounds the step.

Prints, per preset and substep count, the relative RMS error of the body vertical acceleration
and the cost per control tick.
"""

import time

import numpy as np

from _common import preset, rough_road, valve_commands
from suspension_plant import model as m
from suspension_plant.equilibrium import static_state
from suspension_plant.linearise import jacobian, spectral_radius
from suspension_plant.plant import Plant
from suspension_plant.reference import reference_run

DURATION = 2.0


def main():
    for name in ("paper", "realistic"):
        config, p, dt = preset(name)
        road = rough_road(config, DURATION)
        n = road.shape[0] - 1
        commands = valve_commands(p, n, dt)
        x0, f0 = static_state(p, road=road[0])
        start = time.perf_counter()
        _, ref = reference_run(p, x0, f0, road, commands, dt)
        radau = (time.perf_counter() - start) / n
        expected = ref[1:, m.Y_HEAVE_ACC]
        stiff = spectral_radius(jacobian(p, x0, f0))
        print(f"{name}: stiffest linearised mode |lambda| = {stiff:.0f} 1/s (RK4 is stable for h |lambda| < 2.78: "
              f"h < {2.78 / stiff * 1e3:.3f} ms); Radau {1e6 * radau:.0f} us per tick; "
              f"configured substeps {config.nodes['plant']['substeps']}")
        for substeps in (1, 2, 3, 4, 6, 8):
            plant = Plant(p, x0, f0, road[:1], dt, substeps)
            acc = np.empty(n)
            try:
                start = time.perf_counter()
                for k in range(n):
                    acc[k] = plant.step(commands[k:k + 1], road[k + 1:k + 2])[0, m.Y_HEAVE_ACC]
                cost = (time.perf_counter() - start) / n
                error = np.sqrt(np.mean((acc - expected) ** 2) / np.mean(expected ** 2))
                print(f"  RK4 x{substeps}: relative RMS error {error:.2e}, {1e6 * cost:.1f} us per tick")
            except Exception as exc:  # an unstable step shows as an impossible state
                print(f"  RK4 x{substeps}: fails: {exc}")


if __name__ == "__main__":
    main()

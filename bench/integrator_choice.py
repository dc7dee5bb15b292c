"""The evidence for the integrator: fixed-step RK4 at several substep counts against scipy's
Radau (rtol 1e-9, per-state atol) on 2 s of the paper road at P = 1 on k_road = 5e-5 m, the road
the substeps were chosen on (bench/road_gain_accuracy.py checks them on each preset's gain), with a valve
command sequence, for both presets; and the stiffest linearised mode, which bounds the step.

Prints, per preset and substep count, the relative RMS error of the body vertical acceleration
and the cost per control tick.
"""

import time

from _common import ACCOUNT_GAIN, preset, relative_rms_error, rk4_heave_acc, rough_road, valve_commands
from suspension_plant import model as m
from suspension_plant.equilibrium import static_state
from suspension_plant.linearise import jacobian, spectral_radius
from suspension_plant.reference import reference_run

DURATION = 2.0


def main():
    for name in ("paper", "realistic"):
        config, p, dt = preset(name)
        road = rough_road(config, DURATION, gain=ACCOUNT_GAIN)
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
            try:
                start = time.perf_counter()
                acc, _ = rk4_heave_acc(p, x0, f0, road, commands, dt, substeps)
                cost = (time.perf_counter() - start) / n
                error = relative_rms_error(acc, expected)
                print(f"  RK4 x{substeps}: relative RMS error {error:.2e}, {1e6 * cost:.1f} us per tick")
            except Exception as exc:  # an unstable step shows as an impossible state
                print(f"  RK4 x{substeps}: fails: {exc}")


if __name__ == "__main__":
    main()

"""Real-time factor of the plant stepped tick by tick through the API the plant node uses.

Paper preset, 1 kHz control, 20 s, a given valve command sequence, one scenario. The reference
is scipy's Radau at rtol 1e-9 on the same equations and inputs, timed on the first 0.5 s (20 s
of it would take minutes) and expressed as its own real-time factor. Also where a tick's time
goes: the same ticks stepped in one compiled loop (the kernel alone), the rest being Python's call
of it, and one evaluation of the right-hand side.
"""

import time

import numpy as np
from numba import njit

from _common import preset, rough_road, valve_commands
from suspension_plant import model as m
from suspension_plant.equilibrium import static_state
from suspension_plant.plant import WORK_SIZE, Plant, advance
from suspension_plant.reference import reference_run

DURATION = 20.0
REFERENCE_DURATION = 0.5
EVALUATIONS = 100_000


@njit
def _ticks(plant_state, static_force, commands, road, p, period, substeps, outputs, counters, status, work):
    for k in range(commands.shape[0]):
        advance(plant_state, static_force, commands[k:k + 1], road[k:k + 1], road[k + 1:k + 2], p, period, substeps,
                outputs, counters, status, work)


@njit
def _evaluations(n, x, u, road, rate, p, static_force, dx, y, w):
    for _ in range(n):
        m.derivatives(x, u, road, rate, p, static_force, dx, y, w)


def kernel_alone(plant, commands, road):
    """Wall time [s] of the ticks stepped in one compiled loop, from a fresh copy of `plant`."""
    args = (plant.state.copy(), plant.static_force, commands, road, plant.params, plant.period, plant.substeps,
            plant.outputs.copy(), plant.counters.copy(), plant.status.copy(), np.empty(WORK_SIZE))
    start = time.perf_counter()
    _ticks(*args)
    return time.perf_counter() - start


def evaluation_cost(plant, road):
    """Wall time [s] of one evaluation of the right-hand side at the plant's state."""
    args = (plant.state[0].copy(), np.zeros(4), road[0].copy(), np.zeros(4), plant.params, plant.static_force[0],
            np.empty(m.N_STATE), np.empty(m.N_OUT), np.empty((m.N_WORK, 4)))
    _evaluations(1, *args)
    start = time.perf_counter()
    _evaluations(EVALUATIONS, *args)
    return (time.perf_counter() - start) / EVALUATIONS


def main():
    config, p, dt = preset("paper")
    road = rough_road(config, DURATION)
    n = road.shape[0] - 1
    commands = valve_commands(p, n, dt)
    x0, f0 = static_state(p, road=road[0])
    substeps = config.nodes["plant"]["substeps"]
    Plant(p, x0, f0, road[:1], dt, substeps).step(commands[:1], road[1:2])  # compile (cached on disk)
    fresh = Plant(p, x0, f0, road[:1], dt, substeps)
    kernel_alone(fresh, commands[:1], road[:2])  # compile
    best = kernel = np.inf
    for _ in range(3):
        plant = Plant(p, x0, f0, road[:1], dt, substeps)
        start = time.perf_counter()
        for k in range(n):
            plant.step(commands[k:k + 1], road[k + 1:k + 2])
        best = min(best, time.perf_counter() - start)
        kernel = min(kernel, kernel_alone(fresh, commands, road))
    evaluation = evaluation_cost(fresh, road)
    factor = DURATION / best
    m = int(round(REFERENCE_DURATION / dt))
    start = time.perf_counter()
    reference_run(p, x0, f0, road[:m + 1], commands[:m], dt)
    reference = REFERENCE_DURATION / (time.perf_counter() - start)
    print(f"paper preset, {1 / dt:.0f} Hz, {substeps} RK4 substeps, {DURATION:g} s in {best:.3f} s "
          f"({1e6 * best / n:.2f} us per tick, best of 3)")
    print(f"  the kernel alone (one compiled loop over the ticks): {1e6 * kernel / n:.2f} us per tick; "
          f"Python's call of it: {1e6 * (best - kernel) / n:.2f} us; one evaluation of the right-hand side: "
          f"{1e6 * evaluation:.3f} us ({4 * substeps + 1} a tick: {1e6 * evaluation * (4 * substeps + 1):.2f} us)")
    print(f"real-time factor: {factor:.0f} (solve_ivp reference: {reference:.3g}, ratio {factor / reference:.0f})")


if __name__ == "__main__":
    main()

"""What the benches share: presets without the known-quirk warning, a road, a command sequence."""

import sys
import warnings

import numpy as np

from road_generator import paper_road
from suspension_config.loader import ConfigWarning, load_config
from suspension_plant import parameters as P


def preset(name, sets=()):
    """(config, parameter vector, control period) of a preset, `sets` as `--set` takes them."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        config = load_config(name, sets=sets)
    return config, P.pack(config.shared), 1.0 / config.shared["control_rate_hz"]


ACCOUNT_GAIN = 5.0e-5  # [m] the road gain the integrator and the power account were established on (0.49 mm RMS at P = 1)


def rough_road(config, duration, seed=7, power=1.0, gain=None):
    """The top of the paper sweep: P = 1 on the preset's road gain (or on `gain` [m])."""
    rg = config.nodes["road_generator"]
    dt = 1.0 / config.shared["control_rate_hz"]
    gain = rg["gain"] if gain is None else gain
    return paper_road(power, duration, dt, gain=gain, cutoff_hz=rg["cutoff_hz"], seed=seed)


def valve_commands(p, n, dt):
    """A given command sequence (n, 4) [m^3/s]: slow sines through the dead zone, 5% of u_max."""
    t = np.arange(n) * dt
    return 0.05 * p[P.MAX_FLOW] * np.sin(2 * np.pi * np.outer(t, [3.0, 4.0, 5.0, 6.0]))


def rk4_heave_acc(p, x0, static_force, road, commands, period, substeps):
    """The fixed-step plant (`Plant.step`, the plant node's API) driven tick by tick over `road`
    (n+1, 4) with `commands` (n, 4): (body heave accelerations (n,), the plant with its counters)."""
    from suspension_plant import model as m
    from suspension_plant.plant import Plant

    plant = Plant(p, x0, static_force, road[:1], period, substeps)
    acc = np.empty(commands.shape[0])
    for k in range(commands.shape[0]):
        acc[k] = plant.step(commands[k:k + 1], road[k + 1:k + 2])[0, m.Y_HEAVE_ACC]
    return acc, plant


def relative_rms_error(trace, reference):
    """RMS of the difference over the RMS of the reference."""
    return np.sqrt(np.mean((trace - reference) ** 2) / np.mean(reference ** 2))


def graph_run(composed, duration, sets=(), domain=None, realtime=False, watch=None):
    """One run of the default graph (sliding, paper preset) with `sets`: (report, start-up [s]:
    the call of `launch` to the recorder receiving /clock of tick 0, warm numba cache, and that
    wall time [ns since the epoch]). watch: a callable started on a thread with the launcher's pid
    before the nodes start (CPU sampling)."""
    import os
    import tempfile
    import threading
    import time
    from pathlib import Path

    from suspension_bag import read_raw
    from suspension_ros import topics as T
    from suspension_ros.launch import free_domain, graph_plan, launch
    from suspension_sil.report import build_report

    config = preset("paper", sets)[0]
    mode = "realtime" if realtime else "lockstep"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        (out / "params.yaml").write_text(config.to_ros_yaml())
        plan = graph_plan("sliding", duration, out / "params.yaml", out / "run.mcap", realtime=realtime)
        if watch is not None:
            threading.Thread(target=watch, args=(os.getpid(),), daemon=True).start()
        start_ns = time.time_ns()
        launched = launch(plan, tmp, free_domain() if domain is None else domain, composed=composed,
                          timeout=60 + 50 * duration)
        report = build_report(out / "run.mcap", config, "sliding", mode, launched["nodes"], duration)
        first_clock = next(read_raw(out / "run.mcap", [T.CLOCK])).publish_time_ns
    bad = {k: v for k, v in report["topics"].items() if v["expected"] != v["recorded"]}
    if bad:
        print(f"warning: counts differ: {bad}", file=sys.stderr)
    return report, (first_clock - start_ns) * 1e-9, first_clock


def seeds_run(name, sets, controller, power, seeds, duration):
    """`controller` on the paper road at `power` for each seed of `seeds`, as one batch against
    its passive twin from the same start (a sweep's point): ([`simulate.evaluate` of each seed],
    the active RunResult, its config). `sets` as `--set` takes them; a law's refusal raises SettingRefused."""
    from suspension_controller.closed_loop import check_controllers
    from suspension_sil.sweep import point_roads, seed_results

    config = preset(name, list(sets) + [f"road_generator.power={float(power)!r}"])[0]
    check_controllers(config, [controller])
    results, active = seed_results(config, controller, point_roads(config, list(seeds), duration))
    return results, active, config

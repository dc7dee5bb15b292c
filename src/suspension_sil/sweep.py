"""Sweeps: the paper's figures 3 and 4 (Jc, Ja against the noise power P) and the robustness
sweeps (hysteresis loop width, dead-zone width, controller-model mismatch) at a fixed P.

Every point of a sweep is an active run and its passive twin on the same road from the same
closed-loop equilibrium; the seeds of one point run as one batch. Points run in this process or
on a Dask cluster (`sweep(..., client=...)`, `cluster.py`), with the same numbers.
"""

import warnings
from dataclasses import dataclass

import numpy as np

from road_generator import paper_roads
from suspension_config.loader import ConfigError, ConfigWarning, load_config
from suspension_config.scenario import check_duration
from suspension_controller import registry
from suspension_controller.closed_loop import NoEquilibrium, check_controllers
from suspension_plant.corners import CORNERS
from suspension_plant.plant import PlantFault

from .simulate import evaluate, run, run_passive


@dataclass(frozen=True)
class Axis:
    """What a sweep varies: a label, a unit, whether to plot on a log axis, and the --set
    overrides that one value means."""

    name: str
    label: str
    log: bool
    sets: object  # value -> list of "key=value"
    default_values: tuple


AXES = {
    "power": Axis("power", "noise power P [W]", True, lambda v, c: [f"road_generator.power={float(v)!r}"],
                  tuple(np.logspace(-4, 0, 13))),
    "dead_zone": Axis("dead_zone", "valve dead-zone half width [fraction of u_max]", False,
                      lambda v, c: [f"valve.dead_zone_left={-float(v)!r}", f"valve.dead_zone_right={float(v)!r}"],
                      (0.0, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05)),
    "hysteresis": Axis("hysteresis", "hysteresis loop width 2 mu2 h_max [N]", False,
                       lambda v, c: _hysteresis_sets(c, v), (0.0, 100.0, 200.0, 400.0, 800.0, 1600.0)),
    "mass_mismatch": Axis("mass_mismatch", "controller's body mass and inertias / true", False,
                          lambda v, c: [f"body_controller.model.vehicle.{k}={float(v) * c.shared['vehicle.' + k]!r}"
                                        for k in ("body_mass", "roll_inertia", "pitch_inertia")],
                          (0.9, 0.95, 1.0, 1.05, 1.1)),
    "area_mismatch": Axis("area_mismatch", "controller's piston area / true", False,
                          lambda v, c: [f"strut_controller.model.strut.piston_area="
                                        f"{float(v) * c.shared['strut.piston_area']!r}"],
                          (0.9, 0.95, 1.0, 1.02, 1.05, 1.1)),
}


def _hysteresis_sets(config, width):
    # Bouc-Wen with n = 1: h_max = 1/(gamma + alpha), loop width about 2 mu2 h_max (docs/model.md)
    mu2 = config.shared["hysteresis.mu2"]
    if width == 0.0 or mu2 == 0.0:
        return ["hysteresis.mu1=1.0", "hysteresis.mu2=0.0"]
    h_max = float(width) / (2.0 * mu2)
    rate = 1.0 / (2.0 * h_max)
    return [f"hysteresis.gamma={rate!r}", f"hysteresis.alpha={rate!r}", "hysteresis.exponent=1.0"]


@dataclass
class SweepResult:
    axis: Axis
    values: list
    seeds: list
    rows: list  # one dict per controller, value and seed

    def summary(self, controller):
        """Means over seeds and per-seed arrays (seeds, values) of Jc and Ja for one controller;
        NaN where a run reached an impossible state (its row says which), or its passive twin did
        within the warm-up (over the window before the twin's fault if after)."""
        jc, ja = self.grid(controller, "Jc"), self.grid(controller, "Ja")
        return jc.mean(axis=0), ja.mean(axis=0), jc, ja

    def grid(self, controller, key):
        """The (seeds, values) array of a row key of one controller, NaN where it is null."""
        return np.array([[_number(self._row(controller, v, s)[key]) for v in self.values] for s in self.seeds])

    def faults(self, controller, key="fault"):
        """[(value, seed, message)] of the runs that reached an impossible state (key
        "reference_fault": whose passive twin did, the run going on)."""
        return [(r["value"], r["seed"], r[key]) for r in self.rows if r["controller"] == controller and r.get(key)]

    def _row(self, controller, value, seed):
        for r in self.rows:
            if r["controller"] == controller and r["value"] == value and r["seed"] == seed:
                return r
        raise KeyError((controller, value, seed))


def point_configs(axis, values, seeds, controllers, duration, preset="paper", params_files=(), sets=(),
                  fixed_power=1e-2):
    """The configuration of each value of `axis` (the paper road at `fixed_power` unless the axis
    is the power), every one checked, with the controllers' settings and the duration, before a
    sweep runs anything: ConfigError (naming the value) or OptionError."""
    base = load_config(preset, params_files, sets)  # warns once; the variants below stay quiet
    check_controllers(base, controllers)
    check_duration(base, duration, batch=len(seeds))
    configs = []
    for value in values:
        power = float(value if axis.name == "power" else fixed_power)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConfigWarning)
                configs.append(load_config(preset, params_files, list(sets) + [f"road_generator.power={power!r}"]
                                           + axis.sets(value, base)))
        except ConfigError as exc:
            raise ConfigError(f"{axis.name} = {value:g}: {exc}") from None
    return configs


def sweep(axis, values, seeds, controllers, duration, configs, progress=None, client=None):
    """Run every controller over every value of `axis` (its configuration in `configs`, from
    `point_configs`) and every seed of the paper road.

    One point (a value and a controller, all seeds as one batch) is one task: in this process, or
    on the Dask cluster of `client` (a `distributed.Client`). A point depends only on its
    arguments, so the rows are bit for bit the same either way, in the same order. A task whose
    worker is lost is rerun by the scheduler; one that raises is reported as failed rows, not
    fatal. `progress()` is called once per finished point."""
    tasks = [(value, controller, list(seeds), duration, config)
             for value, config in zip(values, configs) for controller in controllers]
    if client is None:
        done = []
        for task in tasks:
            done.append(point_rows(*task))
            if progress is not None:
                progress()
    else:
        done = _on_cluster(client, tasks, progress)
    return SweepResult(axis, list(values), list(seeds), [row for rows in done for row in rows])


def point_rows(value, controller, seeds, duration, config):
    """The rows of one sweep point: plain arguments in (the point's validated configuration, from
    `point_configs`), plain rows out, so a cluster worker runs it from the task alone."""
    registry.load_plugins()  # a cluster worker offers the plugins this process does
    return _point(config, controller, value, seeds, point_roads(config, seeds, duration))


def point_roads(config, seeds, duration):
    """The paper roads of a point, one per seed, at the configuration's road power and gain."""
    rg = config.nodes["road_generator"]
    return paper_roads([rg["power"]] * len(seeds), seeds, duration, 1.0 / config.shared["control_rate_hz"],
                       gain=rg["gain"], cutoff_hz=rg["cutoff_hz"])


def seed_results(config, controller, roads):
    """`controller` on `roads` as one batch against its passive twin from the same start:
    ([`simulate.evaluate` of each road], the active RunResult). PlantFault of the active batch,
    NoEquilibrium, raise; the twin's fault is the reference's end (`run_passive`)."""
    active = run(config, controller, roads)
    passive, reference_fault = run_passive(config, roads, active.start)
    return [evaluate(config, active, passive, b, reference_fault) for b in range(roads.shape[0])], active


def _on_cluster(client, tasks, progress):
    """The rows of every task, in task order, computed on the cluster of `client`."""
    from distributed import as_completed

    futures = [client.submit(point_rows, *task, pure=False) for task in tasks]
    index = {f.key: i for i, f in enumerate(futures)}
    done = [None] * len(tasks)
    for future in as_completed(futures):
        i = index[future.key]
        if future.status == "finished":
            done[i] = future.result()
        else:  # an exception in the task itself: its rows say so, the sweep goes on
            value, controller, seeds = tasks[i][:3]
            message = f"the task failed on its worker: {future.exception()!r}"
            done[i] = [_failed(controller, value, seed, message) for seed in seeds]
        if progress is not None:
            progress()
    return done


def _failed(controller, value, seed, message):
    return {"controller": controller, "value": value, "seed": seed, "Jc": None, "Ja": None, "Wk": None, "fault": message}


def _point(config, controller, value, seeds, roads):
    """Rows of one sweep point, all seeds as one batch; if the batch reaches an impossible state,
    each seed alone, so that the seeds that fail are reported as failed and the rest still count."""
    try:
        return _rows(config, controller, value, seeds, roads)
    except (PlantFault, NoEquilibrium) as fault:
        if len(seeds) == 1:
            return [_failed(controller, value, seeds[0],
                            str(fault).partition(": ")[2] if isinstance(fault, PlantFault) else str(fault))]
    return [_point(config, controller, value, [seed], roads[b:b + 1])[0] for b, seed in enumerate(seeds)]


def _rows(config, controller, value, seeds, roads):
    return [_row(controller, value, seed, result) for seed, result in zip(seeds, seed_results(config, controller, roads)[0])]


def _row(controller, value, seed, result):
    m = result["metrics"]
    window = result["window_s"] or (None, None)
    row = {"controller": controller, "value": value, "seed": seed, "Jc": result["Jc"], "Ja": result["Ja"],
           "Wk": result["Wk"], "fault": "",
           "reference_fault": (result["reference_fault"] or {}).get("message", ""),
           "window_start_s": window[0], "window_end_s": window[1],
           "rms_body_acc_m_s2": m["rms_body_acc_m_s2"], "passive_rms_body_acc_m_s2": m["passive_rms_body_acc_m_s2"],
           "wk_rms_m_s2": m["wk_rms_m_s2"], "mean_abs_hydraulic_power_W": m["mean_abs_hydraulic_power_W"]}
    for key in ("stroke_usage_max", "rms_dyn_tyre_load_N", "liftoff_time_s", "bump_stop_time_s",
                "valve_saturated_ticks", "cavitation_time_s"):
        for c, v in zip(CORNERS, m[key]):
            row[f"{key}_{c}"] = v
    return row


def _number(x):
    return np.nan if x is None else x


def _json(array):
    return [None if np.isnan(v) else float(v) for v in np.ravel(array)] if np.ndim(array) == 1 else \
        [_json(row) for row in array]


def beats_passive(values, jc, ja):
    """The widest contiguous run of values (by decades) where both mean Jc and Ja are below 1:
    ([low, high], decades) or (None, 0.0)."""
    below = (np.asarray(jc) < 1.0) & (np.asarray(ja) < 1.0)
    best, best_width = None, -1.0
    k = 0
    while k < len(values):
        if not below[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(values) and below[j + 1]:
            j += 1
        width = float(np.log10(values[j] / values[k]))
        if width > best_width:
            best, best_width = [float(values[k]), float(values[j])], width
        k = j + 1
    return (best, best_width) if best is not None else (None, 0.0)


def report(result):
    """The sweep's JSON: per controller power, means, per-seed values, and where it beats passive."""
    controllers = {}
    for controller in dict.fromkeys(r["controller"] for r in result.rows):
        jc, ja, jc_s, ja_s = result.summary(controller)
        wk = result.grid(controller, "Wk")
        entry = {result.axis.name: [float(v) for v in result.values], "Jc": _json(jc), "Ja": _json(ja),
                 "Wk": _json(wk.mean(axis=0)), "Jc_seeds": _json(jc_s), "Ja_seeds": _json(ja_s),
                 **{name: [{"value": float(v), "seed": s, "message": msg} for v, s, msg in result.faults(controller, key)]
                    for name, key in (("faults", "fault"), ("reference_faults", "reference_fault"))}}
        if result.axis.name == "power":
            span, decades = beats_passive(result.values, jc, ja)
            entry["beats_passive"] = span
            entry["beats_passive_decades"] = decades
            entry["beats_passive_width_W"] = 0.0 if span is None else span[1] - span[0]
        controllers[controller] = entry
    out = {"axis": result.axis.name, "seeds": result.seeds, "controllers": controllers}
    if result.axis.name == "power" and {"sliding", "adaptive"} <= controllers.keys():
        s, a = controllers["sliding"], controllers["adaptive"]
        out["sliding_over_adaptive"] = {
            "decades": _ratio(s["beats_passive_decades"], a["beats_passive_decades"]),
            "width_W": _ratio(s["beats_passive_width_W"], a["beats_passive_width_W"])}
    return out


def _ratio(a, b):
    return None if b == 0 else a / b

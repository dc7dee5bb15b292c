"""The report of a graph run, computed from its bag exactly as `simulate.evaluate` computes it
from the batch traces: Trace of the active and the passive plant -> `compute_metrics`. A run with
controller swaps also gets `swaps` (from /controller_swap) and `segments`, the metrics between
consecutive swaps."""

import json

import numpy as np

from metrics.comfort import SAMPLED, Trace, compute_metrics
from suspension_bag import bag_info, read_messages, read_metadata, write_file
from suspension_plant import parameters as P
from suspension_plant.corners import CORNERS
from suspension_ros import topics as T

from .plots import BODY_ACC, RunTraces, run_figure

#: the passive twin process of bags recorded before the recorder stepped the reference itself
PASSIVE_PLANT = f"{T.PASSIVE_NS}/plant"


class ReportError(RuntimeError):
    """The bag does not hold a complete run (a tick missing on a topic, no final plant status)."""


def read_traces(bag, config, n):
    """Per-tick arrays (ticks 0..n) from the bag, core signs, and the latest status of each node."""
    dt_ns = T.period_ns(config.shared["control_rate_hz"])
    nan = lambda *shape: np.full((n + 1,) + shape, np.nan)  # noqa: E731
    tr = {"heave_acc": nan(), "roll_acc": nan(), "pitch_acc": nan(), "stroke": nan(4), "cylinder_pressure": nan(4),
          "tyre_force": nan(4), "valve_flow": nan(4), "passive_acc": nan(3), "strut_force": nan(4)}
    statuses = {}
    wanted = ["/body/accel", T.PASSIVE_ACCEL, "/plant/corners", T.DIAGNOSTICS] + \
        [T.corner_topic(c, T.STRUT_STATE) for c in CORNERS]
    present = set(bag_info(bag)["topics"])
    for m in read_messages(bag, [t for t in wanted if t in present]):
        msg = m.message
        if m.topic == T.DIAGNOSTICS:
            for st in msg.status:
                level, message, values = T.diagnostic_status(st)
                statuses[st.name] = {"level": level, "message": message, "values": values}
            continue
        k = T.stamp_tick(msg.header.stamp, dt_ns)
        if not 0 <= k <= n:
            continue
        if m.topic == "/body/accel":
            tr["heave_acc"][k], tr["roll_acc"][k], tr["pitch_acc"][k] = T.accel_core(msg)
        elif m.topic == T.PASSIVE_ACCEL:
            tr["passive_acc"][k] = T.accel_core(msg)
        elif m.topic == "/plant/corners":
            tr["tyre_force"][k] = msg.effort
            tr["valve_flow"][k] = msg.velocity
        else:
            i = CORNERS.index(m.topic.split("/")[1])
            tr["stroke"][k, i] = msg.position[0]
            tr["cylinder_pressure"][k, i] = msg.position[1]
            tr["strut_force"][k, i] = msg.effort[0]
    return tr, statuses


def read_swaps(bag):
    """The swap events of /controller_swap, in tick order: [{"t", "from", "to", "tick", "gap_s"}]."""
    if T.CONTROLLER_SWAP not in bag_info(bag)["topics"]:
        return []
    events = [T.diagnostic_status(st)[2] for m in read_messages(bag, [T.CONTROLLER_SWAP]) for st in m.message.status]
    return sorted(events, key=lambda e: e["tick"])


def _finite(tr, name, topic, dt, ticks=None):
    """Ticks 1..`ticks` (default: all) of trace `name`; ReportError if one is missing."""
    values = tr[name][1:] if ticks is None else tr[name][1:ticks + 1]
    bad = np.flatnonzero(~np.all(np.isfinite(values.reshape(values.shape[0], -1)), axis=1))
    if bad.size:
        k = bad[0] + 1
        raise ReportError(f"{topic}: {bad.size} tick(s) missing in the bag, first at tick {k:d} (t = {k * dt:.6g} s)")
    return values


def build_report(bag, config, controller, mode, nodes, duration):
    """The report dict: Jc, Ja, metrics (simulate's schema), topics, nodes, mode, faults, timing;
    besides, what report.json leaves out: `traces` (`read_traces`' arrays) and `picture` (the
    RunTraces of report.png)."""
    rate = config.shared["control_rate_hz"]
    dt = 1.0 / rate
    n = int(round(duration * rate))
    tr, statuses = read_traces(bag, config, n)
    swaps = read_swaps(bag)
    plant = statuses.get("/plant", {}).get("values", {})
    if not plant.get("finished"):
        raise ReportError("the bag holds no final status of /plant: the run did not complete")
    p = P.pack(config.shared)
    active = Trace(dt, _finite(tr, "heave_acc", "/body/accel", dt), tr["roll_acc"][1:], tr["pitch_acc"][1:],
                   _finite(tr, "stroke", "/<c>/strut_state", dt), _finite(tr, "tyre_force", "/plant/corners", dt),
                   tr["cylinder_pressure"][1:], tr["valve_flow"][1:], np.array(plant["liftoff_time_s"]),
                   np.array(plant["bump_stop_time_s"]), np.array(plant["valve_saturated_ticks"], dtype=np.int64),
                   # a run recorded before the cavitation model finished only if it never cavitated
                   np.array(plant.get("cavitation_time_s", [0.0] * 4)))
    # the reference has no accel after its fault: its ticks before the fault time are the
    # reference, as `simulate.run_passive` keeps them
    reference_fault = reference_fault_of(statuses)
    ticks = n if reference_fault is None else int(round(reference_fault["t"] / dt)) - 1
    pa = _finite(tr, "passive_acc", T.PASSIVE_ACCEL, dt, ticks)
    zeros = np.zeros((ticks, 4))
    passive = Trace(dt, pa[:, 0], pa[:, 1], pa[:, 2], zeros, zeros, zeros, zeros) if ticks else None
    static_tyre = np.array(plant["static_force"]) + p[P.WHEEL_MASS] * p[P.GRAVITY]
    warmup = config.nodes["metrics"]["warmup"]
    result = compute_metrics(active, passive, p[P.STROKE_MAX], static_tyre, warmup, reference_fault)
    segments = swap_segments(active, passive, swaps, controller, n, dt, warmup,
                             lambda a, b, w, f: compute_metrics(a, b, p[P.STROKE_MAX], static_tyre, w, f),
                             reference_fault)

    info = bag_info(bag)
    meta = read_metadata(bag).get("suspension_sil", {})
    own = json.loads(meta.get("published_by_recorder", "{}"))
    expected, unknown = {}, set()
    for name, st in statuses.items():
        if name == "/metrics":
            continue
        for topic, count in (st["values"].get("published") or {}).items():
            expected[topic] = expected.get(topic, 0) + count
            # a node without a final status (it died) may have sent more than its last status says:
            # unknown; on /diagnostics that last status is its last message, so the count is exact
            if not st["values"].get("finished") and topic != T.DIAGNOSTICS:
                unknown.add(topic)
    diag_own = (statuses.get("/metrics", {}).get("values", {}).get("published") or {}).get(T.DIAGNOSTICS, 0)
    expected[T.DIAGNOSTICS] = expected.get(T.DIAGNOSTICS, 0) + diag_own
    for topic in (T.RECORDER_ACK, T.COMFORT, T.PASSIVE_ACCEL):
        if topic in own:
            expected[topic] = own[topic]
    topics = {name: {"type": t["type"], "expected": None if name in unknown else expected.get(name),
                     "recorded": t["count"]} for name, t in info["topics"].items()}
    timing = {k: plant.get(k) for k in ("wall_time_s", "jitter_mean_s", "jitter_p99_s", "jitter_max_s",
                                        "deadline_misses") if k in plant}
    timing["missed_commands"] = plant.get("missed_commands")
    timing["late_commands"] = plant.get("late_commands")
    return {"controller": controller, "mode": mode, "duration_s": duration, **result,
            "real_time_factor": plant.get("real_time_factor"), "timing": timing,
            "faults": plant.get("faults", []), "lost_nodes": lost_nodes(meta, plant), "nodes": list(nodes),
            "topics": topics,
            "swaps": [{"t": e["t"], "from": e["from"], "to": e["to"]} for e in swaps], "segments": segments,
            "swap_gaps_s": [e.get("gap_s") for e in swaps],
            "swap_refusals": plant.get("swap_refusals", []),
            "node_status": {k: {"level": v["level"], "message": v["message"]} for k, v in statuses.items()},
            "traces": tr, "picture": recorded_picture(tr, controller, dt, p, result, plant.get("faults", []), swaps)}


def lost_nodes(meta, plant):
    """Every node lost during the run, oldest first: [{"node", "event", "reason", "t"}] as the
    recorder heard them on /lost_nodes (bag metadata `lost_nodes`); a bag recorded before it kept
    them has the plant's "node: reason" of the nodes whose commands it applied only (event and t
    unknown)."""
    if "lost_nodes" in meta:
        return json.loads(meta["lost_nodes"])
    return [dict(zip(("node", "reason"), text.split(": ", 1)), event=None, t=None)
            for text in plant.get("lost_nodes", [])]


def recorded_picture(tr, controller, dt, p, result, faults, swaps):
    """The RunTraces of a recorded run, from `read_traces`' arrays (ticks 1..n), the packed
    parameters `p`, its {"Jc", "Ja"}, fault intervals and swap events."""
    return RunTraces(controller, dt, np.stack([tr[f"{name}_acc"][1:] for name, *_ in BODY_ACC], axis=1),
                     tr["passive_acc"][1:], tr["stroke"][1:], tr["strut_force"][1:], tr["valve_flow"][1:],
                     p[P.STROKE_MAX], p[P.MAX_FLOW], result["Jc"], result["Ja"], tuple(faults),
                     tuple((e["t"], e["to"]) for e in swaps))


def write_report(report, out, overwrite=False):
    """report.json and report.png in folder `out` (`suspension_bag.output.new_file`: existing ones
    replaced only if `overwrite`); returns the report without its traces and picture (what
    report.json holds)."""
    report.pop("traces")
    run_figure(report.pop("picture"), out / "report.png", report_title(report), overwrite)
    write_file(out / "report.json", json.dumps(report, indent=2) + "\n", overwrite)
    return report


def report_title(report):
    """The figure title of a run's report (live or offline)."""
    return (f"graph run ({report['mode']}): {report['controller']} vs passive, {report['preset']} preset, "
            f"{report['road']} road, P = {report['power']:g}, seed {report['seed']}")


#: metrics the plant counts over the whole run only (not per segment)
WHOLE_RUN = ("liftoff_time_s", "bump_stop_time_s", "valve_saturated_ticks", "cavitation_time_s")


def reference_fault_of(statuses):
    """{message, t} of the passive reference's impossible state from the nodes' latest statuses
    ({name: {"values": ...}}), or None: the recorder's `reference_fault`, or, in a bag recorded
    when a twin process `/passive/plant` was the reference, its `plant_fault`."""
    return statuses.get("/metrics", {}).get("values", {}).get("reference_fault") or \
        statuses.get(PASSIVE_PLANT, {}).get("values", {}).get("plant_fault")


def swap_segments(active, passive, swaps, controller, n, dt, warmup, metrics, reference_fault=None):
    """The metrics of each stretch between swaps: [{"controller", "start", "end", "Jc", "Ja",
    "metrics"}] ([] without swaps). A swap at tick s applies from [t_s, t_s+1] on, so its effect
    shows from sample s (tick s + 1); the first stretch skips the warm-up, the others do not.
    `metrics(active, passive, warmup, reference_fault)`; a passive twin cut short at its
    `reference_fault` is compared where it is valid."""
    if not swaps:
        return []
    bounds = [0] + [min(max(e["tick"], 0), n) for e in swaps] + [n]
    names = [controller] + [e["to"] for e in swaps]
    valid = n if reference_fault is None else 0 if passive is None else passive.n_samples
    out = []
    for (a, b), name in zip(zip(bounds, bounds[1:]), names):
        w = warmup if a == 0 else 0.0
        if (b - a) * dt <= w:
            continue
        cut = lambda tr, end: Trace(dt, *(getattr(tr, f)[a:end] for f in SAMPLED))  # noqa: E731
        fault = None if valid >= b else {**reference_fault, "t": reference_fault["t"] - a * dt}  # from the stretch's start
        result = metrics(cut(active, b), cut(passive, min(valid, b)) if valid > a else None, w, fault)
        out.append({"controller": name, "start": a * dt, "end": b * dt, "Jc": result["Jc"], "Ja": result["Ja"],
                    "Wk": result["Wk"],
                    "metrics": {k: v for k, v in result["metrics"].items() if k not in WHOLE_RUN}})
    return out


"""`suspension-sil simulate`: one closed-loop batch run against its passive twin."""

import json
import sys

from suspension_bag import write_file
from suspension_config.scenario import add_scenario_arguments, scenario_config, scenario_inputs, scenario_road
from suspension_controller.closed_loop import check_controllers
from suspension_plant.plant import PlantFault

from ..cli import add_force_option, out_dir, print_json
from ..plots import RunTraces, run_figure
from ..simulate import evaluate, run, run_passive


def add_parser(sub):
    p = sub.add_parser("simulate", help="one closed-loop run (batch simulator) with metrics against passive")
    add_scenario_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object {Jc, Ja, Wk, metrics}")
    p.add_argument("--out", default="out/simulate", metavar="DIR",
                   help="folder for simulate.png and result.json (default %(default)s)")
    add_force_option(p, "simulate.png and result.json")
    p.set_defaults(func=main)


def main(args):
    config = scenario_config(args)
    check_controllers(config, [args.controller])
    out = out_dir(args.out, ("simulate.png", "result.json"), scenario_inputs(args), args.force)
    road = scenario_road(config, args.duration, args.road_from)[None]
    title = (f"{args.controller} vs passive: {args.preset} preset, {args.road} road, P = {args.power:g}, "
             f"seed {args.seed}")
    scenario = {"controller": args.controller, "preset": args.preset, "road": args.road, "power": args.power,
                "seed": args.seed, "duration_s": args.duration}
    try:
        active = run(config, args.controller, road)
        passive, reference_fault = run_passive(config, road, active.start)
    except PlantFault as fault:
        # keep what ran: the traces up to the fault, plotted, and the reason
        _keep_partial(fault, config, road, out, title, scenario, args.force)
        raise
    result = {**scenario, **evaluate(config, active, passive, reference_fault=reference_fault)}
    warning = reference_warning(result)
    if warning:
        print(warning, file=sys.stderr)
    run_figure(RunTraces.of_batch(active, passive, config, result), out / "simulate.png", title, args.force)
    write_file(out / "result.json", json.dumps(result, indent=2) + "\n", args.force)
    if args.json:
        print_json(result)
    else:
        print(summary(result))
        print(f"figure: {out / 'simulate.png'}")


def summary(result):
    """A few lines a control engineer reads first."""
    m = result["metrics"]
    lines = [f"{result['controller']} on {result['preset']} preset, {result['road']} road, P = {result['power']:g}, "
             f"seed {result['seed']}, {result['duration_s']:g} s",
             _scores(result),
             f"  RMS body acc {m['rms_body_acc_m_s2']:.4g} m/s² (passive {_g(m['passive_rms_body_acc_m_s2'])}), "
             + (f"Wk {m['wk_rms_m_s2']:.4g} m/s² (passive {_g(m['passive_wk_rms_m_s2'])})" if m["wk_rms_m_s2"] is not None
              else "Wk n/a (needs a control rate above 200 Hz)"),
             "  stroke usage max " + " ".join(f"{v:.2f}" for v in m["stroke_usage_max"])
             + "   RMS dyn tyre load [N] " + " ".join(f"{v:.0f}" for v in m["rms_dyn_tyre_load_N"]),
             f"  hydraulic power {m['mean_hydraulic_power_W']:.3g} W (gross {m['mean_abs_hydraulic_power_W']:.3g} W)",
             "  lift-off [s] " + " ".join(f"{v:.3f}" for v in m["liftoff_time_s"])
             + "   bump stop [s] " + " ".join(f"{v:.3f}" for v in m["bump_stop_time_s"])
             + "   saturated ticks " + " ".join(str(v) for v in m["valve_saturated_ticks"]),
             "  cavitation [s] " + " ".join(f"{v:.3f}" for v in m["cavitation_time_s"])]
    return "\n".join(lines)


def _scores(result):
    wk = "" if result["Wk"] is None else f"   Wk = {result['Wk']:.4f}"
    if result.get("reference_fault") is None:
        return f"  Jc = {result['Jc']:.4f}   Ja = {result['Ja']:.4f}{wk}   (passive = 1)"
    fault, window = result["reference_fault"], result["window_s"]
    said = f"the passive twin faulted at t = {fault['t']:.4f} s: {fault['message']}"
    if window is None:
        return f"  Jc, Ja: none ({said}, within the warm-up)"
    return (f"  Jc = {result['Jc']:.4f}   Ja = {result['Ja']:.4f}{wk}   (passive = 1) over {window[0]:g}-{window[1]:g} s "
            f"only ({said})")


def _g(value):
    return "n/a" if value is None else f"{value:.4g}"


def _keep_partial(fault, config, road, out, title, scenario, overwrite):
    partial = getattr(fault, "partial", None)  # none when the plant refuses its very first state
    ticks = 0 if partial is None else partial.traces["heave_acc"].shape[1]
    if ticks > 1:
        reference = partial if partial.controller == "passive" else run_passive(config, road[:, :ticks + 1],
                                                                                  partial.start)[0]
        run_figure(RunTraces.of_batch(partial, reference, config), out / "simulate.png",
                   f"{title} (stopped at t = {ticks * partial.dt:.3f} s)", overwrite)
    write_file(out / "result.json", json.dumps({**scenario, "fault": str(fault)}, indent=2) + "\n", overwrite)


def reference_warning(result):
    """The line that says a result's passive twin faulted and what the comparisons are over, or None."""
    fault = result.get("reference_fault")
    if not fault:
        return None
    window = result["window_s"]
    over = (f"Jc, Ja and the passive metrics are over {window[0]:g}-{window[1]:g} s only" if window else
            f"it is within the {result['metrics']['warmup_s']:g} s warm-up: no window to compare, Jc and Ja are null")
    return (f"warning: the passive twin (the reference) reached an impossible state at t = {fault['t']:.4f} s "
            f"({fault['message']}); the run went on to its end; {over}")

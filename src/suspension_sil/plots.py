"""Figures people would rather see than read: one run against passive, and the sweeps."""

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from suspension_bag.output import new_file  # noqa: E402
from suspension_plant import parameters as P  # noqa: E402
from suspension_plant.corners import CORNERS  # noqa: E402

#: the body accelerations of `RunTraces.acc`, column by column: (name, panel title, unit)
BODY_ACC = (("heave", "heave acceleration", "m/s²"), ("roll", "roll acceleration", "rad/s²"),
            ("pitch", "pitch acceleration (front up +)", "rad/s²"))

@dataclass(frozen=True)
class RunTraces:
    """One run as `run_figure` draws it, whether a batch run (`of_batch`) or a recorded graph run
    (`suspension_sil.report`) filled it: samples k = 1..n at t_k = k dt, core signs, SI units.

    acc, passive_acc (n, 3): heave, roll, pitch acceleration of the plant and of its passive twin;
    stroke, strut_force, valve_flow (n, 4): per corner, valve_flow the flow the valve passed (after
    dead zone and saturation); stroke_max, u_max: the limits those are drawn against; jc, ja: the
    scores against passive (None for a run cut short); faults: {"start", "end", "kind"} intervals
    of a graph run's command outages; swaps: (t [s], controller) of its controller swaps."""

    controller: str
    dt: float
    acc: np.ndarray
    passive_acc: np.ndarray
    stroke: np.ndarray
    strut_force: np.ndarray
    valve_flow: np.ndarray
    stroke_max: float
    u_max: float
    jc: float = None
    ja: float = None
    faults: tuple = ()
    swaps: tuple = ()

    @classmethod
    def of_batch(cls, active, passive, config, result=None, b=0):
        """Scenario b of a batch run (`simulate.RunResult`) and its passive twin; `result` the
        {"Jc", "Ja"} of `simulate.evaluate`. A passive twin cut short by its fault is NaN after it,
        as a recorded run's missing ticks are."""
        body = lambda run: np.stack([run.traces[f"{name}_acc"][b] for name, *_ in BODY_ACC], axis=1)  # noqa: E731
        p = P.pack(config.shared)
        acc = body(active)
        reference = np.full_like(acc, np.nan)
        reference[:passive.traces["heave_acc"].shape[1]] = body(passive)
        return cls(active.controller, active.dt, acc, reference, active.traces["stroke"][b],
                   active.traces["strut_force"][b], active.traces["valve_flow"][b], p[P.STROKE_MAX], p[P.MAX_FLOW],
                   *((result["Jc"], result["Ja"]) if result else ()))


def draw_run(run, title):
    """The figure of one run against passive: body accelerations, the heave-acceleration PSD,
    strokes against the stroke limit, strut forces, valve flows against u_max; Jc and Ja in the
    title; fault intervals shaded, swaps marked. Returns the matplotlib Figure."""
    from scipy.signal import welch  # at use: scipy.signal pulls in scipy.stats, which no other command needs
    n = run.acc.shape[0]
    t = np.arange(1, n + 1) * run.dt
    fig = plt.figure(figsize=(12, 12), constrained_layout=True)
    grid = fig.add_gridspec(4, 2)
    acc = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 0])]
    psd = fig.add_subplot(grid[1, 1])
    stroke, force = fig.add_subplot(grid[2, 0]), fig.add_subplot(grid[2, 1])
    valve = fig.add_subplot(grid[3, :])
    scores = "" if run.jc is None else f"\nJc = {run.jc:.4f}, Ja = {run.ja:.4f} (passive = 1)"
    fig.suptitle(title + scores)
    for j, (a, (_, name, unit)) in enumerate(zip(acc, BODY_ACC)):
        a.plot(t, run.passive_acc[:, j], lw=0.6, color="0.6", label="passive")
        a.plot(t, run.acc[:, j], lw=0.6, label=run.controller)
        a.set(title=name, ylabel=f"[{unit}]")
        a.legend(loc="upper right", fontsize=8)
    # a stroke's place in its travel matters, so the stroke panel always shows both limits; the
    # valve flows mostly stay far below u_max, so they set their panel's view and the limits
    # show only once a flow comes near them
    for a, values, limit, name, unit, fit in (
            (stroke, 1e3 * run.stroke, 1e3 * run.stroke_max, "stroke (dashed: ± s_c,max)", "mm", False),
            (force, run.strut_force, None, "strut force", "N", False),
            (valve, 100.0 * run.valve_flow / run.u_max, 100.0, "valve flow (dashed: ± u_max)",
             f"% of u_max = {1e3 * run.u_max:g} L/s", True)):
        for i, c in enumerate(CORNERS):
            a.plot(t, values[:, i], lw=0.6, label=c)
        if limit is not None:
            view = a.get_ylim()
            a.axhline(limit, color="k", lw=0.8, ls="--")
            a.axhline(-limit, color="k", lw=0.8, ls="--")
            if fit:
                a.set_ylim(view)
        a.set(title=f"{name}, {run.controller}", ylabel=f"[{unit}]")
        a.legend(loc="upper right", fontsize=8, ncol=4)
    for a in acc + [stroke, force, valve]:
        a.set_xlabel("t [s]")
        for f in run.faults:
            a.axvspan(f["start"], f["end"] + run.dt, color="red" if f["kind"] == "passive" else "orange", alpha=0.2)
        for ts, _ in run.swaps:
            a.axvline(ts, color="k", lw=0.8, ls=":")
    for ts, name in run.swaps:
        acc[0].annotate(f"→ {name}", (ts, 1.0), xycoords=("data", "axes fraction"), va="top", fontsize=8)
    for data, label, color in ((run.passive_acc[:, 0], "passive", "0.6"), (run.acc[:, 0], run.controller, None)):
        data = data[np.isfinite(data)]  # a passive twin that faulted: its samples before the fault
        if data.size < 2:
            continue
        f, pxx = welch(data, fs=1.0 / run.dt, nperseg=min(2048, data.size))
        psd.loglog(f[1:], pxx[1:], lw=0.8, label=label, color=color)
    psd.set(title="PSD of heave acceleration", xlabel="f [Hz]", ylabel="[(m/s²)²/Hz]")
    psd.legend(fontsize=8)
    return fig


def save_figure(fig, path, overwrite=False):
    """`fig` as the PNG file `path` (`suspension_bag.output.new_file`: an existing one replaced
    only if `overwrite`), then closed."""
    try:
        with new_file(path, overwrite) as f:
            fig.savefig(f, format="png", dpi=110)
    finally:
        plt.close(fig)


def run_figure(run, path, title, overwrite=False):
    """`draw_run` of a RunTraces, written to `path` (PNG)."""
    save_figure(draw_run(run, title), path, overwrite)


def ratio_figure(x, curves, path, xlabel, ylabel, title, logx=True, overwrite=False):
    """Ratio-to-passive curves: curves {label: (mean (k,), per-seed (s, k) or None)}; a line
    at passive = 1; the spread over seeds as a band; written to `path` (PNG)."""
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for label, (mean, seeds) in curves.items():
        line, = ax.plot(x, mean, marker="o", ms=3, label=label)
        if seeds is not None and len(seeds) > 1:
            ax.fill_between(x, np.min(seeds, axis=0), np.max(seeds, axis=0), color=line.get_color(), alpha=0.2)
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="passive")
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    save_figure(fig, path, overwrite)

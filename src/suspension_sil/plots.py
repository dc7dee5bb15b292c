"""Figures people would rather see than read: one run against passive, and the sweeps."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.signal import welch  # noqa: E402

from suspension_plant.corners import CORNERS  # noqa: E402


def run_figure(active, passive, path, title, b=0):
    """Body accelerations, strokes, strut forces of one scenario against passive, and the
    body-acceleration PSD; written to `path` (PNG)."""
    ta, tp = active.traces, passive.traces
    n = ta["heave_acc"].shape[1]
    t = np.arange(1, n + 1) * active.dt
    fig, ax = plt.subplots(3, 2, figsize=(12, 9), constrained_layout=True)
    fig.suptitle(title)
    for a, key, label in ((ax[0, 0], "heave_acc", "heave acc [m/s²]"),
                          (ax[0, 1], "roll_acc", "roll acc [rad/s²]"),
                          (ax[1, 0], "pitch_acc", "pitch acc [rad/s²] (front up +)")):
        a.plot(t, tp[key][b], lw=0.6, color="0.6", label="passive")
        a.plot(t, ta[key][b], lw=0.6, label=active.controller)
        a.set_ylabel(label)
        a.legend(loc="upper right", fontsize=8)
    for i, c in enumerate(CORNERS):
        ax[1, 1].plot(t, 1e3 * ta["stroke"][b, :, i], lw=0.6, label=c)
        ax[2, 0].plot(t, ta["strut_force"][b, :, i], lw=0.6, label=c)
    ax[1, 1].set_ylabel(f"stroke [mm] ({active.controller})")
    ax[2, 0].set_ylabel(f"strut force [N] ({active.controller})")
    for a in (ax[1, 1], ax[2, 0]):
        a.legend(loc="upper right", fontsize=8, ncol=4)
    for a in ax[:, 0].tolist() + [ax[1, 1]]:
        a.set_xlabel("t [s]")
    fs = 1.0 / active.dt
    for data, label, color in ((tp["heave_acc"][b], "passive", "0.6"), (ta["heave_acc"][b], active.controller, None)):
        f, pxx = welch(data, fs=fs, nperseg=min(2048, n))
        ax[2, 1].loglog(f[1:], pxx[1:], lw=0.8, label=label, color=color)
    ax[2, 1].set_xlabel("f [Hz]")
    ax[2, 1].set_ylabel("PSD heave acc [(m/s²)²/Hz]")
    ax[2, 1].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def ratio_figure(x, curves, path, xlabel, ylabel, title, logx=True):
    """Ratio-to-passive curves: curves {label: (mean (k,), per-seed (s, k) or None)}; a line
    at passive = 1; the spread over seeds as a band."""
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
    fig.savefig(path, dpi=110)
    plt.close(fig)

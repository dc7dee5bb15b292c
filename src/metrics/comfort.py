"""Comfort and suspension-duty metrics of one run against its passive twin (docs/model.md eq. 30).

    Jc = RMS(z_s'') / RMS(z_s''*)        Ja = RMS(a'') / RMS(a''*),   a'' = sqrt(theta''^2 + phi''^2)

`*` marks the passive run (valve closed, u = 0) driven by the same road realisation. Smaller is
better; 1 is passive. Every RMS, mean and maximum below skips the first `warmup` seconds (samples
at t_i = i dt >= warmup are kept), where the run settles from its closed-loop equilibrium. The
per-corner counters (lift-off, bump stop, valve saturation, cavitation) are taken as the plant counted them,
over the whole run.

A passive twin that reached an impossible state at t_f (its PlantFault) is a reference that ends
there, not the end of the run: Jc, Ja and the passive_* metrics are over the window where both
runs are valid, after the warm-up and before t_f (`window_s`), null if that window is empty; the
active car's own metrics stay over its whole run.

Traces are held in `Trace`, one per run, sampled at the control period dt. Per-corner arrays have
shape (n, 4), corners in the order `suspension_plant.corners.CORNERS` = (fr, fl, rl, rr).
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np

from suspension_plant.corners import N_CORNERS

from .iso2631 import F2_HZ, wk_filter

DEFAULT_WARMUP_S = 0.5

SCORE_DOCS = {
    "Jc": ("-", "heave comfort index RMS(z_s'')/RMS(z_s''*), eq. 30, over `window_s`; < 1 beats passive; "
           "null if the window is empty"),
    "Ja": ("-", "angular comfort index RMS(a'')/RMS(a''*), a'' = sqrt(theta''^2 + phi''^2), eq. 30, over `window_s`"),
    "Wk": ("-", "ISO 2631-1 Wk-weighted ratio Wk_RMS(z_s'')/Wk_RMS(z_s''*) over `window_s`: Jc as a seated person "
           "feels it (0.5 to 80 Hz weighted); null if the window is empty or the rate cannot carry the Wk band"),
    "window_s": ("s", "[t0, t1] the comparisons with passive are over: the warm-up's end to the end of the run, or "
                 "to the passive twin's fault time t_f; null if the twin faulted within the warm-up"),
    "reference_fault": ("-", "null, or {message, t} of the passive twin's impossible state at t = t_f [s] "
                        "(the active run went on to its end)"),
}

# key -> (unit, meaning). The order is the order of `compute_metrics()["metrics"]`.
METRIC_DOCS = {
    "rms_body_acc_m_s2": ("m/s^2", "RMS body heave acceleration z_s''"),
    "rms_angular_acc_rad_s2": ("rad/s^2", "RMS angular acceleration a'' = sqrt(theta''^2 + phi''^2)"),
    "rms_roll_acc_rad_s2": ("rad/s^2", "RMS roll acceleration theta''"),
    "rms_pitch_acc_rad_s2": ("rad/s^2", "RMS pitch acceleration phi''"),
    "wk_rms_m_s2": ("m/s^2", "ISO 2631-1 Wk-weighted RMS of z_s'' (body centre of mass, no seat); null at a "
                    "sample rate of 200 Hz or less (the Wk band reaches 100 Hz)"),
    "passive_rms_body_acc_m_s2": ("m/s^2", "RMS z_s''* of the passive run, over `window_s` (null if empty)"),
    "passive_rms_angular_acc_rad_s2": ("rad/s^2", "RMS a''* of the passive run, over `window_s`"),
    "passive_wk_rms_m_s2": ("m/s^2", "Wk-weighted RMS of z_s''* of the passive run, over `window_s`"),
    "rms_dyn_tyre_load_N": ("N", "per corner: RMS of F_t - static tyre load"),
    "max_dyn_tyre_load_N": ("N", "per corner: max |F_t - static tyre load| (lift-off gives the static load)"),
    "stroke_usage_rms": ("-", "per corner: RMS of |s_c| / s_c,max"),
    "stroke_usage_max": ("-", "per corner: max |s_c| / s_c,max (> 1 means the bump stop was hit)"),
    "mean_hydraulic_power_W": ("W", "mean of sum_i p_c,i u_i (net hydraulic power into the cylinders)"),
    "mean_abs_hydraulic_power_W": ("W", "mean of sum_i |p_c,i u_i| (gross hydraulic power, no credit for power returned)"),
    "liftoff_time_s": ("s", "per corner: time with the tyre off the road (whole run)"),
    "bump_stop_time_s": ("s", "per corner: time in contact with a bump stop, |s_c| > s_c,max (whole run)"),
    "valve_saturated_ticks": ("ticks", "per corner: control ticks with the valve flow at |u| = u_max (whole run)"),
    "cavitation_time_s": ("s", "per corner: time with the cylinder's oil column separated, p_c held at the "
                          "cavitation pressure while a cavity is open (whole run)"),
    "duration_s": ("s", "length of the trace, n dt"),
    "warmup_s": ("s", "initial window left out of every RMS, mean and max"),
}


@dataclass(frozen=True)
class Trace:
    """One run's traces at the control period, n samples.

    Attributes
    ----------
    dt : float
        Sample period [s] (the control period t_c).
    heave_acc : (n,) body heave acceleration z_s'' [m/s^2], up positive, gravity balanced.
    roll_acc : (n,) roll acceleration theta'' [rad/s^2].
    pitch_acc : (n,) pitch acceleration phi'' [rad/s^2] (paper sign, front up positive).
    stroke : (n, 4) piston stroke s_c [m].
    tyre_force : (n, 4) tyre force F_t [N].
    cylinder_pressure : (n, 4) cylinder pressure p_c [Pa].
    valve_flow : (n, 4) applied valve flow u [m^3/s] (after dead zone and saturation).
    liftoff_time_s : (4,) time each tyre spent off the road [s].
    bump_stop_time_s : (4,) time each strut spent on a bump stop [s].
    valve_saturated_ticks : (4,) number of ticks each valve was saturated [-].
    cavitation_time_s : (4,) time each cylinder spent cavitating [s].
    """

    dt: float
    heave_acc: np.ndarray
    roll_acc: np.ndarray
    pitch_acc: np.ndarray
    stroke: np.ndarray
    tyre_force: np.ndarray
    cylinder_pressure: np.ndarray
    valve_flow: np.ndarray
    liftoff_time_s: np.ndarray = field(default_factory=lambda: np.zeros(N_CORNERS))
    bump_stop_time_s: np.ndarray = field(default_factory=lambda: np.zeros(N_CORNERS))
    valve_saturated_ticks: np.ndarray = field(default_factory=lambda: np.zeros(N_CORNERS, dtype=np.int64))
    cavitation_time_s: np.ndarray = field(default_factory=lambda: np.zeros(N_CORNERS))

    def __post_init__(self):
        object.__setattr__(self, "dt", float(self.dt))
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"dt must be a positive period in seconds, got {self.dt}")
        n = np.shape(self.heave_acc)[0] if np.ndim(self.heave_acc) == 1 else -1
        if n < 1:
            raise ValueError(f"heave_acc must be a non-empty 1-D array, got shape {np.shape(self.heave_acc)}")
        shapes = {"heave_acc": (n,), "roll_acc": (n,), "pitch_acc": (n,),
                  "stroke": (n, N_CORNERS), "tyre_force": (n, N_CORNERS),
                  "cylinder_pressure": (n, N_CORNERS), "valve_flow": (n, N_CORNERS),
                  "liftoff_time_s": (N_CORNERS,), "bump_stop_time_s": (N_CORNERS,),
                  "valve_saturated_ticks": (N_CORNERS,), "cavitation_time_s": (N_CORNERS,)}
        for name, shape in shapes.items():
            dtype = np.int64 if name == "valve_saturated_ticks" else float
            value = np.asarray(getattr(self, name), dtype=dtype)
            if value.shape != shape:
                raise ValueError(f"Trace.{name} must have shape {shape}, got {value.shape}")
            if not np.all(np.isfinite(value)):
                # A NaN would pass silently into every RMS and then into JSON as an invalid token.
                raise ValueError(f"Trace.{name} holds non-finite values")
            object.__setattr__(self, name, value)

    @property
    def n_samples(self):
        return self.heave_acc.shape[0]

    @property
    def angular_acc(self):
        """(n,) magnitude a'' = sqrt(theta''^2 + phi''^2) [rad/s^2] of eq. 30."""
        return np.hypot(self.roll_acc, self.pitch_acc)


def _start_index(n, dt, warmup):
    """First sample kept after a warm-up of `warmup` [s]; refuses a window that leaves nothing."""
    if not (math.isfinite(warmup) and warmup >= 0.0):
        raise ValueError(f"warmup must be a non-negative time in seconds, got {warmup}")
    # The epsilon keeps a warm-up that is a whole number of ticks from dropping one extra sample.
    start = int(math.ceil(warmup / dt - 1e-9))
    if start >= n:
        raise ValueError(f"warmup {warmup} s leaves no samples of a {n * dt:g} s trace")
    return start


def rms(x, dt, warmup=DEFAULT_WARMUP_S):
    """RMS over time of `x`, shape (n,) or (n, k), after `warmup` [s]; float or (k,) array."""
    x = np.asarray(x, dtype=float)
    start = _start_index(x.shape[0], dt, warmup)
    return np.sqrt(np.mean(x[start:] ** 2, axis=0))


def _ratio(active_rms, passive_rms, what):
    if not passive_rms > 0.0:
        raise ValueError(f"passive reference has zero RMS {what}: the comfort index is undefined "
                         "(was the passive run driven by a road at all?)")
    return float(active_rms / passive_rms)


def _check_pair(active, passive):
    if not math.isclose(active.dt, passive.dt, rel_tol=1e-9):
        raise ValueError(f"active and passive traces differ in dt ({active.dt} vs {passive.dt} s)")
    if active.n_samples != passive.n_samples:
        raise ValueError(f"active and passive traces differ in length ({active.n_samples} vs "
                         f"{passive.n_samples} samples): not the same road realisation")


def jc(active, passive, warmup=DEFAULT_WARMUP_S):
    """Heave comfort index Jc = RMS(z_s'') / RMS(z_s''*) [-], docs/model.md eq. 30.

    `active`, `passive` are `Trace`s of equal dt and length; the first `warmup` [s] are skipped.
    Raises ValueError if the passive RMS is zero.
    """
    _check_pair(active, passive)
    return _ratio(rms(active.heave_acc, active.dt, warmup), rms(passive.heave_acc, passive.dt, warmup),
                  "heave acceleration")


def ja(active, passive, warmup=DEFAULT_WARMUP_S):
    """Angular comfort index Ja = RMS(a'') / RMS(a''*) [-], a'' = sqrt(theta''^2 + phi''^2), eq. 30.

    Same conventions as `jc`.
    """
    _check_pair(active, passive)
    return _ratio(rms(active.angular_acc, active.dt, warmup), rms(passive.angular_acc, passive.dt, warmup),
                  "angular acceleration")


def _weighted_rms(trace, warmup):
    """Wk-weighted RMS, None where the sample rate cannot carry the Wk band (a run at a low control
    rate still gets every other metric)."""
    if 1.0 / trace.dt <= 2.0 * F2_HZ:
        return None
    # Filter the whole trace so the warm-up also absorbs the filter's start-up transient.
    return float(rms(wk_filter(trace.heave_acc, 1.0 / trace.dt), trace.dt, warmup))


def _per_corner(values):
    return [float(v) for v in values]


#: the sampled fields of a `Trace` (the rest are whole-run counters)
SAMPLED = ("heave_acc", "roll_acc", "pitch_acc", "stroke", "tyre_force", "cylinder_pressure", "valve_flow")


def head(trace, m):
    """The first m samples of `trace` (its whole-run counters as they are)."""
    return replace(trace, **{f: getattr(trace, f)[:m] for f in SAMPLED})


def compute_metrics(active, passive, stroke_max, static_tyre_load, warmup=DEFAULT_WARMUP_S, reference_fault=None):
    """Every metric of one run against its passive twin.

    Parameters
    ----------
    active, passive : Trace
        The run and the passive run (u = 0) on the same road, equal dt and length; or, with
        `reference_fault`, `passive` holds the twin's samples before its fault only (fewer than
        `active`'s; None if none).
    stroke_max : float or (4,)
        Stroke limit s_c,max [m].
    static_tyre_load : (4,)
        Static tyre force per corner [N] (the equilibrium F_t).
    warmup : float
        Initial window [s] left out of every RMS, mean and max.
    reference_fault : None or {"message": str, "t": float}
        The passive twin's impossible state at t [s]: the comparisons with passive end there.

    Returns
    -------
    dict
        {"Jc", "Ja", "Wk", "window_s", "reference_fault", "metrics": {key: float | list}}, keys and
        units in SCORE_DOCS and METRIC_DOCS, per-corner lists in the order fr, fl, rl, rr; plain
        Python values; Jc, Ja, Wk, window_s and the passive_* metrics None if the window is empty.
    """
    dt = active.dt
    n = active.n_samples
    if reference_fault is None:
        _check_pair(active, passive)
        end, t_end = n, n * dt
    else:
        end, t_end = (0 if passive is None else passive.n_samples), float(reference_fault["t"])
        if end >= n or not math.isfinite(t_end):
            raise ValueError(f"a passive twin that faulted at t = {t_end} s has fewer samples than the run "
                             f"({end} of {n})")
    stroke_max = np.broadcast_to(np.asarray(stroke_max, dtype=float), (N_CORNERS,))
    if not np.all(stroke_max > 0.0):
        raise ValueError(f"stroke_max must be positive, got {stroke_max}")
    static_tyre_load = np.asarray(static_tyre_load, dtype=float)
    if static_tyre_load.shape != (N_CORNERS,):
        raise ValueError(f"static_tyre_load must have shape ({N_CORNERS},), got {static_tyre_load.shape}")

    start = _start_index(n, dt, warmup)
    compared = end > start  # a window where both runs are valid
    both = head(active, end) if compared and end < n else active  # the active samples compared
    dyn_load = active.tyre_force[start:] - static_tyre_load
    usage = np.abs(active.stroke[start:]) / stroke_max
    power = active.cylinder_pressure[start:] * active.valve_flow[start:]

    metrics = {
        "rms_body_acc_m_s2": float(rms(active.heave_acc, dt, warmup)),
        "rms_angular_acc_rad_s2": float(rms(active.angular_acc, dt, warmup)),
        "rms_roll_acc_rad_s2": float(rms(active.roll_acc, dt, warmup)),
        "rms_pitch_acc_rad_s2": float(rms(active.pitch_acc, dt, warmup)),
        "wk_rms_m_s2": _weighted_rms(active, warmup),
        "passive_rms_body_acc_m_s2": float(rms(passive.heave_acc, dt, warmup)) if compared else None,
        "passive_rms_angular_acc_rad_s2": float(rms(passive.angular_acc, dt, warmup)) if compared else None,
        "passive_wk_rms_m_s2": _weighted_rms(passive, warmup) if compared else None,
        "rms_dyn_tyre_load_N": _per_corner(np.sqrt(np.mean(dyn_load ** 2, axis=0))),
        "max_dyn_tyre_load_N": _per_corner(np.max(np.abs(dyn_load), axis=0)),
        "stroke_usage_rms": _per_corner(np.sqrt(np.mean(usage ** 2, axis=0))),
        "stroke_usage_max": _per_corner(np.max(usage, axis=0)),
        "mean_hydraulic_power_W": float(np.mean(np.sum(power, axis=1))),
        "mean_abs_hydraulic_power_W": float(np.mean(np.sum(np.abs(power), axis=1))),
        "liftoff_time_s": _per_corner(active.liftoff_time_s),
        "bump_stop_time_s": _per_corner(active.bump_stop_time_s),
        "valve_saturated_ticks": [int(v) for v in active.valve_saturated_ticks],
        "cavitation_time_s": _per_corner(active.cavitation_time_s),
        "duration_s": float(active.n_samples * dt),
        "warmup_s": float(warmup),
    }
    if not compared:
        return {"Jc": None, "Ja": None, "Wk": None, "window_s": None, "reference_fault": reference_fault,
                "metrics": metrics}
    # the active run's Wk RMS over the window is the one above when the window runs to the end
    weighted = (metrics["wk_rms_m_s2"] if both is active else _weighted_rms(both, warmup),
                metrics["passive_wk_rms_m_s2"])
    return {"Jc": jc(both, passive, warmup), "Ja": ja(both, passive, warmup),
            "Wk": None if None in weighted else weighted[0] / weighted[1], "window_s": [float(warmup), t_end],
            "reference_fault": reference_fault, "metrics": metrics}


def metric_table_markdown():
    """The docs table of every key (docs/metrics.md): | key | unit | meaning |, scores first."""
    rows = ["| key | unit | meaning |", "|---|---|---|"]
    for key, (unit, meaning) in {**SCORE_DOCS, **METRIC_DOCS}.items():
        # Pipes would split a cell and paired asterisks would turn into emphasis.
        meaning = meaning.replace("|", "\\|").replace("*", "\\*")
        rows.append(f"| `{key}` | {unit} | {meaning} |")
    return "\n".join(rows)


__all__ = ["DEFAULT_WARMUP_S", "METRIC_DOCS", "SAMPLED", "SCORE_DOCS", "Trace", "compute_metrics", "head",
           "ja", "jc", "metric_table_markdown", "rms"]

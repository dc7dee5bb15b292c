"""Every configuration parameter, declared once as data.

Configuration files are ROS 2 parameter YAML: the shared vehicle parameters live in the wildcard
section ``/**`` (every node sees them), the rest in one section per node. Each parameter is a
`suspension_params.Param` with its section, dotted key (ROS 2 flattens nested dicts with dots),
type, unit, one-line description and the values it accepts. The same rows validate the YAML
files here and build the ROS 2 ``ParameterDescriptor`` of every parameter a node declares
(`suspension_ros.node_base`). A new node section is only more rows.

The controller sections (``body_controller``, ``strut_controller``) hold the settings of every
registered controller and the optional ``model.<shared key>`` overrides. So the table is built
from the registry when asked (`parameters`, `sections`, `node_sections`, `params`, `lookup`),
not at import, and a controller registered later is validated like a built-in one; it is built
once for each set of registered controllers.

Names outside a section use the ``--set`` form, `qualified`: a shared key as is
(``vehicle.body_mass``), a node key prefixed with its node (``road_generator.power``).
"""

import functools
import types
from dataclasses import dataclass, replace
from typing import Callable

from road_generator.iso8608 import BLOCK_LENGTH
from suspension_controller import registry
from suspension_controller.settings import MODEL_PREFIX
from suspension_controller.settings import SECTIONS as CONTROLLER_SECTIONS
from suspension_params import FLOAT, FLOAT4, INT, NON_NEGATIVE, POSITIVE, STR, Param

SHARED = "/**"
#: the most road samples in road_generator.iso8608.BLOCK_LENGTH of an ISO 8608 road (a few
#: hundred MB and seconds to draw)
MAX_BLOCK_SAMPLES = 1_000_000


@dataclass(frozen=True)
class CrossCheck:
    """A constraint between parameters, by qualified name; ``test(*values)`` must hold."""

    names: tuple[str, ...]
    test: Callable[..., bool]
    requirement: str


def _P(section, key, type, unit, description, **accepts):
    """A row a preset must set (no default)."""
    return Param(key, type, None, unit, description, section=section, **accepts)


_PLANT_AND_VEHICLE = (
    # ---- shared by every node ("/**")
    _P(SHARED, "control_rate_hz", FLOAT, "Hz", "control rate; its period is also the road noise sample time t_c", **POSITIVE),
    _P(SHARED, "vehicle.body_mass", FLOAT, "kg", "M, sprung (body) mass", **POSITIVE),
    _P(SHARED, "vehicle.roll_inertia", FLOAT, "kg m^2", "I_x, body roll inertia about x", **POSITIVE),
    _P(SHARED, "vehicle.pitch_inertia", FLOAT, "kg m^2", "I_y, body pitch inertia about y", **POSITIVE),
    _P(SHARED, "vehicle.gravity", FLOAT, "m/s^2", "g, gravitational acceleration", **POSITIVE),
    _P(SHARED, "vehicle.corner_x", FLOAT4, "m", "x_i, strut mount x from the centre of mass (fr, fl, rl, rr)"),
    _P(SHARED, "vehicle.corner_y", FLOAT4, "m", "y_i, strut mount y from the centre of mass (fr, fl, rl, rr)"),
    _P(SHARED, "vehicle.wheel_mass", FLOAT, "kg", "m_i, unsprung mass of each wheel", **POSITIVE),
    # Ranges, here and below, a car lies well inside, chosen where the floating-point arithmetic
    # of the model would otherwise fail on the user's values (ZeroDivisionError, OverflowError):
    # l1/l2 below about 1e-8 cancels G (eq. 3) to exactly 0; an area, pressure or volume whose
    # square or power underflows divides by zero; a road gain near 1e150 overflows its variance.
    _P(SHARED, "strut.arm_l1", FLOAT, "m", "l1, strut linkage length", min=1e-3, max=10.0),
    _P(SHARED, "strut.arm_l2", FLOAT, "m", "l2, strut linkage length", min=1e-3, max=10.0),
    _P(SHARED, "strut.stroke_max", FLOAT, "m", "s_c,max, piston stroke limit (bump stops beyond)", **POSITIVE),
    _P(SHARED, "strut.piston_area", FLOAT, "m^2", "A_c, cylinder piston area", min=1e-6, max=1.0),
    _P(SHARED, "strut.dead_volume", FLOAT, "m^3", "V0, cylinder oil volume at zero stroke", **POSITIVE),
    # the held-command law divides by what the oil's compliance V/beta adds to the accumulator's:
    # nothing in floating point beyond about 1e21 Pa (steel is 1.6e11)
    _P(SHARED, "strut.bulk_modulus", FLOAT, "Pa", "beta, oil bulk modulus", **POSITIVE, max=1e12),
    _P(SHARED, "strut.cavitation_pressure", FLOAT, "Pa", "p_v, absolute cylinder pressure at which the oil column "
       "separates (vapour and gas release): held there while a cavity is open", **POSITIVE),
    _P(SHARED, "strut.viscous_friction", FLOAT, "N s/m", "eta, piston viscous friction", **NON_NEGATIVE),
    _P(SHARED, "strut.transmission", STR, "", "force transmission ratio: eq. 3's G (paper) or dl3/dΔz (virtual_work)",
       choices=("paper", "virtual_work")),
    _P(SHARED, "orifice.discharge_coefficient", FLOAT, "", "c, orifice discharge coefficient", **POSITIVE, max=1.0),
    _P(SHARED, "orifice.area", FLOAT, "m^2", "A, orifice area between accumulator and cylinder", **POSITIVE, max=1.0),
    _P(SHARED, "orifice.oil_density", FLOAT, "kg/m^3", "rho, oil density", **POSITIVE),
    _P(SHARED, "orifice.transition_pressure", FLOAT, "Pa", "p_cr, laminar-turbulent transition pressure drop",
       min=1.0, max=1e9),
    _P(SHARED, "accumulator.volume", FLOAT, "m^3", "V_T, accumulator gas volume at precharge", min=1e-6, max=10.0),
    _P(SHARED, "accumulator.precharge", FLOAT4, "Pa", "p_pr, accumulator precharge pressure per corner",
       min=1e3, max=1e9),
    _P(SHARED, "accumulator.adiabatic_index", FLOAT, "", "k_gas, adiabatic index of the accumulator gas", min=1.0),
    _P(SHARED, "tyre.width", FLOAT, "m", "W, tyre width", **POSITIVE),
    _P(SHARED, "tyre.radius", FLOAT, "m", "r_n, unloaded tyre radius", **POSITIVE),
    _P(SHARED, "tyre.pressure", FLOAT, "Pa", "p_n, tyre inflation pressure", **POSITIVE),
    _P(SHARED, "tyre.volume", FLOAT, "m^3", "V_n, tyre air volume", **POSITIVE),
    _P(SHARED, "tyre.damping", FLOAT, "N s/m", "b, tyre damping", **NON_NEGATIVE),
    _P(SHARED, "bump_stop.stiffness", FLOAT, "N/m", "end-stop stiffness along the cylinder beyond s_c,max", **NON_NEGATIVE),
    _P(SHARED, "bump_stop.damping", FLOAT, "N s/m", "end-stop damping while in contact", **NON_NEGATIVE),
    _P(SHARED, "hysteresis.mu1", FLOAT, "", "mu1, Bouc-Wen elastic share (mu1 + mu2 = 1)", **NON_NEGATIVE),
    _P(SHARED, "hysteresis.mu2", FLOAT, "", "mu2, Bouc-Wen hysteretic share (mu1 + mu2 = 1)", **NON_NEGATIVE),
    _P(SHARED, "hysteresis.gamma", FLOAT, "1/N^n", "gamma, Bouc-Wen shape parameter", **NON_NEGATIVE),
    _P(SHARED, "hysteresis.alpha", FLOAT, "1/N^n", "alpha, Bouc-Wen shape parameter", **NON_NEGATIVE),
    _P(SHARED, "hysteresis.exponent", FLOAT, "", "n, Bouc-Wen exponent", min=1.0),
    _P(SHARED, "valve.max_flow", FLOAT, "m^3/s", "u_max, valve flow saturation", **POSITIVE),
    _P(SHARED, "valve.dead_zone_left", FLOAT, "", "b_l, left dead-zone breakpoint as a fraction of u_max", min=-1.0, max=0.0),
    _P(SHARED, "valve.dead_zone_right", FLOAT, "", "b_r, right dead-zone breakpoint as a fraction of u_max", min=0.0, max=1.0),
    _P(SHARED, "valve.dead_zone_slope", FLOAT, "", "m_dz, dead-zone slope outside the breakpoints", **POSITIVE),
    # ---- plant node
    _P("plant", "substeps", INT, "", "classic RK4 substeps per control period", min=1),
    # ---- road_generator node
    _P("road_generator", "kind", STR, "", "road model", choices=("paper", "iso8608", "event")),
    _P("road_generator", "seed", INT, "", "random seed: one seed, one road", min=0),
    # at most 1e6 W: a road height of about 10 m RMS on the presets, beyond any car, and far from
    # the floating-point range the generator's sqrt(P / t_c) and the equilibrium search need
    _P("road_generator", "power", FLOAT, "W", "P, noise power of the paper road (two-sided PSD height of xi)",
       **NON_NEGATIVE, max=1e6),
    _P("road_generator", "gain", FLOAT, "m", "k_road, gain of the paper road filter", **NON_NEGATIVE, max=1.0),
    _P("road_generator", "cutoff_hz", FLOAT, "Hz", "f, cutoff of the paper road filter (eq. 29)", **POSITIVE),
    _P("road_generator", "iso_class", STR, "", "ISO 8608 road class", choices=tuple("ABCDEFGH")),
    _P("road_generator", "speed", FLOAT, "m/s", "vehicle speed over ISO 8608 roads and events", **POSITIVE),
    _P("road_generator", "track_coherence_length", FLOAT, "m", "left/right coherence length of ISO 8608 tracks", **POSITIVE),
    _P("road_generator", "event", STR, "", "road event", choices=("bump", "pothole", "step", "sine_sweep")),
    _P("road_generator", "event_height", FLOAT, "m", "bump height, pothole depth (positive), step height, sweep amplitude", **NON_NEGATIVE),
    _P("road_generator", "event_length", FLOAT, "m", "bump and pothole length along the road", **POSITIVE),
    _P("road_generator", "event_start", FLOAT, "s", "time the front axle reaches the event (sweep start)", **NON_NEGATIVE),
    _P("road_generator", "sweep_start_hz", FLOAT, "Hz", "sine sweep start frequency", **POSITIVE),
    _P("road_generator", "sweep_end_hz", FLOAT, "Hz", "sine sweep end frequency", **POSITIVE),
    _P("road_generator", "sweep_time", FLOAT, "s", "time the sine sweep takes from its start to its end frequency, held after", **POSITIVE),
    # ---- metrics node
    _P("metrics", "warmup", FLOAT, "s", "time skipped before every metric", **NON_NEGATIVE),
)


CROSS_CHECKS = (
    # ROS stamps are whole nanoseconds: tick k must be k times a whole period, exactly
    CrossCheck(("control_rate_hz",),
               lambda rate: rate >= 1.0 and rate.is_integer() and 1_000_000_000 % int(rate) == 0,
               "a whole number of hertz that divides 1e9, so that the control period is a whole number of "
               "nanoseconds (e.g. 1000, 500, 200, 2000)"),
    CrossCheck(("strut.dead_volume", "strut.piston_area", "strut.stroke_max"),
               lambda v0, area, stroke: v0 > area * stroke,
               "strut.dead_volume > strut.piston_area * strut.stroke_max "
               "(V0 > A_c s_c,max, else the oil volume reaches zero within the stroke)"),
    CrossCheck(("hysteresis.mu1", "hysteresis.mu2"),
               lambda mu1, mu2: abs(mu1 + mu2 - 1.0) <= 1e-9,
               "hysteresis.mu1 + hysteresis.mu2 = 1 within 1e-9 (keeps the small-signal gain at 1)"),
    CrossCheck(("road_generator.sweep_start_hz", "road_generator.sweep_end_hz"),
               lambda start, end: start < end,
               "road_generator.sweep_start_hz < road_generator.sweep_end_hz"),
    # an ISO 8608 road is drawn in blocks of road samples, one a tick, whatever the run's length:
    # a slow car at a high rate needs far more memory and time than any run (0.02 m/s at 1 kHz:
    # 9 GB and a minute for a 2 ms run; 2e-8 m/s: 364 TiB)
    CrossCheck(("road_generator.kind", "road_generator.speed", "control_rate_hz"),
               lambda kind, speed, rate: kind != "iso8608" or BLOCK_LENGTH * rate / speed <= MAX_BLOCK_SAMPLES,
               f"road_generator.speed / control_rate_hz >= {BLOCK_LENGTH / MAX_BLOCK_SAMPLES:g} m on an iso8608 "
               f"road (the road travelled in a tick: at most {MAX_BLOCK_SAMPLES:g} samples in {BLOCK_LENGTH:g} m "
               "of road), e.g. at least 1 m/s at 1000 Hz"),
)


def _controller_rows():
    """The body_controller and strut_controller sections: every setting of every registered
    controller (declared once, by the law classes), the optional ``model.<shared key>``
    overrides that give a controller its own model of the vehicle, and both again under
    ``<controller>.``, optional, for that controller only (`ControllerSpec.own_section`)."""
    rows = [replace(p, description=f"{p.description} (controllers: {', '.join(names)})")
            for p, names in registry.settings_table()]
    shared = [p for p in _PLANT_AND_VEHICLE if p.section == SHARED]
    for section in CONTROLLER_SECTIONS:
        models = [replace(p, section=section, key=MODEL_PREFIX + p.key, optional=True,
                          description="controller's own model: " + p.description) for p in shared]
        rows += models
        for name in registry.names():
            own = [replace(p, section=section) for p in registry.get(name).settings_table(section)]
            if own:
                rows += [replace(p, key=f"{name}.{p.key}", default=None, optional=True,
                                 description=f"controller {name} only: {p.description}") for p in own + models]
    return tuple(rows)


@dataclass(frozen=True)
class _Table:
    parameters: tuple
    sections: tuple  # in table order: the shared one first, then one per node
    node_sections: tuple
    by_section: dict


@functools.lru_cache(maxsize=4)
def _table(registered):
    """The table with the controllers registered now; `registered` (their specs) is the cache key."""
    rows = _PLANT_AND_VEHICLE + _controller_rows()
    sections = tuple(dict.fromkeys(p.section for p in rows))
    node_sections = tuple(s for s in sections if s != SHARED)
    by_section = {s: types.MappingProxyType({p.key: p for p in rows if p.section == s}) for s in sections}
    seen = set()
    for p in rows:
        name = qualified(p.section, p.key)
        if (p.section, p.key) in seen:
            raise ValueError(f"parameter {name} declared twice")
        seen.add((p.section, p.key))
        # a shared key starting with a node name would make --set names ambiguous
        if p.section == SHARED and p.key.partition(".")[0] in node_sections:
            raise ValueError(f"shared key {p.key} starts with a node name")
        if any(key.startswith(p.key + ".") for key in by_section[p.section]):
            raise ValueError(f"key {name} is also a group of other keys")
    unknown = {n for check in CROSS_CHECKS for n in check.names} - {qualified(p.section, p.key) for p in rows}
    if unknown:
        raise ValueError(f"cross check on unknown parameters {sorted(unknown)}")
    return _Table(rows, sections, node_sections, by_section)


def _current():
    return _table(tuple(registry.get(name) for name in registry.names()))


def parameters():
    """Every parameter (`Param`, section set), in table order."""
    return _current().parameters


def sections():
    """The sections in table order: the shared one first, then one per node."""
    return _current().sections


def node_sections():
    """The node sections (every section but the shared one)."""
    return _current().node_sections


def params(section):
    """{key: Param} of one section, read-only (empty for an unknown section)."""
    return _current().by_section.get(section, types.MappingProxyType({}))


def lookup(section, key):
    """The Param of ``key`` in ``section``, or None."""
    return params(section).get(key)


def qualified(section, key):
    """The ``--set`` name of a key: as is when shared, else prefixed with its node."""
    return key if section == SHARED else f"{section}.{key}"


def split_qualified(name):
    """(section, key) of a ``--set`` name: a first component naming a node targets that node."""
    head, _, rest = name.partition(".")
    if head in node_sections() and rest:
        return head, rest
    return SHARED, name


__all__ = ["CROSS_CHECKS", "CrossCheck", "SHARED", "lookup", "node_sections", "parameters", "params",
           "qualified", "sections", "split_qualified"]

"""Watching a run live in Foxglove, and the layout that shows it (live, or from the bag).

`LiveView` serves messages over the Foxglove WebSocket protocol (the Foxglove SDK's server,
subprotocol foxglove.sdk.v1): one channel per topic, carrying the raw CDR the recorder receives
with the `ros2msg` schema text the bag stores for its type (Foxglove decodes both natively), plus
`COMFORT_TOPIC`, a small typed JSON channel with the live Jc, Ja and Wk-weighted RMS values.
Nothing here imports ROS: the recorder (or the bag player) hands it bytes.

Never in the run's way. `offer` gives a message to the SDK, which queues a copy for each client
subscribed to its channel and, when a client's queue is full (a slow or stalled viewer), drops
that client's oldest message: it does not wait, so the lockstep goes on at its pace and the bag
(written before the offer) loses nothing. What a viewer lost is known only in part: the SDK
counts nothing, but logs the first time any client's queue overflows (then at most once every
30 s), so `summary` says whether a viewer lost messages, not how many.

`layout` is the Foxglove layout (the app's importable JSON) for the topics of a run: body
accelerations against the passive twin, strokes against their limits, requested and load-cell
strut forces, valve commands against u_max, tyre forces, the comfort indices and the
diagnostics. Its time axis is the receive time, which for a bag is its log time: the layout shows
a live run and its bag alike. `LAYOUT_FILE` is this layout for the paper preset, shipped with the
package; `suspension-sil run` writes the one of its own preset next to its bag.
"""

import json
import logging
import math
import threading
import time
from pathlib import Path

from metrics.comfort import rms
from metrics.iso2631 import wk_filter
from suspension_bag import message_definition, write_file
from suspension_plant.corners import CORNERS

from . import topics as T

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
COMFORT_TOPIC = "/live/comfort"
COMFORT_SCHEMA = {
    "title": "suspension_sil/LiveComfort", "type": "object",
    "description": "live comfort of the run so far; a value is null until the warm-up is over",
    "properties": {
        "tick": {"type": "integer", "description": "last control tick k taken into account"},
        "sim_time": {"type": "number", "description": "t_k = k dt [s]"},
        "Jc": {"type": "number", "description": "RMS(z_s'') / RMS(z_s''*) so far [-]"},
        "Ja": {"type": "number", "description": "RMS(a'') / RMS(a''*) so far [-]"},
        "wk_rms_m_s2": {"type": "number", "description": "ISO 2631-1 Wk-weighted RMS of z_s'' so far [m/s^2]"},
        "passive_wk_rms_m_s2": {"type": "number", "description": "the same of the passive twin [m/s^2]"},
    },
}
#: the Foxglove SDK's logger of a client whose queue overflowed (it drops that client's oldest message)
_SEND_LOSSY_LOGGER = "foxglove.websocket.connected_client.send_lossy"
#: wall time close() waits for the server to stop: a viewer that stopped reading holds the SDK's stop
#: until it disconnects, and the process must not wait for it
_STOP_WAIT_S = 1.0
#: wall time close() gives connected viewers to receive the last messages before the server stops
_LINGER_S = 0.3
LAYOUT_FILE = Path(__file__).with_name("foxglove_layout.json")


class LiveViewError(RuntimeError):
    """The live view cannot serve (a bad address, the port taken)."""


def parse_address(text):
    """(host, port) of 'PORT', 'HOST:PORT' or '[IPv6]:PORT' ('' is the default 127.0.0.1:8765; a
    bare port binds loopback)."""
    text = text.strip()
    if not text:
        return DEFAULT_HOST, DEFAULT_PORT
    host, sep, port = text.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host:
        raise ValueError(f"live view address {text!r}: write an IPv6 host in brackets, e.g. [::1]:{DEFAULT_PORT}")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"live view address {text!r}: the port {port!r} is not a number") from None
    if not 1 <= number <= 65535:
        raise ValueError(f"live view address {text!r}: the port must be within 1..65535")
    return (host if sep and host else DEFAULT_HOST), number


def address_text(host, port):
    """'HOST:PORT', the host in brackets if it is IPv6."""
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


class _Overflows(logging.Handler):
    """Notes that the SDK said a client's queue was full."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.seen = False

    def emit(self, record):
        self.seen = True


def _viewer_counter():
    """A ServerListener of the SDK that collects the ids of the clients that subscribed (the SDK
    calls every callback of its protocol: the others keep its defaults)."""
    from foxglove.websocket import ServerListener

    class Viewers(ServerListener):
        def __init__(self):
            self.ids = set()

        def on_subscribe(self, client, channel):
            self.ids.add(client.id)

    return Viewers()


class LiveView:
    """A Foxglove WebSocket server at `address` ('[HOST:]PORT', see `parse_address`) with one CDR
    channel per (topic, type) of `topics`, and with `comfort` the JSON channel COMFORT_TOPIC."""

    def __init__(self, address, topics, comfort=True, name="suspension-sil"):
        import foxglove
        from foxglove import Channel, Context

        self.host, self.port = parse_address(address)
        self.url = f"ws://{address_text(self.host, self.port)}"
        self.offered = 0
        self.sent = 0
        self._viewers = _viewer_counter()
        self._overflows = _Overflows()
        self._logger = logging.getLogger(_SEND_LOSSY_LOGGER)
        self._logger.setLevel(logging.INFO)
        self._logger.addHandler(self._overflows)
        self._context = Context()
        try:
            self._server = foxglove.start_server(name=name, host=self.host, port=self.port, context=self._context,
                                                 server_listener=self._viewers)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own types; say where it could not serve
            self._logger.removeHandler(self._overflows)
            raise LiveViewError(f"cannot serve the live view on {address_text(self.host, self.port)}: {exc}") from None
        self._channels = {}
        for topic, type_name in topics:
            self.add_topic(topic, type_name)
        self._comfort = Channel(COMFORT_TOPIC, schema=COMFORT_SCHEMA, context=self._context) if comfort else None
        self._closed = False

    def add_topic(self, topic, type_name):
        """Serve `topic` (pkg/msg/Type) too: one recorded from now on (a controller set that joined)."""
        from foxglove import Channel, Schema
        self._channels[topic] = Channel(topic, schema=Schema(name=type_name, encoding="ros2msg",
                                                             data=message_definition(type_name).encode()),
                                        message_encoding="cdr", context=self._context)

    def offer(self, topic, cdr_bytes, log_time_ns):
        """Serve one message of `topic` to whoever subscribed to it; never waits."""
        if self._closed:
            return
        channel = self._channels[topic]
        self.offered += 1
        if channel.has_sinks():
            self.sent += 1
            channel.log(cdr_bytes, log_time=log_time_ns)

    def offer_comfort(self, tick, dt, jc, ja, active_heave, passive_heave, warmup, log_time_ns):
        """Serve the live comfort at tick `tick` (logged at `log_time_ns`, the bag's time base): Jc
        and Ja as the recorder computed them, and the Wk-weighted RMS of the heave accelerations
        `active_heave`, `passive_heave` (per tick, (n + 1,), tick k at index k) over ticks 1..tick,
        the samples of the report's trace, after `warmup` [s]."""
        if self._closed:
            return
        self.offered += 1
        if not self._comfort.has_sinks():
            return  # the Wk filter over the whole run so far is work only a viewer wants
        self.sent += 1
        message = {"tick": int(tick), "sim_time": tick * dt, "Jc": _finite(jc), "Ja": _finite(ja),
                   "wk_rms_m_s2": _wk_rms(active_heave[1:tick + 1], dt, warmup),
                   "passive_wk_rms_m_s2": _wk_rms(passive_heave[1:tick + 1], dt, warmup)}
        self._comfort.log(json.dumps(message, allow_nan=False).encode(), log_time=log_time_ns)

    def summary(self):
        """What the view served: its url, how many clients subscribed, the messages offered and
        those sent to at least one viewer, whether a viewer lost messages (exact) and how many
        (unknown: None)."""
        return {"url": self.url, "viewers": len(self._viewers.ids), "offered": self.offered, "sent": self.sent,
                "viewer_lost_messages": self._overflows.seen, "viewer_lost_count": None}

    def close(self):
        """Stop serving (again: nothing). Connected viewers get a moment for the last messages; a
        viewer that stopped reading is not waited for."""
        if self._closed:
            return
        self._closed = True
        if self._viewers.ids:
            time.sleep(_LINGER_S)
        stopping = threading.Thread(target=self._server.stop, name="live view stop", daemon=True)
        stopping.start()
        stopping.join(_STOP_WAIT_S)
        self._logger.removeHandler(self._overflows)


def summary_text(summary):
    """One line of a `LiveView.summary()`."""
    return (f"live view on {summary['url']}: {summary['viewers']} viewer(s), {summary['sent']} of "
            f"{summary['offered']} messages sent to viewers, "
            + ("a viewer lost messages (it did not keep up)" if summary["viewer_lost_messages"]
               else "no viewer lost a message"))


def _finite(x):
    return float(x) if math.isfinite(x) else None


def _wk_rms(trace, dt, warmup):
    """Wk-weighted RMS of `trace` after `warmup` [s] as the report computes it (None while the warm-up
    leaves no sample, or at a control rate too low for the Wk band)."""
    try:
        return float(rms(wk_filter(trace, 1.0 / dt), dt, warmup))
    except ValueError:
        return None


# ---------------------------------------------------------------- the layout

#: a colour per corner, (fr, fl, rl, rr), and the passive twin's
_CORNER_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")
_PASSIVE_COLOUR = "#9e9e9e"
_LIMIT_COLOUR = "#000000"


def _series(value, label, colour):
    return {"value": value, "label": label, "color": colour, "enabled": True, "timestampMethod": "receiveTime"}


def _plot(title, series, y_label=""):
    return {"foxglovePanelTitle": title, "paths": series, "showLegend": True, "legendDisplay": "floating",
            "showXAxisLabels": True, "showYAxisLabels": True, "isSynced": True, "xAxisVal": "timestamp",
            "yAxisLabel": y_label}


def _limits(value, name):
    """Reference lines at -value and +value (a number as a plot series is a horizontal line)."""
    return [_series(repr(float(sign * value)), f"{'+' if sign > 0 else '-'}{name}", _LIMIT_COLOUR) for sign in (1, -1)]


def _split(direction, first, second, percentage=50.0):
    return {"direction": direction, "first": first, "second": second, "splitPercentage": percentage}


def _grid(ids):
    """Panels in two rows of (about) equal share."""
    half = (len(ids) + 1) // 2
    return _split("column", _row(ids[:half]), _row(ids[half:]))


def _row(ids):
    if len(ids) == 1:
        return ids[0]
    return _split("row", ids[0], _row(ids[1:]), 100.0 / len(ids))


def _comfort_value(key):
    return f'{T.COMFORT}.status[:]{{name=="comfort"}}.values[:]{{key=="{key}"}}.value'


def layout(config):
    """The Foxglove layout (the app's importable JSON, as a dict) of a run of `config` (a loaded
    configuration: its stroke limit and valve saturation draw the limit lines)."""
    stroke_max, u_max = config.shared["strut.stroke_max"], config.shared["valve.max_flow"]
    body = {}
    for key, (field, title, unit) in {"heave": ("linear.z", "heave z_s''", "m/s²"),
                                      "roll": ("angular.x", "roll θ''", "rad/s²"),
                                      "pitch": ("angular.y", "pitch -φ'' (REP 103: nose down positive)", "rad/s²")}.items():
        body[f"Plot!{key}"] = _plot(f"{title} [{unit}]: active against the passive twin", [
            _series(f"/body/accel.accel.{field}", "active", _CORNER_COLOURS[0]),
            _series(f"{T.PASSIVE_ACCEL}.accel.{field}", "passive", _PASSIVE_COLOUR)], unit)
    body["Plot!comfort"] = _plot("comfort indices so far (1 = passive)", [
        _series(_comfort_value("Jc"), "Jc", _CORNER_COLOURS[0]), _series(_comfort_value("Ja"), "Ja", _CORNER_COLOURS[1]),
        _series("1", "passive", _PASSIVE_COLOUR)])
    struts = {
        "Plot!stroke": _plot("strokes s_c [m] against ±s_c,max", [
            _series(f"{T.corner_topic(c, T.STRUT_STATE)}.position[0]", c, colour)
            for c, colour in zip(CORNERS, _CORNER_COLOURS)] + _limits(stroke_max, "s_c,max"), "m"),
        "Plot!valve": _plot("valve commands u [m³/s] against ±u_max", [
            _series(f"{T.corner_topic(c, T.VALVE_COMMAND)}.velocity[0]", c, colour)
            for c, colour in zip(CORNERS, _CORNER_COLOURS)] + _limits(u_max, "u_max"), "m³/s"),
        "Plot!tyre": _plot("tyre forces F_t [N]", [
            _series(f"/{T.PLANT_CORNERS}.effort[{i}]", c, colour)
            for i, (c, colour) in enumerate(zip(CORNERS, _CORNER_COLOURS))], "N"),
    }
    forces = {f"Plot!force_{c}": _plot(f"{c} strut force [N]: requested F_r and load cell F_s", [
        _series(f"{T.corner_topic(c, T.REQUESTED_FORCE)}.effort[0]", "F_r requested", _PASSIVE_COLOUR),
        _series(f"{T.corner_topic(c, T.STRUT_STATE)}.effort[0]", "F_s load cell", colour)], "N")
        for c, colour in zip(CORNERS, _CORNER_COLOURS)}
    comfort = {
        "Plot!comfort_live": _plot("live view only: Wk-weighted RMS heave so far [m/s²]", [
            _series(f"{COMFORT_TOPIC}.wk_rms_m_s2", "active", _CORNER_COLOURS[0]),
            _series(f"{COMFORT_TOPIC}.passive_wk_rms_m_s2", "passive", _PASSIVE_COLOUR)], "m/s²"),
        "DiagnosticSummary!nodes": {"foxglovePanelTitle": "nodes", "topicToRender": T.DIAGNOSTICS, "minLevel": 0,
                                    "pinnedIds": [], "hardwareIdFilter": "", "sortByLevel": False},
        "DiagnosticStatusPanel!plant": {"foxglovePanelTitle": "plant", "topicToRender": T.DIAGNOSTICS,
                                        "selectedHardwareId": "suspension_sil", "selectedName": "/plant",
                                        "collapsedSections": []},
        "DiagnosticStatusPanel!comfort": {"foxglovePanelTitle": "comfort", "topicToRender": T.COMFORT,
                                          "selectedHardwareId": "suspension_sil", "selectedName": "comfort",
                                          "collapsedSections": []},
    }
    tabs = [("body", body), ("struts", struts), ("strut forces", forces), ("comfort and diagnostics", comfort)]
    config_by_id = {"Tab!main": {"activeTabIdx": 0, "tabs": [{"title": title, "layout": _grid(list(panels))}
                                                             for title, panels in tabs]}}
    for _, panels in tabs:
        config_by_id.update(panels)
    return {"configById": config_by_id, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": "Tab!main"}


def write_layout(path, config, overwrite=False):
    """Write `layout(config)` as JSON to `path` (`suspension_bag.output.new_file`: an existing
    file replaced only if `overwrite`)."""
    write_file(path, json.dumps(layout(config), indent=1, ensure_ascii=False) + "\n", overwrite)

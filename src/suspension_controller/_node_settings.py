"""Controller settings as ROS 2 parameters (used by the body and strut nodes only).

A law's `SETTINGS` become node parameters with the law's description, unit and range; their values
come from the configuration's section (``body_controller`` / ``strut_controller``) when the
loaded files have one, else from the law's defaults; ``model.*`` overrides of the section are
passed through to the controller's own model.
"""

from suspension_sil.rosnode import LocalParam

from . import registry
from .settings import controller_model, own_settings


def chosen_controller(node, who):
    """(name, LocalParam) of the controller a node runs: read from its `controller` parameter
    before the law's settings can be declared, refused with the known names if unknown."""
    node.declare_parameter("controller", "sliding")
    name = node.get_parameter("controller").value
    if name not in registry.names():
        raise SystemExit(f"{who}: unknown controller {name!r}; known: {', '.join(registry.names())}")
    node.undeclare_parameter("controller")
    return name, LocalParam("controller", name, "controller under test", choices=registry.names())


def setting_params(spec, section, config):
    """LocalParams for the settings of `spec` in `section`, defaults from the config."""
    from suspension_sil import schema
    given = config.nodes.get(section, {})
    declared = schema.params(section)  # declared from the schema already
    out = []
    for s in spec.settings_table(section):
        if s.key in declared:
            continue
        value = given.get(s.key, s.default)
        if s.choices is None:
            value = float(value)
        desc = f"{s.description} [{s.unit}] range {s.range_text}"
        lp = LocalParam(s.key, value, desc, choices=s.choices)
        lp.check = (lambda v, s=s: s.check(v))  # the law's own check, open bounds included
        if s.choices is None:
            lp.low, lp.high = s.low, s.high
        out.append(lp)
    return out


def build_law(node, section, make, changes=None):
    """(spec, law) for a node: the controller named by its `controller` parameter, its own model
    and the settings as the node's parameters hold them (with `changes` {key: value} applied).
    Raises ValueError from the law for settings it refuses."""
    spec = registry.get(node.param("controller"))
    given = dict(node.config.nodes.get(section, {}))
    model = controller_model(node.config.shared, given)
    settings = own_settings(given)
    for s in spec.settings_table(section):
        settings[s.key] = node.param(s.key)
    settings.update(changes or {})
    return spec, make(spec, model, settings)


class LawSwap:
    """Run-time change of a controller setting: checked by building the law with it (refused with
    the law's reason), applied by building a new law that resets itself from its first measurement
    (the registry's bumpless take-over)."""

    def __init__(self, node, section, make):
        self.node, self.section, self.make = node, section, make
        self.pending = None
        keys = {s.key for s in registry.get(node.param("controller")).settings_table(section)}
        self.keys = keys

    def check(self, changes):
        mine = {k: v for k, v in changes.items() if k in self.keys}
        if not mine:
            return None
        try:
            _, law = build_law(self.node, self.section, self.make, mine)
        except (ValueError, KeyError) as exc:
            return f"{', '.join(mine)}: refused by the law: {exc}"
        self.pending = law
        return None

    def take(self, law):
        """The law to use for the next tick."""
        if self.pending is not None:
            law, self.pending = self.pending, None
        return law


class TickPairs:
    """A controller node's two inputs per tick (e.g. odometry and acceleration), held until the
    tick has both (or only the first, when the second is not `needed`), released in tick order."""

    def __init__(self, needed=True):
        self.needed = needed
        self.pending = {}

    def put(self, tick, slot, msg):
        self.pending.setdefault(tick, [None, None])[slot] = msg

    def complete(self):
        """(tick, first, second) of every complete tick, oldest first, each once."""
        for k in sorted(self.pending):
            first, second = self.pending[k]
            if first is None or (self.needed and second is None):
                continue
            del self.pending[k]
            yield k, first, second


class ControllerPlumbing:
    """What the body and strut nodes share around their law: runtime setting changes through
    `self.swap`, per-tick input pairing through `self.inputs`, and holding every tick back until
    `publishers_matched()` says the subscribers of its outputs are there (then `process()`)."""

    def start_inputs(self, needed=True):
        self.inputs = TickPairs(needed)
        self.ready = False
        self._gate = self.create_timer(0.01, self.check_ready, clock=self.steady)

    def check_parameter_change(self, changes):
        return self.swap.check(changes)

    def check_ready(self):
        if self.publishers_matched():
            self.ready = True
            self._gate.cancel()
            self.process()

    def on_input(self, slot, msg):
        self.inputs.put(self.msgs.tick(msg), slot, msg)
        if self.ready:
            self.process()


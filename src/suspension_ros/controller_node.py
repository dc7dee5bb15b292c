"""What the body and strut nodes share around their law: the node-local parameters of a
controller node, the law built from the node's parameters, run-time setting changes, input
pairing per tick, and the lifecycle.

A law's settings are parameters of the configuration schema (`suspension_config.schema`, which
holds every registered controller's settings with their law's defaults), so `node_base` declares
them with the rest of the node's section, the entries scoped to the node's controller
(``<controller>.<key>``) in place of the shared ones; ``model.*`` overrides of the section are
passed through to the controller's own model.
"""


from rclpy.lifecycle import TransitionCallbackReturn

from suspension_controller import registry
from suspension_controller.settings import controller_model, own_settings
from suspension_params import BOOL, STR, Param
from suspension_ros.fault_injection import FaultSpecError, parse_faults, received
from suspension_ros.tick_inputs import TickPairs


def lifecycle_params():
    """The node-local parameters every controller node has beside its law's settings."""
    return [Param("autostart", BOOL, True, "", "configure and activate the node as soon as it is up (false: wait "
                  "for lifecycle transitions on <node>/change_state)"),
            Param("faults", STR, "", "", "injected faults of received topics, ';'-separated specs "
                  "TOPIC[.FIELD]:key=value,... (suspension_ros.fault_injection)")]


def chosen_controller(node, who):
    """(name, its `controller` Param) of the controller a node runs: read from its `controller`
    parameter before the node's parameters are declared, refused with the known names if unknown.
    Read once per node: the node's section values and its parameter table both ask."""
    chosen = getattr(node, "_chosen_controller", None)
    if chosen is None:
        node.declare_parameter("controller", "sliding")
        name = node.get_parameter("controller").value
        if name not in registry.names():
            raise SystemExit(f"{who}: unknown controller {name!r}; known: {', '.join(registry.names())}")
        node.undeclare_parameter("controller")
        chosen = node._chosen_controller = (name, Param("controller", STR, name, "", "controller under test",
                                                        choices=registry.names()))
    return chosen


def build_law(node, section, make, changes=None):
    """(spec, law) for a node: the controller named by its `controller` parameter, its own model
    and the settings as the node's parameters hold them (with `changes` {key: value} applied).
    Raises ValueError from the law for settings it refuses."""
    spec = registry.get(node.param("controller"))
    given = spec.own_section(section, node.config.nodes.get(section, {}))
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


class ControllerPlumbing:
    """What the body and strut nodes share around their law.

    Managed (lifecycle) nodes: configure builds the law from the parameters (refused with the
    law's reason), activate starts computing and publishing with a fresh law, which resets itself
    from its first measurement (bumpless take-over), deactivate stops both (an inactive
    lifecycle publisher drops), cleanup drops the law. With `autostart` (default) a node
    configures and activates itself as soon as it is up. An active node of a standby set
    computes every tick from the same measurements as the selected set (tracking mode); the
    plant decides, at a tick boundary, whose commands it applies.

    Also: runtime setting changes through `self.swap`, per-tick input pairing through
    `self.inputs`, the received-topic faults of `faults`, and holding every tick back until the
    subscribers of its outputs (`graph_publisher`) are there (then `process()`)."""

    def section_values(self, section, values):
        # the node runs one controller: its `<controller>.<key>` entries are its parameters `<key>`
        if section != self.SECTION:
            return values
        name, _ = chosen_controller(self, section)
        return registry.get(name).own_section(section, values)

    def start_inputs(self, topics, needed=True):
        """`topics`: the names of the node's two inputs (slot 0, slot 1), for fault injection."""
        self.inputs = TickPairs(needed)
        self.computing = False
        try:
            specs = parse_faults(self.param("faults"))
        except FaultSpecError as exc:
            raise SystemExit(f"{self.get_fully_qualified_name()}: parameter faults: {exc}") from None
        self.faults_in = [received(specs, t, self.n) if t else None for t in topics]
        self.open_when_discovered(self.process, 0.01)
        if self.param("autostart"):
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                # activating an unconfigured node would raise rcl's "transition is not registered"
                raise SystemExit(f"{self.get_fully_qualified_name()}: configure refused: {self.refused}")
            self.trigger_activate()

    def received_values(self, slot, k, values):
        """The input values of tick k the law uses (after the injected faults of that input)."""
        faults = self.faults_in[slot]
        return values if faults is None else faults.receive(k, values)

    # ---------------------------------------------------------------- lifecycle
    def on_configure(self, state):
        try:
            self.spec, self.law = build_law(self, self.SECTION, self.make)
        except (ValueError, KeyError) as exc:
            self.refused = str(exc)
            self.get_logger().error(f"configure refused: {exc}")
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        self.spec, self.law = build_law(self, self.SECTION, self.make)  # fresh: resets from its first input
        self.inputs.clear()
        self.computing = True
        self.get_logger().info(f"active: {self.param('controller')}")
        return super().on_activate(state)

    def on_deactivate(self, state):
        self.computing = False
        self.inputs.clear()
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        self.law = None
        return TransitionCallbackReturn.SUCCESS

    def lifecycle_state(self):
        return self._state_machine.current_state[1]

    # ---------------------------------------------------------------- ticks
    def check_parameter_change(self, changes):
        return self.swap.check(changes)

    def on_input(self, slot, k, values):
        """Input `slot` of tick k came, its values read (`tick_cdr.TickCdr.reader`)."""
        if not self.computing:
            if k >= self.n:  # a set that is not running still ends with the run
                self.finish()
            return
        if not self.inputs.put(k, slot, values):
            if slot == 1:
                self.late_second_input(k)
            return
        if self.ready:
            self.process()

    def late_second_input(self, k):
        """The second input of a tick that was computed without it came after all."""

    def status(self):
        level, message, values = super().status()
        values.update(lifecycle=self.lifecycle_state(), controller=self.param("controller"))
        return level, message, values

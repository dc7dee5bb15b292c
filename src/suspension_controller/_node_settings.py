"""Controller settings as ROS 2 parameters (used by the body and strut nodes only).

A law's `SETTINGS` become node parameters with the law's description, unit and range; their values
come from the configuration's section (``body_controller`` / ``strut_controller``) when the
loaded files have one, else from the law's defaults; ``model.*`` overrides of the section are
passed through to the controller's own model.
"""

from suspension_sil.rosnode import LocalParam

from . import registry
from .settings import MODEL_PREFIX, controller_model


def setting_params(spec, section, config):
    """LocalParams for the settings of `spec` in `section`, defaults from the config."""
    given = config.nodes.get(section, {})
    out = []
    for s in spec.settings_table(section):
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


def build_law(node, section, make):
    """(spec, model, settings) for a node: the controller named by its `controller` parameter,
    its own model and the settings as the node's parameters hold them."""
    spec = registry.get(node.param("controller"))
    given = dict(node.config.nodes.get(section, {}))
    model = controller_model(node.config.shared, given)
    settings = {k: v for k, v in given.items() if not k.startswith(MODEL_PREFIX)}
    for s in spec.settings_table(section):
        settings[s.key] = node.param(s.key)
    return spec, make(spec, model, settings)

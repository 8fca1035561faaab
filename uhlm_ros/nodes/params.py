"""Declaring and validating the tables of :mod:`uhlm_ros.params` on a node."""
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter

from sim_node.run import declare, one_line


def _overrides(node):
    """The start-up values (-p, params files) rclpy holds for ``node``, by name."""
    return getattr(node, '_parameter_overrides', None) or {}


def apply_aliases(node, aliases):
    """Start-up values given under an earlier name (``aliases``: {old: new}) become the new
    name's, with a one-line warning each; both names given is refused (ValueError)."""
    overrides = _overrides(node)
    for old, new in aliases.items():
        if old not in overrides:
            continue
        if new in overrides:
            raise ValueError('parameter %s is given twice (as %s and %s)' % (new, old, new))
        overrides[new] = Parameter(new, value=overrides.pop(old).value)
        node.get_logger().warning('parameter %s is now %s (the old name is read for one '
                                  'release)' % (old, new))


def unknown_overrides(node):
    """Names given at start-up that ``node`` never declared (they have no effect)."""
    return sorted(name for name in _overrides(node)
                  if not node.has_parameter(name) and not name.startswith('qos_overrides.'))


def declare_all(node, table):
    """Declare every parameter of ``table`` on ``node``; return {name: value}.

    Values given at start-up (params file, -p) that fail their check raise ValueError: a node
    must not start on a configuration it would refuse at run time.
    """
    values = {}
    for p in table:
        value = declare(node, p.name, p.default, p.descriptor())  # wrong type: one line
        reason = p.check(value)
        if reason:
            raise ValueError(reason)
        values[p.name] = value
    return values


def make_validator(table, rebuild=None):
    """An on-set-parameters callback: refuse values failing their check or ``rebuild``.

    ``rebuild(changes)`` gets {name: value} of the accepted change and may raise ValueError to
    refuse it (for checks across parameters); it applies the change when it returns.
    """
    by_name = {p.name: p for p in table}

    def callback(parameters):
        changes = {}
        for param in parameters:
            spec = by_name.get(param.name)
            if spec is None:
                continue
            reason = spec.check(param.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            changes[param.name] = param.value
        if rebuild is not None and changes:
            try:
                rebuild(changes)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            except Exception as exc:    # noqa: B902 - never let a set_parameters kill the node
                return SetParametersResult(successful=False,
                                           reason='refused: %s' % one_line(exc))
        return SetParametersResult(successful=True)

    return callback


def help_rows(table):
    """(name, default, description) rows of ``table`` for a node's --help."""
    return [(p.name, p.default, p.description) for p in table]

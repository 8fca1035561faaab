"""Declaring and validating the tables of :mod:`uhlm_ros.params` on a node."""
from rcl_interfaces.msg import SetParametersResult

from sim_node.run import declare, one_line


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

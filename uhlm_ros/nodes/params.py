"""Typed, described, validated ROS parameters from one table per node."""
from dataclasses import dataclass
import math

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)


@dataclass(frozen=True)
class Param:
    """One parameter: its type is the type of ``default``."""

    name: str
    default: object
    description: str
    min: float = None
    max: float = None
    choices: tuple = None
    read_only: bool = False

    def descriptor(self):
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if isinstance(self.default, bool):
            pass
        elif isinstance(self.default, int) and (self.min is not None or self.max is not None):
            d.integer_range = [IntegerRange(
                from_value=int(self.min if self.min is not None else -2**62),
                to_value=int(self.max if self.max is not None else 2**62), step=0)]
        elif isinstance(self.default, float) and (self.min is not None or self.max is not None):
            d.floating_point_range = [FloatingPointRange(
                from_value=float(self.min if self.min is not None else -1e300),
                to_value=float(self.max if self.max is not None else 1e300), step=0.0)]
        if self.choices:
            d.additional_constraints = 'one of: ' + ', '.join(self.choices)
        return d

    def check(self, value):
        """A reason why ``value`` is refused, or '' when it is fine."""
        if isinstance(value, float) and not math.isfinite(value):
            return '%s must be finite' % self.name
        if self.min is not None and isinstance(value, (int, float)) and value < self.min:
            return '%s must be >= %s, got %s' % (self.name, self.min, value)
        if self.max is not None and isinstance(value, (int, float)) and value > self.max:
            return '%s must be <= %s, got %s' % (self.name, self.max, value)
        if self.choices and value not in self.choices:
            return '%s must be one of %s, got %r' % (self.name, ', '.join(self.choices), value)
        return ''


def declare_all(node, table):
    """Declare every parameter of ``table`` on ``node``; return {name: value}.

    Values given at start-up (params file, -p) that fail their check raise ValueError: a node
    must not start on a configuration it would refuse at run time.
    """
    values = {}
    for p in table:
        node.declare_parameter(p.name, p.default, p.descriptor())
        value = node.get_parameter(p.name).value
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
        return SetParametersResult(successful=True)

    return callback

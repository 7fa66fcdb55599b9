"""
Declare a node's parameters in one place, with descriptors, and refuse bad values by name.

A node lists its parameters as :class:`Param` specs (name, default, description, range,
choices, read-only) and calls :func:`declare`: every parameter gets a ParameterDescriptor
that rclpy enforces (ranges and read-only, for remote ``ros2 param set`` too), the values are
read back once, and anything wrong raises :class:`ParameterError` with a one-line message
that names the parameter and the value, so the node refuses to start with that line.

Live changes go through :func:`on_set`, which checks choices and lets the node validate the
whole new configuration (e.g. rebuild a frozen config class) before accepting it.

Helpers map frozen dataclasses (the cores' configuration classes) to parameters and back:
:func:`dataclass_params` and :func:`build_dataclass`.
"""

import dataclasses
import math
import typing

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterAlreadyDeclaredException,
)
from rclpy.parameter import Parameter


class ParameterError(ValueError):
    """A parameter value the node refuses (the message names parameter and value)."""


_TYPES = {
    'double': (ParameterType.PARAMETER_DOUBLE, Parameter.Type.DOUBLE),
    'integer': (ParameterType.PARAMETER_INTEGER, Parameter.Type.INTEGER),
    'bool': (ParameterType.PARAMETER_BOOL, Parameter.Type.BOOL),
    'string': (ParameterType.PARAMETER_STRING, Parameter.Type.STRING),
    'double_array': (ParameterType.PARAMETER_DOUBLE_ARRAY, Parameter.Type.DOUBLE_ARRAY),
    'integer_array': (ParameterType.PARAMETER_INTEGER_ARRAY, Parameter.Type.INTEGER_ARRAY),
    'string_array': (ParameterType.PARAMETER_STRING_ARRAY, Parameter.Type.STRING_ARRAY),
}


@dataclasses.dataclass(frozen=True)
class Param:
    """
    One parameter of a node.

    Attributes
    ----------
    name : str
        Parameter name (dots for groups, e.g. ``aadrc.l1``).
    default : object
        Default value; its Python type sets the parameter type unless ``kind`` is given
        (float -> double, int -> integer, bool, str, list/tuple -> an array).
    description : str
        What it is, with its unit in brackets.
    read_only : bool
        Refuse changes after start (where a live change would be unsafe).
    low, high : float or int, optional
        Inclusive range, enforced by rclpy.
    choices : tuple of str, optional
        Allowed string values.
    kind : str, optional
        ``'double'``, ``'integer'``, ``'bool'``, ``'string'``, ``'double_array'``,
        ``'integer_array'`` or ``'string_array'``.

    """

    name: str
    default: object
    description: str
    read_only: bool = False
    low: typing.Optional[float] = None
    high: typing.Optional[float] = None
    choices: typing.Optional[tuple] = None
    kind: typing.Optional[str] = None

    def type_name(self):
        """Return the parameter type name (see ``kind``)."""
        if self.kind is not None:
            return self.kind
        value = self.default
        if isinstance(value, bool):
            return 'bool'
        if isinstance(value, int):
            return 'integer'
        if isinstance(value, float):
            return 'double'
        if isinstance(value, str):
            return 'string'
        if isinstance(value, (list, tuple)) and value:
            first = value[0]
            if isinstance(first, str):
                return 'string_array'
            if isinstance(first, int) and not isinstance(first, bool) \
                    and all(isinstance(v, int) for v in value):
                return 'integer_array'
            return 'double_array'
        raise TypeError(f'parameter {self.name}: give kind= for default {value!r}')

    def descriptor(self):
        """Return the ParameterDescriptor rclpy enforces."""
        kind = self.type_name()
        text = self.description
        if self.choices:
            text += ' One of: ' + ', '.join(self.choices) + '.'
        d = ParameterDescriptor(name=self.name, type=_TYPES[kind][0], description=text,
                                read_only=self.read_only)
        if self.choices:
            d.additional_constraints = 'one of: ' + ', '.join(self.choices)
        if self.low is not None or self.high is not None:
            if kind in ('double', 'double_array'):
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(-math.inf if self.low is None else self.low),
                    to_value=float(math.inf if self.high is None else self.high), step=0.0)]
            elif kind in ('integer', 'integer_array'):
                d.integer_range = [IntegerRange(
                    from_value=int(-2 ** 63 if self.low is None else self.low),
                    to_value=int(2 ** 63 - 1 if self.high is None else self.high), step=0)]
        return d

    def check(self, value):
        """Return the value converted to plain Python, or raise ParameterError."""
        kind = self.type_name()
        if value is None:
            value = [] if kind.endswith('_array') else self.default
        if kind.endswith('_array'):
            value = list(value)
        if kind in ('double', 'double_array'):
            items = value if isinstance(value, list) else [value]
            for item in items:
                if isinstance(item, float) and not math.isfinite(item):
                    raise ParameterError(f'parameter {self.name}={value!r}: must be finite')
        if self.choices and value not in self.choices:
            raise ParameterError(f'parameter {self.name}={value!r}: must be one of '
                                 f'{", ".join(self.choices)}')
        return value


def _one_line(error):
    return ' '.join(str(error).split())


def declare(node, params):
    """
    Declare parameters with their descriptors and return their values.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    params : sequence of Param
        The node's parameters.

    Returns
    -------
    dict
        Name -> value (plain Python: float, int, bool, str, list).

    Raises
    ------
    ParameterError
        A value from the command line or a parameters file has the wrong type, is out of
        range, not finite or not one of the choices (one line naming parameter and value).

    """
    values = {}
    for spec in params:
        kind = spec.type_name()
        default = spec.default
        if kind.endswith('_array'):
            default = list(default) if default else _TYPES[kind][1]
        try:
            parameter = node.declare_parameter(spec.name, default, spec.descriptor())
        except ParameterAlreadyDeclaredException:
            parameter = node.get_parameter(spec.name)
        except InvalidParameterTypeException:
            given = _override(node, spec.name)
            hint = ''
            if kind == 'double' and isinstance(given, int):
                hint = f' (write {given}.0 for a double)'
            raise ParameterError(f'parameter {spec.name}={given!r}: expected a {kind}{hint}') \
                from None
        except InvalidParameterValueException as error:
            raise ParameterError(f'parameter {spec.name}={_override(node, spec.name)!r}: '
                                 f'{_range_text(spec)} ({_one_line(error)})') from None
        values[spec.name] = spec.check(parameter.value)
    return values


def _override(node, name):
    override = node._parameter_overrides.get(name)
    return getattr(override, 'value', override)


def _range_text(spec):
    return f'must be in [{spec.low}, {spec.high}]'


def on_set(node, params, accept):
    """
    Install a parameter-change callback that checks choices and asks the node to accept.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    params : sequence of Param
        Its parameters (for choices and finiteness).
    accept : callable
        ``accept(changes: dict) -> str or None``: apply the new values or return why not.

    """
    specs = {spec.name: spec for spec in params}

    def callback(parameters):
        changes = {}
        for parameter in parameters:
            spec = specs.get(parameter.name)
            if spec is None:
                continue
            try:
                changes[parameter.name] = spec.check(parameter.value)
            except ParameterError as error:
                return SetParametersResult(successful=False, reason=str(error))
        if not changes:
            return SetParametersResult(successful=True)
        reason = accept(changes)
        return SetParametersResult(successful=reason is None, reason=reason or '')

    node.add_on_set_parameters_callback(callback)


# ------------------------------------------------------------------ frozen dataclasses <-> params

def _flatten(value):
    if isinstance(value, (list, tuple)):
        out = []
        for item in value:
            out.extend(_flatten(item))
        return out
    return [value]


def _shape(value):
    if isinstance(value, (list, tuple)):
        return (len(value),) + (_shape(value[0]) if value else ())
    return ()


def dataclass_params(instance, prefix, describe=None, read_only=()):
    """
    Return a Param per field of a frozen configuration dataclass (nested ones recursively).

    Fields whose names start with ``_`` are skipped; matrices (nested tuples) become flat
    double arrays in row-major order.

    Parameters
    ----------
    instance : dataclass instance
        The defaults.
    prefix : str
        Parameter name prefix (e.g. ``'aadrc'``).
    describe : callable, optional
        ``describe(field_name) -> str``; default: the field name and its type.
    read_only : collection of str
        Field names whose parameters are read-only.

    Returns
    -------
    list of Param
        The specs.

    """
    specs = []
    for field in dataclasses.fields(instance):
        if field.name.startswith('_') or not field.init:
            continue
        value = getattr(instance, field.name)
        name = f'{prefix}.{field.name}'
        if dataclasses.is_dataclass(value):
            specs.extend(dataclass_params(value, name, describe, read_only))
            continue
        text = describe(field.name) if describe else ''
        shape = _shape(value)
        if len(shape) >= 2:
            text = (text + f' ({" x ".join(map(str, shape))} matrix, row-major)').strip()
        default = [float(v) for v in _flatten(value)] if shape else value
        if isinstance(default, int) and not isinstance(default, bool) and isinstance(
                field.default, float):
            default = float(default)
        kind = 'double_array' if shape else None
        specs.append(Param(name, default, text or field.name, field.name in read_only,
                           kind=kind))
    return specs


def build_dataclass(cls, instance, values, prefix):
    """
    Build a configuration from parameter values (the class validates; its errors pass).

    Parameters
    ----------
    cls : type
        The dataclass.
    instance : dataclass instance
        The defaults (gives nested classes and matrix shapes).
    values : dict
        Parameter name -> value.
    prefix : str
        The prefix used with :func:`dataclass_params`.

    Returns
    -------
    object
        ``cls(**fields)``.

    """
    fields = {}
    for field in dataclasses.fields(instance):
        if field.name.startswith('_') or not field.init:
            continue
        default = getattr(instance, field.name)
        name = f'{prefix}.{field.name}'
        if dataclasses.is_dataclass(default):
            fields[field.name] = build_dataclass(type(default), default, values, name)
            continue
        if name not in values:
            continue
        value = values[name]
        shape = _shape(default)
        if len(shape) == 1:
            value = tuple(value)
        elif len(shape) == 2:
            rows, cols = shape
            if len(value) != rows * cols:
                raise ParameterError(f'parameter {name}={list(value)!r}: expected {rows} x '
                                     f'{cols} = {rows * cols} values (row-major)')
            value = tuple(tuple(value[r * cols:(r + 1) * cols]) for r in range(rows))
        fields[field.name] = value
    return cls(**fields)

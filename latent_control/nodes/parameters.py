"""Declare a node's parameters once, from a described table, and read them back."""

from dataclasses import dataclass

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.parameter import Parameter

_TYPES = {
    bool: Parameter.Type.BOOL,
    int: Parameter.Type.INTEGER,
    float: Parameter.Type.DOUBLE,
    str: Parameter.Type.STRING,
}
_ARRAY_TYPES = {
    str: Parameter.Type.STRING_ARRAY,
    float: Parameter.Type.DOUBLE_ARRAY,
    int: Parameter.Type.INTEGER_ARRAY,
    bool: Parameter.Type.BOOL_ARRAY,
}


@dataclass(frozen=True)
class Param:
    """
    One parameter: name, default, description, and for lists the element type.

    ``choices`` (for strings) and ``minimum`` (for numbers) are checked by
    :func:`declare_parameters`, which raises ``ValueError`` naming the parameter.
    """

    name: str
    default: object
    description: str
    element_type: type = None
    choices: tuple = None
    minimum: float = None
    read_only: bool = False


def _ptype(spec):
    if isinstance(spec.default, (list, tuple)):
        element = spec.element_type
        if element is None:
            element = type(spec.default[0]) if spec.default else str
        return _ARRAY_TYPES[element]
    return _TYPES[type(spec.default)]


def declare_parameters(node, specs):
    """
    Declare every parameter of ``specs`` on ``node`` and return their values.

    Parameters
    ----------
    node : rclpy.node.Node
        The node to declare on.
    specs : sequence of Param
        The node's parameter table.

    Returns
    -------
    dict
        name -> value (lists as Python lists, an integer given for a float as float).

    Raises
    ------
    ValueError
        If a value is outside ``choices`` or below ``minimum``.

    """
    values = {}
    for spec in specs:
        ptype = _ptype(spec)
        # Doubles accept integers too (``-p rate:=100``): dynamic typing, then coerced.
        # String choices such as 'true'/'false' come from ``-p x:=false`` as a bool:
        # dynamic typing, then the bool is spelled as the choice it names.
        boolish = (spec.choices is not None and ptype == Parameter.Type.STRING
                   and {'true', 'false'} <= set(spec.choices))
        dynamic = ptype == Parameter.Type.DOUBLE or boolish
        descriptor = ParameterDescriptor(
            description=spec.description, read_only=spec.read_only,
            dynamic_typing=dynamic, type=0 if dynamic else ptype.value)
        if isinstance(spec.default, (list, tuple)) and not spec.default:
            node.declare_parameter(spec.name, ptype, descriptor)
            param = node.get_parameter_or(spec.name, Parameter(spec.name, ptype, []))
            value = param.value if param.value is not None else []
        else:
            default = spec.default
            if ptype == Parameter.Type.DOUBLE_ARRAY:
                default = [float(v) for v in default]
            elif isinstance(default, tuple):
                default = list(default)
            node.declare_parameter(spec.name, default, descriptor)
            value = node.get_parameter(spec.name).value
        if dynamic and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if boolish and isinstance(value, bool):
            value = 'true' if value else 'false'
        if boolish and not isinstance(value, str):
            raise ValueError(f'parameter {spec.name!r} must be one of {list(spec.choices)}, '
                             f'got {value!r}')
        if dynamic and not boolish and not isinstance(value, float):
            raise ValueError(f'parameter {spec.name!r} must be a number, got {value!r}')
        if isinstance(value, tuple):
            value = list(value)
        if hasattr(value, 'tolist'):
            value = value.tolist()
        if spec.choices is not None and value not in spec.choices:
            raise ValueError(
                f'parameter {spec.name!r} must be one of {list(spec.choices)}, got {value!r}')
        if spec.minimum is not None and value < spec.minimum:
            raise ValueError(
                f'parameter {spec.name!r} must be >= {spec.minimum}, got {value!r}')
        values[spec.name] = value
    return values

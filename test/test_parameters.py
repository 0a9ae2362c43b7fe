"""Declared parameter tables: types, coercions and the checks behind clear errors."""

from latent_control.nodes.parameters import declare_parameters, Param
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

SPECS = (
    Param('rate', 100.0, 'Hz', minimum=1.0),
    Param('robot', 'lwr', 'which robot', choices=('lwr', 'bimanual_arms')),
    Param('use_recorder', 'auto', 'auto, true or false', choices=('auto', 'true', 'false')),
    Param('joints', [], 'names', element_type=str),
    Param('initial', [0.0, 1.0], 'posture'),
    Param('count', 3, 'how many', minimum=0),
)


def _declare(ros_context, name, **overrides):
    node = Node(name, context=ros_context.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])
    try:
        return declare_parameters(node, SPECS)
    finally:
        node.destroy_node()


def test_defaults(ros_context):
    values = _declare(ros_context, 'p_defaults')
    assert values == {'rate': 100.0, 'robot': 'lwr', 'use_recorder': 'auto', 'joints': [],
                      'initial': [0.0, 1.0], 'count': 3}


def test_overrides_and_coercions(ros_context):
    values = _declare(ros_context, 'p_over', rate=50, use_recorder=False,
                      joints=['a', 'b'], initial=[2.0, 3.0])
    assert values['rate'] == 50.0 and isinstance(values['rate'], float)
    assert values['use_recorder'] == 'false'
    assert values['joints'] == ['a', 'b'] and values['initial'] == [2.0, 3.0]
    assert _declare(ros_context, 'p_true', use_recorder=True)['use_recorder'] == 'true'


@pytest.mark.parametrize('overrides, match', [
    ({'robot': 'kuka'}, "'robot' must be one of"),
    ({'rate': 0.5}, "'rate' must be >= 1.0"),
    ({'count': -1}, "'count' must be >= 0"),
    ({'rate': 'fast'}, "'rate' must be a number"),
    ({'use_recorder': 'maybe'}, "'use_recorder' must be one of"),
])
def test_bad_values_raise_naming_the_parameter(ros_context, overrides, match):
    with pytest.raises(ValueError, match=match):
        _declare(ros_context, 'p_bad', **overrides)

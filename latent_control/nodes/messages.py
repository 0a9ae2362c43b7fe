"""Conversions between ROS messages and numpy arrays (no validation logic here)."""

import numpy as np
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

# joint_states: best effort, keep last 10 (rclpy's sensor-data profile), which a
# reliable publisher also matches.
JOINT_STATES_QOS = qos_profile_sensor_data
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def joint_state(names, positions, stamp=None, velocities=None):
    """
    Build a JointState.

    Parameters
    ----------
    names : sequence of str, length D
        Joint (or latent axis) names.
    positions : array_like, shape (D,)
        Positions, radians (or latent units).
    stamp : builtin_interfaces.msg.Time or None
        Header stamp; None leaves it zero.
    velocities : array_like, shape (D,), or None
        Optional rates.

    Returns
    -------
    sensor_msgs.msg.JointState

    """
    msg = JointState()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.name = list(names)
    msg.position = np.asarray(positions, dtype=float).tolist()
    if velocities is not None:
        msg.velocity = np.asarray(velocities, dtype=float).tolist()
    return msg

"""Conversions between ROS messages and numpy arrays (no validation logic here)."""

from array import array

import numpy as np
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

# joint_states: best effort, keep last 10 (rclpy's sensor-data profile), which a
# reliable publisher also matches.
JOINT_STATES_QOS = qos_profile_sensor_data
# Streamed commands (joint_command, latent_command) and the policy's latent_state
# input: reliable as the interface contract says, but keep-last 1. A command older than
# the newest one is worthless to a controller, and a deeper reliable queue only turns a
# scheduling hiccup into latency that every later command inherits (measured: p99
# 24 ms at 200 Hz with depth 10). Depth 1 drops the stale ones instead.
COMMAND_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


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


def float_array(values):
    """
    Return ``values`` as an ``array.array('d')`` for a message's float64 sequence field.

    Assigning an ``array('d')`` skips the per-element type and range checks the
    generated setters run on a list (the cheapest way to fill ``position`` at 1 kHz).

    Parameters
    ----------
    values : numpy.ndarray, shape (K,)
        Float values.

    Returns
    -------
    array.array
        Type code ``'d'``, length K.

    """
    return array('d', np.ascontiguousarray(values, dtype=float).tobytes())

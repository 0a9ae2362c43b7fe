"""Conversions between ROS messages and numpy arrays (no validation logic here)."""

from array import array
import math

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


class CachedExtractor:
    """
    ``joint_map.extract`` for a stream whose messages repeat the same names.

    The name lookup runs once per distinct ``name`` list; later messages with the same
    names only convert and place the values. A posture with a non-finite value (or a
    changed name list, or mismatched lengths) takes ``joint_map.extract`` itself, so
    results and ``RejectedInput`` errors are exactly the library's.

    Parameters
    ----------
    joint_map : latent_control.joint_map.JointMap
        The target order, D names.
    allow_subset : bool
        As ``JointMap.extract``: absent joints are NaN.

    """

    def __init__(self, joint_map, allow_subset=False):
        self.joint_map = joint_map
        self.allow_subset = bool(allow_subset)
        self._names = None
        self._index = None
        self._identity = False
        self._template = np.full(len(joint_map), np.nan)

    def extract(self, names, positions):
        """
        Return the values of ``positions`` in the map's order.

        Parameters
        ----------
        names : list of str, length K
            ``msg.name``.
        positions : sequence of float, length K
            ``msg.position`` (``array('d')`` or list).

        Returns
        -------
        numpy.ndarray, shape (D,)
            A new array (NaN for absent joints when ``allow_subset``).

        Raises
        ------
        latent_control.joint_map.RejectedInput
            As ``JointMap.extract``.

        """
        if names != self._names or len(positions) != len(names):
            return self._slow(names, positions)
        vals = np.array(positions, dtype=float)
        # the sum of finite values is finite unless it overflows; then the slow path
        # decides (inf - inf and nan propagate)
        if not math.isfinite(vals.sum()):
            return self.joint_map.extract(names, positions, allow_subset=self.allow_subset)
        if self._identity:
            return vals
        out = self._template.copy()
        out[self._index] = vals
        return out

    def _slow(self, names, positions):
        q = self.joint_map.extract(names, positions, allow_subset=self.allow_subset)
        idx = self.joint_map.index(names, allow_subset=self.allow_subset)
        self._names = list(names)
        self._index = idx
        self._identity = len(idx) == len(self.joint_map) and bool(
            np.array_equal(idx, np.arange(len(idx))))
        return q

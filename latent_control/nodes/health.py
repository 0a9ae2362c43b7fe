"""
Health reporting shared by every node.

Rejection counters, ``/diagnostics`` and the JSON ``~/status`` topic (transient-local,
so a late subscriber gets the latest).
"""

import json
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

OK = 0
WARN = 1
ERROR = 2
_LEVEL_BYTES = {OK: DiagnosticStatus.OK, WARN: DiagnosticStatus.WARN,
                ERROR: DiagnosticStatus.ERROR}
_LEVEL_NAMES = {OK: 'ok', WARN: 'warn', ERROR: 'error'}

STATUS_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        reliability=ReliabilityPolicy.RELIABLE)


class Health:
    """
    Counters, level and message of one node, published on a timer and on change.

    Parameters
    ----------
    node : rclpy.node.Node
    period : float
        Seconds between periodic ``/diagnostics`` messages.
    warn_throttle : float
        Minimum seconds between two logged warnings for the same rejection reason.
    refresh : callable or None
        Called with no arguments before every publication, to update fields that are
        too costly to keep current at every message (the sim_driver's ``max_error``).

    """

    def __init__(self, node, *, period=1.0, warn_throttle=2.0, refresh=None):
        self._node = node
        self._refresh = refresh
        self._warn_throttle = float(warn_throttle)
        self._last_warn = {}
        self.level = OK
        self.message = 'starting'
        self.counters = {}
        self.rejections = {}
        self.fields = {}
        self._diag_pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._status_pub = node.create_publisher(String, '~/status', STATUS_QOS)
        self._timer = node.create_timer(period, self.publish)

    def reject(self, topic, reason, detail=''):
        """Count one rejected input on ``topic`` and log a throttled warning."""
        key = f'{topic}:{reason}'
        self.rejections[key] = self.rejections.get(key, 0) + 1
        now = time.monotonic()
        if now - self._last_warn.get(key, -1e9) >= self._warn_throttle:
            self._last_warn[key] = now
            self._node.get_logger().warning(
                f'rejected message on {topic}: {reason} {detail} '
                f'({self.rejections[key]} so far)')

    def count(self, name, increment=1):
        """Add ``increment`` to the named counter."""
        self.counters[name] = self.counters.get(name, 0) + increment

    def set(self, level, message, publish=True, **fields):  # noqa: A003 - reads as health.set
        """Set level (OK/WARN/ERROR), message and extra status fields."""
        self.level = level
        self.message = str(message)
        self.fields.update(fields)
        if publish:
            self.publish()

    def status_dict(self):
        """Return the status as a JSON-serialisable dict."""
        return {
            'node': self._node.get_fully_qualified_name(),
            'level': _LEVEL_NAMES[self.level],
            'message': self.message,
            'counters': dict(self.counters),
            'rejections': dict(self.rejections),
            'rejected_total': int(sum(self.rejections.values())),
            **self.fields,
        }

    def publish(self):
        """Publish ``/diagnostics`` and ``~/status`` now."""
        if self._refresh is not None:
            self._refresh()
        status = self.status_dict()
        diag = DiagnosticStatus()
        diag.level = _LEVEL_BYTES[self.level]
        diag.name = self._node.get_fully_qualified_name()
        diag.message = self.message
        diag.hardware_id = self._node.get_name()
        values = [KeyValue(key='rejected_total', value=str(status['rejected_total']))]
        values += [KeyValue(key=f'rejected/{k}', value=str(v))
                   for k, v in sorted(self.rejections.items())]
        values += [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counters.items())]
        values += [KeyValue(key=k, value=json.dumps(v) if not isinstance(v, str) else v)
                   for k, v in sorted(self.fields.items())]
        diag.values = values
        array = DiagnosticArray()
        array.header.stamp = self._node.get_clock().now().to_msg()
        array.status = [diag]
        self._diag_pub.publish(array)
        self._status_pub.publish(String(data=json.dumps(status, default=_jsonable)))


def _jsonable(value):
    if hasattr(value, 'tolist'):
        return value.tolist()
    return str(value)

"""
The ``recorder`` node: records demonstrations from ``joint_states`` into a data set file.

Topics
------
- subscribes ``joint_states`` (``sensor_msgs/JointState``, sensor-data QoS);
- publishes ``~/status`` (JSON, transient local) and ``/diagnostics``.

Services (``std_srvs/Trigger``; ``message`` is JSON on success)
--------------------------------------------------------------
- ``~/start``: open a new continuous sequence; every following ``joint_states``
  message (at most one per ``min_interval``) is appended to it. Fails while a
  sequence is open, before any posture was received, or when the file is unusable.
- ``~/stop``: close the sequence, write the file, answer ``{"sequence", "frames",
  "postures"}``. Fails when not recording.
- ``~/capture``: record the latest posture as one keyframe, write the file, then
  answer ``{"index", "postures"}``. Fails with no posture yet, a posture older
  than ``max_age``, while a sequence is being recorded, or when the file is
  unusable.
- ``~/clear``: move the file aside to ``<dataset_path>.backup-<UTC time>`` and
  start an empty data set. Fails while recording. Also the way out of a corrupt file.

Parameters
----------
``dataset_path`` (str), ``joints`` (str[]: names to record; default all names of the
first message, fixed thereafter; when given, other joints in the messages are
ignored), ``min_interval`` (s between two recorded frames of a sequence, by stamp),
``flush_interval`` (s between two writes of a sequence being recorded; 0 writes
every frame), ``max_age`` (s, oldest posture ``~/capture`` accepts).

Durability
----------
Every change is written with :meth:`latent_control.dataset.Dataset.save` (write,
fsync, rename, fsync of the directory). Keyframes, ``~/stop`` and ``~/clear`` are on
disk before the service answers, so nothing acknowledged is ever lost. Frames of a
sequence being recorded are written every ``flush_interval`` seconds (default
0.1 s): a SIGKILL loses at most the frames of that last interval, never a whole
file. A restarted recorder continues the data set it finds; a sequence that was
open when the process died keeps its frames and is reported as
``interrupted_sequence``.

"""

import json
from pathlib import Path
import time

from latent_control.dataset import clear_file, Dataset, DatasetFileError
from latent_control.joint_map import JointMap, RejectedInput
from latent_control.nodes.health import ERROR, Health, OK, WARN
from latent_control.nodes.parameters import declare_parameters, Param
from latent_control.nodes.runner import run_node
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

# joint_states: best effort like the sensor-data profile (so any publisher matches) but
# a deeper queue: at 500 Hz the profile's 5 messages are 10 ms, less than one
# scheduling hiccup on a loaded 2-core machine.
JOINT_STATES_SUB_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                                  durability=DurabilityPolicy.VOLATILE)

PARAMS = (
    Param('dataset_path', 'dataset.npz', 'Data set file (written atomically on every change).'),
    Param('joints', [], 'Joint names to record (default: every name of the first message).',
          element_type=str),
    Param('min_interval', 0.0, 'Minimum seconds (by message stamp) between recorded frames.',
          minimum=0.0),
    Param('flush_interval', 0.1, 'Seconds between writes while a sequence is recorded '
          '(0: write every frame).', minimum=0.0),
    Param('max_age', 1.0, 'Oldest posture (s since receipt) that ~/capture records.',
          minimum=0.0),
)


def _stamp_seconds(msg, node):
    stamp = msg.header.stamp
    if stamp.sec == 0 and stamp.nanosec == 0:
        return node.get_clock().now().nanoseconds * 1e-9
    return stamp.sec + stamp.nanosec * 1e-9


class RecorderNode(Node):
    """
    Record keyframes and sequences of postures from ``joint_states`` (see module doc).

    Parameters
    ----------
    **kwargs
        Forwarded to ``rclpy.node.Node`` (``context``, ``parameter_overrides``, ...).

    """

    def __init__(self, node_name='recorder', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, PARAMS)
        self.path = Path(self.params['dataset_path']).expanduser()
        self.health = Health(self)
        self.data = Dataset()
        self.usable = True
        self.problem = ''
        self.interrupted = None
        self._fixed_joints = list(self.params['joints'])
        self._map = None
        self._latest = None  # (posture (D,), stamp s, receipt monotonic s)
        self._last_frame_stamp = None
        self._dirty = False
        self._last_save = 0.0
        self._open_file()
        self.create_subscription(JointState, 'joint_states', self._on_joint_states,
                                 JOINT_STATES_SUB_QOS)
        self.create_service(Trigger, '~/start', self._on_start)
        self.create_service(Trigger, '~/stop', self._on_stop)
        self.create_service(Trigger, '~/capture', self._on_capture)
        self.create_service(Trigger, '~/clear', self._on_clear)
        flush = self.params['flush_interval']
        self.create_timer(flush if flush > 0 else 0.1, self._flush)
        self._report()

    # ------------------------------------------------------------- file state
    def _open_file(self):
        try:
            self.data = Dataset.load_or_new(self.path)
        except DatasetFileError as exc:
            self._unusable(f'cannot read data set: {exc}; call ~/clear to move it aside')
            return
        if self.data.open_sequence is not None:
            self.interrupted = self.data.open_sequence
            self.get_logger().warning(
                f'sequence {self.interrupted} was still open when the last recorder '
                f'stopped; its {self.data.sequence_length(self.interrupted)} postures are kept')
            self.data.discard_open_sequence()
        if self._fixed_joints:
            if self.data.joint_names is not None and self.data.joint_names != self._fixed_joints:
                self._unusable(f'parameter joints {self._fixed_joints} differ from the joints '
                               f'{self.data.joint_names} of {self.path}; call ~/clear or '
                               'change dataset_path')
                return
            self.data.set_joint_names(self._fixed_joints)
        if self.data.joint_names is not None:
            self._map = JointMap(self.data.joint_names)
        if len(self.data):
            self.get_logger().info(f'continuing {self.path}: {self.data.summary()}')

    def _unusable(self, problem):
        self.usable = False
        self.problem = problem
        self.get_logger().error(problem)

    def _save(self):
        self.data.save(self.path)
        self._dirty = False
        self._last_save = time.monotonic()

    def _flush(self):
        if self._dirty and self.usable:
            try:
                self._save()
            except OSError as exc:
                self.health.count('write_errors')
                self.get_logger().error(f'cannot write {self.path}: {exc}')
            self._report(publish=False)

    def _report(self, publish=True):
        level = OK if self.usable else ERROR
        if self.usable and sum(self.health.rejections.values()):
            level = WARN
        if not self.usable:
            message = self.problem
        elif self.data.open_sequence is not None:
            message = f'recording sequence {self.data.open_sequence}'
        else:
            message = f'idle, {len(self.data)} postures'
        current = self.data.open_sequence
        self.health.set(
            level, message, publish=publish, recording=current is not None,
            sequence=current,
            frames=self.data.sequence_length(current) if current is not None else 0,
            dataset_path=str(self.path), joint_names=self.data.joint_names or [],
            interrupted_sequence=self.interrupted, **self.data.summary())

    # ------------------------------------------------------------- input
    def _extract(self, msg):
        if len(msg.name) != len(msg.position):
            raise RejectedInput('length_mismatch',
                                f'{len(msg.name)} names but {len(msg.position)} positions')
        if self._fixed_joints:
            index = {n: i for i, n in enumerate(msg.name)}
            if len(index) != len(msg.name):
                raise RejectedInput('duplicate_name', 'a joint name appears twice')
            missing = [n for n in self._fixed_joints if n not in index]
            if missing:
                raise RejectedInput('missing_name', f'missing joints {missing}')
            q = np.array([msg.position[index[n]] for n in self._fixed_joints], dtype=float)
            if not np.all(np.isfinite(q)):
                raise RejectedInput('non_finite', 'non-finite positions')
            return q
        if self._map is None:
            names = list(msg.name)
            probe = JointMap(names) if names and len(set(names)) == len(names) else None
            if probe is None:
                raise RejectedInput('empty' if not names else 'duplicate_name',
                                    'cannot fix the joints from this message')
            q = probe.extract(msg.name, msg.position)
            self.data.set_joint_names(names)
            self._map = probe
            self.get_logger().info(f'recording joints {names}')
            return q
        return self._map.extract(msg.name, msg.position)

    def _on_joint_states(self, msg):
        try:
            q = self._extract(msg)
        except RejectedInput as exc:
            self.health.reject('joint_states', exc.reason, exc.detail)
            return
        stamp = _stamp_seconds(msg, self)
        self._latest = (q, stamp, time.monotonic())
        if self.data.open_sequence is None or not self.usable:
            return
        if (self._last_frame_stamp is not None
                and stamp - self._last_frame_stamp < self.params['min_interval']):
            return
        self.data.append_frame(q, stamp)
        self._last_frame_stamp = stamp
        self._dirty = True
        if self.params['flush_interval'] <= 0:
            self._flush()

    # ------------------------------------------------------------- services
    def _answer(self, response, success, message):
        response.success = bool(success)
        response.message = message if isinstance(message, str) else json.dumps(message)
        self._report()
        return response

    def _on_start(self, request, response):
        if not self.usable:
            return self._answer(response, False, self.problem)
        if self.data.open_sequence is not None:
            return self._answer(response, False,
                                f'already recording sequence {self.data.open_sequence}')
        if self._latest is None:
            return self._answer(response, False, 'no joint_states received yet')
        seq = self.data.begin_sequence()
        self._last_frame_stamp = None
        try:
            self._save()
        except OSError as exc:
            self.data.discard_open_sequence()
            return self._answer(response, False, f'cannot write {self.path}: {exc}')
        self.get_logger().info(f'recording sequence {seq}')
        return self._answer(response, True, {'sequence': seq, 'postures': len(self.data)})

    def _on_stop(self, request, response):
        if self.data.open_sequence is None:
            return self._answer(response, False, 'not recording')
        seq, frames = self.data.end_sequence()
        try:
            self._save()
        except OSError as exc:
            return self._answer(response, False, f'cannot write {self.path}: {exc}')
        self.get_logger().info(f'sequence {seq}: {frames} frames, {len(self.data)} postures')
        return self._answer(response, True,
                            {'sequence': seq, 'frames': frames, 'postures': len(self.data)})

    def _on_capture(self, request, response):
        if not self.usable:
            return self._answer(response, False, self.problem)
        if self.data.open_sequence is not None:
            return self._answer(response, False, f'recording sequence '
                                f'{self.data.open_sequence}; call ~/stop before ~/capture')
        if self._latest is None:
            return self._answer(response, False, 'no joint_states received yet')
        q, stamp, received = self._latest
        age = time.monotonic() - received
        if age > self.params['max_age']:
            return self._answer(response, False, f'latest joint_states is {age:.2f} s old '
                                f'(max_age {self.params["max_age"]} s)')
        index = self.data.append_keyframe(q, stamp)
        try:
            self._save()
        except OSError as exc:
            self.data = Dataset.load_or_new(self.path, self.data.joint_names)
            return self._answer(response, False, f'cannot write {self.path}: {exc}')
        return self._answer(response, True, {'index': index, 'postures': len(self.data)})

    def _on_clear(self, request, response):
        if self.data.open_sequence is not None:
            return self._answer(response, False, 'recording; call ~/stop before ~/clear')
        try:
            backup = clear_file(self.path)
        except OSError as exc:
            return self._answer(response, False, f'cannot move {self.path} aside: {exc}')
        removed = len(self.data)
        self.data = Dataset(self._fixed_joints or None)
        self._map = JointMap(self._fixed_joints) if self._fixed_joints else None
        self.usable = True
        self.problem = ''
        self.interrupted = None
        try:
            self._save()
        except OSError as exc:
            return self._answer(response, False, f'cannot write {self.path}: {exc}')
        self.get_logger().info(f'cleared {removed} postures (backup: {backup})')
        return self._answer(response, True, {'removed': removed,
                                             'backup': None if backup is None else str(backup)})


def main(args=None):
    """Run the recorder node (console script ``recorder``)."""
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

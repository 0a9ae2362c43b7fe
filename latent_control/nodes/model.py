"""
The ``model`` node: fits the GPLVM on the recorded data set and serves it online.

Topics
------
- subscribes ``joint_states`` (sensor-data QoS) and publishes ``latent_state``: the
  latent point of each posture (``sensor_msgs/JointState`` with names
  ``latent_0 ... latent_{Q-1}``, ``header.stamp`` copied from the input,
  ``header.frame_id`` = ``latent_frame``), encoder from parameter ``encoder``;
- subscribes ``latent_command`` (JointState of latent axes; an empty ``name`` with
  Q positions is read in axis order) and publishes the decoded posture on
  ``joint_command`` unless its predictive variance exceeds ``max_variance``
  (then nothing is sent and ``variance_rejections`` is counted). Format from
  ``command_format``: ``joint_state`` (JointState, stamp copied),
  ``float64_multi_array`` (``std_msgs/Float64MultiArray``, values in the order of
  ``joints``; remap ``joint_command`` to ``/<controller>/commands``) or
  ``joint_trajectory`` (a one-point ``trajectory_msgs/JointTrajectory`` reached
  after ``trajectory_time`` s; its header stamp is zero, "start now", as
  joint_trajectory_controller expects);
- publishes ``~/latent_map`` (``nav_msgs/OccupancyGrid``, transient local) and
  ``~/demonstrations`` (``visualization_msgs/MarkerArray``, transient local) for
  RViz, both in frame ``latent_frame`` with one latent unit drawn as one metre:
  the grid covers the latent points' bounding box plus ``map_margin`` on each side
  in ``map_cells`` x ``map_cells`` square cells (x = ``latent_0``, y = ``latent_1``;
  for Q > 2 the slice through the mean of the other coordinates; not published
  for Q = 1); each cell holds ``round(100 * min(v / max_variance, 1))`` with ``v``
  the variance the gate uses (see ``variance_relative``), so 100
  ("occupied", black in RViz's map scheme) is exactly where the variance gate
  refuses commands and 0 is where the model is certain. The markers show keyframes
  as a sphere list (namespace ``keyframes``) and each sequence as a line strip
  (namespace ``sequences``, id = sequence index), at z = ``latent_2`` (or 0);
- ``~/status`` (JSON, transient local) and ``/diagnostics``: model state, counters,
  rejections, ``model_version`` (incremented whenever a new model is served) and
  ``model_stamp`` (unix time it was saved), which the policy node watches.

Services (``std_srvs/Trigger``)
-------------------------------
- ``~/fit``: fit on ``dataset_path`` on a worker thread, save to ``model_path``
  atomically (temporary file, ``os.replace``; the data set's joint names are in the
  file's metadata, ``model.metadata_['joint_names']``, so model and names are one
  file), then serve the new model; answers
  with a JSON summary (N, D, Q, log_likelihood, init, seconds, iterations, and with
  a warm start ``warm_start.moved_rms`` / ``moved_max``: how far the latent points of
  the postures already in the previous model moved, in latent units). While it
  runs, the previous model keeps serving ``latent_state`` and ``joint_command``;
  a failed fit (or a process stopped mid-fit) leaves it, and its file, in place.
  Fails with no data, fewer than 3 postures, or while another fit runs.
- ``~/load``: reload ``model_path``. A missing or corrupt file gives a clear error
  on ``/diagnostics`` and ``~/status``; the node stays up (and keeps the model it
  had, if any).

Parameters
----------
``dataset_path``, ``model_path``, ``latent_dim`` (2), ``init`` (``pca`` | ``mds`` |
``isomap`` | ``random`` | ``lines`` | ``best``), ``max_iter`` (500), ``seed``,
``template_prior`` (false; sequences are resampled to ``sequence_length`` postures
first, 0 = their median length), ``sparse`` (``auto``: the sparse GPLVM of
:mod:`latent_control.sparse_gplvm` above ``SPARSE_ABOVE`` = 2,000 postures, the full
one up to it; ``true`` / ``false`` force it) with ``n_inducing`` (100),
``warm_start`` (true: a data set that grew is fitted from the current model's latent
points for the postures it already had and the encoder's points for the new ones;
false: from ``init``),
``encoder`` (``gp`` | ``ml`` | ``gp+ml`` | ``ll``), ``max_variance`` (0.5) and
``variance_relative`` (true): the gate compares ``max_variance`` with the predictive
variance divided by the prior variance ``k(z, z)`` (signal variance + bias: 0 on the
data, -> 1 far from it), or with the raw predictive variance (normalised data
units) when false, ``command_format``, ``joints`` (output joints and their
order; default the model's), ``trajectory_time``, ``latent_frame``, ``map_cells``,
``map_margin``, ``threads`` (BLAS threads of this process, default 1; see
:mod:`latent_control.blas_threads`), ``joint_states_depth`` (100: every posture is
encoded through scheduling hiccups; 1: only the newest, for control loops).

"""

import json
import math
import os
from pathlib import Path
import sys
import threading
import time

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from latent_control.blas_threads import set_blas_threads
from latent_control.dataset import Dataset
from latent_control.joint_map import JointMap, latent_names, RejectedInput
from latent_control.nodes.deferred import call_on_executor, create_deferred_service, Deferred
from latent_control.nodes.health import ERROR, Health, OK, WARN
from latent_control.nodes.messages import CachedExtractor, COMMAND_QOS, float_array
from latent_control.nodes.parameters import declare_parameters, Param
from latent_control.nodes.runner import run_node
from nav_msgs.msg import OccupancyGrid
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray


COMMAND_FORMATS = ('joint_state', 'float64_multi_array', 'joint_trajectory')
ENCODER_CHOICES = ('gp', 'ml', 'gp+ml', 'll')
LATENT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

# joint_states: best effort like the sensor-data profile (so any publisher matches) with
# the depth of parameter joint_states_depth: by default deeper than the profile's 5 (at
# 500 Hz those are 10 ms, less than one scheduling hiccup on a loaded 2-core machine);
# 1 in a control loop, where a queue of stale postures is only latency.

PARAMS = (
    Param('dataset_path', 'dataset.npz', 'Data set file written by the recorder.'),
    Param('model_path', 'model.npz', 'Model file (written atomically by ~/fit).'),
    Param('latent_dim', 2, 'Latent dimensionality Q.', minimum=1),
    Param('init', 'pca', 'Initialisation of a cold fit.',
          choices=('pca', 'mds', 'isomap', 'random', 'lines', 'best')),
    Param('max_iter', 500, 'Optimiser iterations of ~/fit.', minimum=0),
    Param('seed', 0, 'Seed of the fit.'),
    Param('template_prior', False, 'Fit a TmP-GPLVM (needs sequences).'),
    Param('sequence_length', 0, 'Postures per resampled sequence for the template prior '
          '(0: median length).', minimum=0),
    Param('sparse', 'auto', 'Sparse GPLVM: auto (above SPARSE_ABOVE = 2000 postures), true '
          'or false.', choices=('auto', 'true', 'false')),
    Param('n_inducing', 100, 'Inducing points of the sparse GPLVM.', minimum=1),
    Param('warm_start', True, 'Start a fit on a grown data set from the current model.'),
    Param('encoder', 'gp', 'Encoder of joint_states -> latent_state.', choices=ENCODER_CHOICES),
    Param('max_variance', 0.5, 'Largest predictive variance for which a joint command is '
          'sent (a fraction of the prior variance when variance_relative).', minimum=0.0),
    Param('variance_relative', True, 'Gate on the predictive variance divided by the prior '
          'variance k(z, z) (0 on the data, -> 1 far away) instead of the raw variance.'),
    Param('command_format', 'joint_state', 'Message type of joint_command.',
          choices=COMMAND_FORMATS),
    Param('joints', [], 'Output joints and their order (default: the model joints).',
          element_type=str),
    Param('trajectory_time', 0.1, 'time_from_start (s) of joint_trajectory commands.',
          minimum=0.0),
    Param('latent_frame', 'latent', 'frame_id of latent_state, ~/latent_map, '
          '~/demonstrations.'),
    Param('map_cells', 100, 'Cells per side of ~/latent_map.', minimum=2),
    Param('map_margin', 0.5, 'Latent units added around the data in ~/latent_map.',
          minimum=0.0),
    Param('threads', 1, 'BLAS/OpenMP threads of this process.', minimum=1),
    Param('joint_states_depth', 100, 'Queue depth of the joint_states subscription (100: '
          'every posture encoded through hiccups; 1: only the newest, least latency in a '
          'control loop).', minimum=1),
)


# ---------------------------------------------------------------------------- pure helpers
def load_model(path):
    """
    Load a model file (GPLVM or sparse GPLVM).

    Raises
    ------
    FileNotFoundError, ValueError
        ``latent_control.model_file.ModelFileError`` is a ``ValueError``.

    """
    from latent_control.gplvm import load_model as _load
    return _load(str(path))


def training_postures(model):
    """
    Return the training postures of a fitted model in joint units.

    Returns
    -------
    numpy.ndarray, shape (N, D)

    """
    return np.asarray(model._Yn) * np.asarray(model.scale_) + np.asarray(model.mean_)


def warm_start_latent(previous, Y, method='gp', tol=1e-9):
    """
    Return initial latent points for refitting ``previous`` on a grown data set ``Y``.

    Postures that were already in the previous model's training set (equal within
    ``tol`` rad) start at their fitted latent point; new postures start at the
    encoder's latent point.

    Parameters
    ----------
    previous : fitted GPLVM
        The model being served.
    Y : numpy.ndarray, shape (N, D)
        The grown data set (joint units).
    method : str
        Encoder for the new postures.
    tol : float
        Largest absolute joint difference (rad) of a match.

    Returns
    -------
    Z0 : numpy.ndarray, shape (N, Q)
    old_rows : numpy.ndarray of int, shape (K,)
        Rows of ``Y`` found in the previous model.
    old_index : numpy.ndarray of int, shape (K,)
        Their rows in the previous model's latent points.

    """
    from scipy.spatial import cKDTree
    Y_old = training_postures(previous)
    if Y_old.shape[1] != Y.shape[1]:
        raise ValueError(f'Y must have D = {Y_old.shape[1]} columns, got {Y.shape}')
    dist, idx = cKDTree(Y_old).query(Y, k=1, p=np.inf)
    old = dist <= tol
    Z0 = np.empty((Y.shape[0], previous.latent_.shape[1]))
    Z0[old] = previous.latent_[idx[old]]
    if np.any(~old):
        Z0[~old] = previous.encode(Y[~old], method=method)
    return Z0, np.flatnonzero(old), idx[old]


def latent_grid(latent, cells, margin, rest=None):
    """
    Return a square grid over the first two latent axes of ``latent``.

    Parameters
    ----------
    latent : numpy.ndarray, shape (N, Q), Q >= 2
        Fitted latent points.
    cells : int
        Cells per side.
    margin : float
        Latent units added on each side of the bounding box.
    rest : numpy.ndarray, shape (Q - 2,), optional
        Coordinates of the other axes (default: their mean).

    Returns
    -------
    origin : numpy.ndarray, shape (2,)
        Lower corner (latent units).
    resolution : float
        Cell side (latent units).
    Z : numpy.ndarray, shape (cells * cells, Q)
        Cell centres, row-major (x = latent_0 fastest).

    """
    lo = latent[:, :2].min(axis=0) - margin
    hi = latent[:, :2].max(axis=0) + margin
    side = float(max(hi - lo))
    side = side if side > 0 else 1.0
    resolution = side / cells
    centres = (np.arange(cells) + 0.5) * resolution
    gx, gy = np.meshgrid(lo[0] + centres, lo[1] + centres)
    Z = np.empty((cells * cells, latent.shape[1]))
    Z[:, 0] = gx.ravel()
    Z[:, 1] = gy.ravel()
    if latent.shape[1] > 2:
        Z[:, 2:] = latent[:, 2:].mean(axis=0) if rest is None else rest
    return lo, resolution, Z


def batched_variance(model, Z, batch=2000):
    """Return the predictive variance (M,) of ``model`` at ``Z`` (M, Q), in batches."""
    return np.concatenate([model.decode(Z[i:i + batch])[1] for i in range(0, len(Z), batch)])


def prior_variance(model):
    """
    Return the prior variance ``k(z, z)`` of a fitted model (normalised data units).

    It is the predictive variance far from the data (signal variance + bias), the
    scale the variance gate divides by when ``variance_relative`` is set.
    """
    kernel = getattr(model, 'kernel_', None)
    if kernel is None:
        return 1.0
    value = float(kernel.variance) + float(getattr(kernel, 'bias', 0.0))
    return value if value > 0 else 1.0


def fit_model(data, *, latent_dim, init, max_iter, seed, template_prior, sequence_length,
              sparse='auto', n_inducing=100, encoder='gp', previous=None):
    """
    Fit a model on a data set (the work of ``~/fit``, run on the worker thread).

    Parameters
    ----------
    data : latent_control.dataset.Dataset
        The recorded data set.
    latent_dim, init, max_iter, seed : int, str, int, int
        As the node parameters of the same names.
    template_prior : bool
        Fit a TmP-GPLVM on the sequences, resampled to ``sequence_length`` postures.
    sequence_length : int
        0 for the median length.
    sparse : str or bool
        ``'auto'`` (the sparse model above
        ``latent_control.sparse_gplvm.SPARSE_ABOVE`` postures, after resampling),
        ``'true'`` / True or ``'false'`` / False.
    n_inducing : int
        Inducing points of the sparse model.
    encoder : str
        Encoder built (and saved) with the model.
    previous : fitted GPLVM or None
        Warm start from it when given (see :func:`warm_start_latent`).

    Returns
    -------
    model : fitted GPLVM
    summary : dict

    """
    from latent_control.sparse_gplvm import make_gplvm, SPARSE_ABOVE
    t0 = time.perf_counter()
    if len(data) < 3:
        raise ValueError(f'the data set has {len(data)} postures; a fit needs at least 3')
    Y, sequences = data.training_arrays()
    if template_prior:
        from latent_control.resampling import resample_sequences
        keep = np.asarray(data.sequences) >= 0
        if not np.any(keep):
            raise ValueError('template_prior needs sequences; the data set holds keyframes only')
        Y, sequences = resample_sequences(Y[keep], np.asarray(data.sequences)[keep],
                                          sequence_length or None)
    summary = {'N': int(Y.shape[0]), 'D': int(Y.shape[1]), 'Q': int(latent_dim),
               'joint_names': list(data.joint_names), 'template_prior': bool(template_prior)}
    init_value = init
    moved = None
    if previous is not None:
        Z0, old_rows, old_index = warm_start_latent(previous, Y, encoder if encoder in (
            'gp', 'll') else 'gp')
        init_value = Z0
        moved = (old_rows, old_index, np.array(previous.latent_[old_index]))
    settings = {'init': init_value, 'seed': int(seed)}
    if template_prior:
        settings['template_prior'] = True
    choice = sparse_choice(sparse)
    if choice is None:
        choice = Y.shape[0] > SPARSE_ABOVE
    model = make_gplvm(int(latent_dim), n_points=Y.shape[0],
                       sparse={'n_inducing': int(n_inducing)} if choice else False, **settings)
    summary['sparse'] = type(model).__name__ == 'SparseGPLVM'
    model.fit(Y, sequences=sequences, max_iter=int(max_iter))
    model.encoder(encoder)  # build it now: saved with the model, no first-message delay
    summary.update({
        'log_likelihood': float(model.log_likelihood()),
        'init': 'warm' if previous is not None else init,
        'iterations': int(getattr(model, 'n_iter_', 0)),
        'converged': bool(getattr(model, 'converged_', False)),
    })
    if moved is not None:
        rows, _, z_old = moved
        shift = np.linalg.norm(model.latent_[rows] - z_old, axis=1) if rows.size else \
            np.zeros(0)
        summary['warm_start'] = {
            'old_postures': int(rows.size), 'new_postures': int(Y.shape[0] - rows.size),
            'moved_rms': float(np.sqrt(np.mean(shift ** 2))) if shift.size else 0.0,
            'moved_max': float(shift.max()) if shift.size else 0.0,
        }
    summary['seconds'] = round(time.perf_counter() - t0, 3)
    return model, summary


def sparse_choice(value):
    """
    Return the ``sparse`` parameter as None (automatic), True or False.

    Raises
    ------
    ValueError
        If ``value`` is none of ``'auto'``, ``'true'``, ``'false'`` or a bool.

    """
    if isinstance(value, bool):
        return value
    choices = {'auto': None, 'true': True, 'false': False}
    if str(value).lower() not in choices:
        raise ValueError(f"sparse must be 'auto', 'true' or 'false', got {value!r}")
    return choices[str(value).lower()]


def save_model_atomically(model, path, joint_names=None):
    """
    Save ``model`` to a temporary file next to ``path`` and rename it over ``path``.

    Parameters
    ----------
    model : GPLVM or SparseGPLVM
        The fitted model.
    path : str or pathlib.Path
        The model file, replaced in one ``os.replace``.
    joint_names : list of str, optional
        Stored in the model file's metadata (``metadata_['joint_names']``), so the
        model and its joint names are one file replaced in one rename.

    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.stem}.fit-{os.getpid()}{path.suffix or ".npz"}')
    metadata = None
    if joint_names is not None:
        metadata = dict(getattr(model, 'metadata_', None) or {})
        metadata['joint_names'] = [str(n) for n in joint_names]
    try:
        model.save(str(tmp), metadata=metadata)
        with open(tmp, 'rb') as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    fd = os.open(str(path.parent), os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class _Served:
    """Everything the hot paths need about the model being served (swapped as a whole)."""

    def __init__(self, model, joint_names, output_joints, stamp, version):
        self.model = model
        self.joint_map = JointMap(joint_names)
        self.latent_names = latent_names(model.latent_.shape[1])
        self.latent_map = JointMap(self.latent_names)
        self.latent_dim = len(self.latent_names)
        self.output_joints = list(output_joints) if output_joints else list(joint_names)
        self.output_index = JointMap(joint_names).index(self.output_joints, allow_subset=True)
        self.stamp = stamp
        self.version = version
        self.prior_variance = prior_variance(model)
        # Output messages built once per served model; the hot paths only set the stamp
        # and the values (safe: every callback of the node runs on one executor thread).
        self.latent_msg = JointState()
        self.latent_msg.name = list(self.latent_names)
        # name lookups paid once per stream (same names in every message)
        self.joint_states = CachedExtractor(self.joint_map)
        self.latent_commands = CachedExtractor(self.latent_map)


def model_joint_names(model):
    """Joint names stored with a model by this node (or ``joint_0..``)."""
    names = getattr(model, 'joint_names', None)
    if not names:
        names = (getattr(model, 'metadata_', None) or {}).get('joint_names')
    if names:
        return [str(n) for n in names]
    return [f'joint_{i}' for i in range(np.asarray(model.mean_).shape[0])]


# ---------------------------------------------------------------------------- node
class ModelNode(Node):
    """
    GPLVM server: ``~/fit`` on a worker thread, encoding and variance-gated decoding.

    Parameters
    ----------
    **kwargs
        Forwarded to ``rclpy.node.Node`` (``context``, ``parameter_overrides``, ...).

    """

    def __init__(self, node_name='model', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = p = declare_parameters(self, PARAMS)
        set_blas_threads(p['threads'])
        # The fit thread holds the GIL in its Python parts; switch often so that the
        # executor's callbacks wait at most ~1 ms for it.
        sys.setswitchinterval(0.001)
        self.health = Health(self)
        self.served = None
        self.version = 0
        self.last_fit = None
        self.load_error = None
        self._fit_thread = None
        # hot-path settings read once (parameters are fixed after start-up)
        self._encoder = p['encoder']
        self._max_variance = float(p['max_variance'])
        self._relative = bool(p['variance_relative'])
        self._command_msg = command_message(p['command_format'], p['trajectory_time'])
        self._command_kind = p['command_format']
        self.latent_pub = self.create_publisher(JointState, 'latent_state', LATENT_QOS)
        msg_type = {'joint_state': JointState, 'float64_multi_array': Float64MultiArray,
                    'joint_trajectory': JointTrajectory}[p['command_format']]
        self.command_pub = self.create_publisher(msg_type, 'joint_command', COMMAND_QOS)
        self.map_pub = self.create_publisher(OccupancyGrid, '~/latent_map', LATCHED_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, '~/demonstrations', LATCHED_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states,
                                 QoSProfile(depth=p['joint_states_depth'],
                                            reliability=ReliabilityPolicy.BEST_EFFORT,
                                            durability=DurabilityPolicy.VOLATILE))
        self.create_subscription(JointState, 'latent_command', self._on_latent_command,
                                 COMMAND_QOS)
        # ~/fit returns at once and answers when the worker thread is done (deferred), so
        # every other callback, and a second ~/fit call, runs meanwhile with any executor.
        create_deferred_service(self, Trigger, '~/fit', self._on_fit)
        self.create_service(Trigger, '~/load', self._on_load)
        self._cleanup_temporaries()
        if Path(p['model_path']).exists():
            self._load()
        else:
            self._report(WARN, f'no model at {p["model_path"]} yet: call ~/fit')

    # ------------------------------------------------------------- state
    def _cleanup_temporaries(self):
        path = Path(self.params['model_path'])
        for tmp in path.parent.glob(f'.{path.stem}.fit-*'):
            try:
                tmp.unlink()
            except OSError:
                pass

    def _report(self, level, message):
        s = self.served
        fields = {
            'model_loaded': s is not None, 'model_path': self.params['model_path'],
            'dataset_path': self.params['dataset_path'],
            'model_version': self.version, 'model_stamp': s.stamp if s else None,
            'fitting': self._fit_thread is not None and self._fit_thread.is_alive(),
            'encoder': self.params['encoder'], 'command_format': self.params['command_format'],
            'max_variance': self.params['max_variance'],
            'variance_relative': self.params['variance_relative'], 'last_fit': self.last_fit,
            'load_error': self.load_error,
        }
        if s is not None:
            fields.update(N=int(s.model.latent_.shape[0]), D=len(s.joint_map),
                          Q=s.latent_dim, joint_names=s.joint_map.names)
        self.health.set(level, message, **fields)

    def _serve(self, model, stamp):
        names = model_joint_names(model)
        self.version += 1
        served = _Served(model, names, self.params['joints'], stamp, self.version)
        served.latent_msg.header.frame_id = self.params['latent_frame']
        self.served = served  # one reference assignment: the callbacks see old or new
        self._publish_visuals(served)

    def _load(self):
        path = self.params['model_path']
        try:
            model = load_model(path)
            stamp = os.path.getmtime(path)
            names = stored_joint_names(model, path)
            if names is not None:
                model.joint_names = names
            self._serve(model, stamp)
        except (OSError, ValueError, KeyError, RuntimeError) as exc:
            self.load_error = f'cannot load model {path}: {exc}'
            self.get_logger().error(self.load_error)
            keep = ' (still serving the previous model)' if self.served else ''
            self._report(ERROR, self.load_error + keep)
            return False, self.load_error + keep
        self.load_error = None
        self._report(OK, f'serving {path} (version {self.version})')
        return True, json.dumps({'model_path': path, 'model_version': self.version,
                                 'N': int(model.latent_.shape[0]),
                                 'Q': int(model.latent_.shape[1])})

    # ------------------------------------------------------------- visuals
    def _publish_visuals(self, served):
        model = served.model
        frame = self.params['latent_frame']
        stamp = self.get_clock().now().to_msg()
        Z = np.asarray(model.latent_)
        if served.latent_dim >= 2:
            cells = self.params['map_cells']
            origin, resolution, grid = latent_grid(Z, cells, self.params['map_margin'])
            var = batched_variance(model, grid)
            if self.params['variance_relative']:
                var = var / served.prior_variance
            gate = max(self.params['max_variance'], 1e-12)
            values = np.rint(100.0 * np.minimum(var / gate, 1.0)).astype(np.int8)
            msg = OccupancyGrid()
            msg.header.frame_id = frame
            msg.header.stamp = stamp
            msg.info.map_load_time = stamp
            msg.info.resolution = float(resolution)
            msg.info.width = cells
            msg.info.height = cells
            msg.info.origin.position.x = float(origin[0])
            msg.info.origin.position.y = float(origin[1])
            msg.info.origin.orientation.w = 1.0
            msg.data = values.tolist()
            self.map_pub.publish(msg)
        self.markers_pub.publish(demonstration_markers(Z, getattr(model, 'sequences_', None),
                                                       frame, stamp))

    # ------------------------------------------------------------- hot paths
    def _on_joint_states(self, msg):
        s = self.served
        if s is None:
            self.health.count('joint_states_without_model')
            return
        try:
            q = s.joint_states.extract(msg.name, msg.position)
        except RejectedInput as exc:
            self.health.reject('joint_states', exc.reason, exc.detail)
            return
        try:
            z = s.model.encode(q, method=self._encoder)[0]
        except (ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            self.health.reject('joint_states', 'encoder_failed', str(exc))
            return
        if not math.isfinite(z.sum()):
            self.health.reject('joint_states', 'encoder_failed', 'non-finite latent point')
            return
        out = s.latent_msg
        out.header.stamp = msg.header.stamp
        out.position = float_array(z)
        self.latent_pub.publish(out)
        self.health.count('encoded')

    def _latent_point(self, s, msg):
        names = msg.name
        n_pos = len(msg.position)
        if len(names) == 0:
            if n_pos != s.latent_dim:
                raise RejectedInput('wrong_dimension',
                                    f'{n_pos} positions for a {s.latent_dim}-D latent space')
            z = np.array(msg.position, dtype=float)
            if not math.isfinite(z.sum()):
                raise RejectedInput('non_finite', 'non-finite latent coordinates')
            return z
        if len(names) == n_pos and n_pos != s.latent_dim and all(
                n.startswith('latent_') for n in names):
            raise RejectedInput('wrong_dimension',
                                f'{n_pos} latent axes for a {s.latent_dim}-D latent space')
        return s.latent_commands.extract(names, msg.position)

    def _on_latent_command(self, msg):
        s = self.served
        if s is None:
            self.health.count('latent_command_without_model')
            return
        try:
            z = self._latent_point(s, msg)
        except RejectedInput as exc:
            self.health.reject('latent_command', exc.reason, exc.detail)
            return
        mean, var = s.model.decode(z[None, :])
        gated = var[0] / s.prior_variance if self._relative else var[0]
        if not gated <= self._max_variance:
            self.health.count('variance_rejections')
            self.health.reject('latent_command', 'variance',
                               f'predictive variance {gated:.3g} > {self._max_variance}')
            return
        q = mean[0, s.output_index]
        if not math.isfinite(q.sum()):
            self.health.reject('latent_command', 'decoder_failed', 'non-finite posture')
            return
        self._send_command(s, q, msg.header.stamp)
        self.health.count('decoded')

    def _send_command(self, s, q, stamp):
        out = self._command_msg
        values = float_array(q)
        kind = self._command_kind
        if kind == 'joint_state':
            out.header.stamp = stamp
            if out.name is not s.output_joints:
                out.name = s.output_joints
            out.position = values
        elif kind == 'float64_multi_array':
            out.data = values
        else:
            if out.joint_names is not s.output_joints:
                out.joint_names = s.output_joints
            out.points[0].positions = values
        self.command_pub.publish(out)

    # ------------------------------------------------------------- services
    def _on_load(self, request, response):
        if self._fit_thread is not None and self._fit_thread.is_alive():
            response.success = False
            response.message = 'a fit is running; it will serve its model when done'
            return response
        response.success, response.message = self._load()
        return response

    def _on_fit(self, request, response):
        if self._fit_thread is not None and self._fit_thread.is_alive():
            response.success = False
            response.message = 'a fit is already running'
            return response
        p = self.params
        try:
            data = Dataset.load(p['dataset_path'])
        except (OSError, ValueError) as exc:
            response.success = False
            response.message = f'no data to fit: {exc}'
            self._report(self.health.level, self.health.message)
            return response
        if len(data) < 3:
            response.success = False
            response.message = (f'the data set {p["dataset_path"]} has {len(data)} postures; '
                                'a fit needs at least 3')
            return response
        previous = None
        if p['warm_start'] and self.served is not None and \
                self.served.joint_map.names == data.joint_names and \
                self.served.latent_dim == p['latent_dim']:
            previous = self.served.model
        settings = {k: p[k] for k in ('latent_dim', 'init', 'max_iter', 'seed',
                                      'template_prior', 'sequence_length',
                                      'sparse', 'n_inducing', 'encoder')}
        answer = Deferred()

        def work():
            try:
                model, summary = fit_model(data, previous=previous, **settings)
                model.joint_names = list(data.joint_names)
                save_model_atomically(model, p['model_path'], joint_names=data.joint_names)
                result = (model, summary)
            except Exception as exc:  # noqa: B902 - any failure leaves the old model serving
                result = exc
            # served and answered on the executor thread, like every other callback
            call_on_executor(self, self._fit_done, result, response, answer)

        self._fit_thread = threading.Thread(target=work, name='model-fit', daemon=True)
        self._fit_thread.start()
        self.get_logger().info(f'fitting {len(data)} postures from {p["dataset_path"]} '
                               f'({"warm start" if previous is not None else p["init"]})')
        self._report(self.health.level, 'fitting')
        return answer

    def _fit_done(self, result, response, answer):
        self._fit_thread.join()
        p = self.params
        if isinstance(result, Exception):
            message = f'fit failed: {type(result).__name__}: {result}'
            self.get_logger().error(message)
            keep = '; still serving the previous model' if self.served else ''
            self._report(WARN if self.served else ERROR, message + keep)
            response.success = False
            response.message = message + keep
            answer.answer(response)
            return
        model, summary = result
        self._serve(model, os.path.getmtime(p['model_path']))
        summary['model_version'] = self.version
        summary['model_path'] = p['model_path']
        self.last_fit = summary
        self.load_error = None
        self._report(OK, f'serving the new model (version {self.version})')
        self.get_logger().info(f'fit done: {json.dumps(summary)}')
        response.success = True
        response.message = json.dumps(summary)
        answer.answer(response)


def command_message(command_format, trajectory_time):
    """
    Build the reusable ``joint_command`` message of a command format.

    Parameters
    ----------
    command_format : str
        One of :data:`COMMAND_FORMATS`.
    trajectory_time : float
        ``time_from_start`` (s) of the ``joint_trajectory`` point.

    Returns
    -------
    JointState, Float64MultiArray or JointTrajectory
        Without values; a trajectory has its one point (zero header stamp: start now).

    """
    if command_format == 'joint_state':
        return JointState()
    if command_format == 'float64_multi_array':
        return Float64MultiArray()
    t = float(trajectory_time)
    point = JointTrajectoryPoint()
    point.time_from_start = Duration(sec=int(t), nanosec=int(round((t % 1.0) * 1e9)))
    out = JointTrajectory()
    out.points = [point]
    return out


def demonstration_markers(Z, sequences, frame, stamp):
    """
    Build the markers of the fitted latent points: keyframes as spheres, sequences as lines.

    Parameters
    ----------
    Z : numpy.ndarray, shape (N, Q)
        Latent points.
    sequences : numpy.ndarray, shape (N,), or None
        Sequence id of each point (None: all keyframes).
    frame : str
        ``header.frame_id``.
    stamp : builtin_interfaces.msg.Time
        ``header.stamp``.

    Returns
    -------
    visualization_msgs.msg.MarkerArray

    """
    def point(z):
        return Point(x=float(z[0]), y=float(z[1]) if z.size > 1 else 0.0,
                     z=float(z[2]) if z.size > 2 else 0.0)

    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame
    markers = [clear]
    groups = [np.arange(len(Z))] if sequences is None else \
        [np.flatnonzero(sequences == s) for s in np.unique(sequences)]
    singles = np.concatenate([g for g in groups if g.size == 1] or [np.zeros(0, int)])
    if sequences is None:
        singles, groups = groups[0], []
    keyframes = Marker(ns='keyframes', id=0, type=Marker.SPHERE_LIST, action=Marker.ADD)
    keyframes.header.frame_id = frame
    keyframes.header.stamp = stamp
    keyframes.pose.orientation.w = 1.0
    keyframes.scale.x = keyframes.scale.y = keyframes.scale.z = 0.04
    keyframes.color.r, keyframes.color.g, keyframes.color.b, keyframes.color.a = 0.1, 0.4, 0.9, 1.0
    keyframes.points = [point(Z[i]) for i in singles]
    markers.append(keyframes)
    for k, g in enumerate(x for x in groups if x.size > 1):
        line = Marker(ns='sequences', id=k, type=Marker.LINE_STRIP, action=Marker.ADD)
        line.header.frame_id = frame
        line.header.stamp = stamp
        line.pose.orientation.w = 1.0
        line.scale.x = 0.02
        line.color.r, line.color.g, line.color.b, line.color.a = 0.9, 0.4, 0.1, 1.0
        line.points = [point(Z[i]) for i in g]
        markers.append(line)
    return MarkerArray(markers=markers)


def stored_joint_names(model, model_path):
    """
    Return the joint names saved with a model, or None.

    The model file's metadata (``model.metadata_['joint_names']``, written by
    :func:`save_model_atomically`) first; else the side file
    ``<model_path>.joints.json``, which this node wrote before models stored
    metadata (read only as a fallback for such older model files; never written).
    """
    names = (getattr(model, 'metadata_', None) or {}).get('joint_names')
    if names is not None:
        if not isinstance(names, (list, tuple)):
            raise ValueError(f'{model_path}: metadata joint_names is not a list')
        return [str(n) for n in names]
    return read_joint_names(model_path)


def _names_path(model_path):
    path = Path(model_path)
    return path.with_name(path.name + '.joints.json')


def read_joint_names(model_path):
    """Joint names in the legacy side file next to the model file, or None (fallback)."""
    path = _names_path(model_path)
    if not path.exists():
        return None
    try:
        names = json.loads(path.read_text())['joint_names']
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f'{path}: unreadable joint names: {exc}') from exc
    return [str(n) for n in names]


def main(args=None):
    """Run the model node (console script ``model``)."""
    return run_node(ModelNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

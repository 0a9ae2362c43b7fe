"""
The demonstration data set: recorded postures, the sequence each belongs to, and stamps.

A data set holds ``N`` postures of ``D`` named joints (radians, in the order of
``joint_names``), one sequence id per posture (``-1`` for a single-posture keyframe,
``0, 1, ...`` for the rows of continuous sequences, rows of one sequence in time
order) and a time stamp per posture (seconds, ROS time of the recorded message).

File format (pickle-free, version 1)
------------------------------------
An uncompressed ``.npz`` archive (``numpy.savez``, read with ``allow_pickle=False``)
with the members

``header``
    ``uint8`` array holding UTF-8 JSON: ``{"format": "latent_control.dataset",
    "version": 1, "joint_names": [...], "n_postures": N, "open_sequence": id or
    null, "saved_at": unix time}``. ``open_sequence`` is the id of a sequence that
    was still being recorded when the file was written (a recorder that was
    killed leaves it set; the rows recorded so far are kept).
``postures``
    ``float64`` (N, D).
``sequences``
    ``int64`` (N,).
``stamps``
    ``float64`` (N,).

Saving is atomic: the archive is written to a temporary file in the same
directory, flushed and ``fsync``-ed, renamed over the target with ``os.replace``,
and the directory is ``fsync``-ed. A reader (or a restarted recorder) therefore
sees either the previous complete file or the new complete file, never a mix;
a crash loses at most the changes made since the last completed :func:`save`.

"""

import json
import os
from pathlib import Path
import time
import zipfile

from latent_control import atomic_file
import numpy as np

FORMAT = 'latent_control.dataset'
VERSION = 1
KEYFRAME = -1
_MEMBERS = ('header', 'postures', 'sequences', 'stamps')

__all__ = ['Dataset', 'DatasetFileError', 'KEYFRAME', 'atomic_write_npz', 'backup_path']


class DatasetFileError(ValueError):
    """A data set file that is missing members, corrupt, foreign or of another version."""


def atomic_write_npz(path, arrays):
    """
    Write ``arrays`` to the ``.npz`` file ``path`` atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        Target file; its directory must exist.
    arrays : dict of str -> numpy.ndarray
        Members; object arrays are refused (the file must load without pickle).

    Raises
    ------
    ValueError
        If an array has dtype object.

    """
    for key, value in arrays.items():
        if np.asarray(value).dtype == object:
            raise ValueError(f'array {key!r} has dtype object; only plain arrays are stored')
    atomic_file.atomic_write_npz(path, arrays)


def backup_path(path, now=None):
    """
    Return a not yet existing backup name for ``path``: ``<name>.backup-<UTC time>[-k]``.

    Parameters
    ----------
    path : str or pathlib.Path
        The file to back up.
    now : float or None
        Unix time (default: now).

    Returns
    -------
    pathlib.Path

    """
    path = Path(path)
    stamp = time.strftime('%Y%m%dT%H%M%SZ', time.gmtime(time.time() if now is None else now))
    candidate = path.with_name(f'{path.name}.backup-{stamp}')
    k = 1
    while candidate.exists():
        candidate = path.with_name(f'{path.name}.backup-{stamp}-{k}')
        k += 1
    return candidate


class Dataset:
    """
    Recorded postures with their sequence ids and stamps, growing by appends.

    Parameters
    ----------
    joint_names : sequence of str or None
        Names of the D joints; None until the first posture fixes them
        (:meth:`set_joint_names`).

    Attributes
    ----------
    joint_names : list of str or None
    open_sequence : int or None
        Id of the sequence being recorded, or None.

    """

    def __init__(self, joint_names=None):
        self.joint_names = None
        self._postures = np.empty((0, 0))
        self._sequences = np.empty(0, dtype=np.int64)
        self._stamps = np.empty(0)
        self._n = 0
        self.open_sequence = None
        if joint_names is not None:
            self.set_joint_names(joint_names)

    # ----------------------------------------------------------------- access
    def __len__(self):
        return self._n

    @property
    def n_joints(self):
        """D, or 0 while the joint names are unknown."""
        return 0 if self.joint_names is None else len(self.joint_names)

    @property
    def postures(self):
        """Postures, shape (N, D), radians (a read-only view)."""
        view = self._postures[:self._n]
        view.flags.writeable = False
        return view

    @property
    def sequences(self):
        """Sequence id of each posture, shape (N,), ``-1`` for keyframes (read-only view)."""
        view = self._sequences[:self._n]
        view.flags.writeable = False
        return view

    @property
    def stamps(self):
        """Stamp of each posture, shape (N,), seconds (read-only view)."""
        view = self._stamps[:self._n]
        view.flags.writeable = False
        return view

    @property
    def n_keyframes(self):
        """Return the number of keyframe rows."""
        return int(np.count_nonzero(self.sequences == KEYFRAME))

    @property
    def sequence_ids(self):
        """Distinct sequence ids (keyframes excluded), sorted."""
        ids = np.unique(self.sequences)
        return ids[ids != KEYFRAME]

    def sequence_length(self, sequence_id):
        """Return the number of postures in sequence ``sequence_id``."""
        return int(np.count_nonzero(self.sequences == int(sequence_id)))

    def summary(self):
        """Return counts as a JSON-serialisable dict."""
        return {'postures': len(self), 'joints': self.n_joints,
                'keyframes': self.n_keyframes,
                'sequences': int(self.sequence_ids.size),
                'open_sequence': self.open_sequence}

    def training_arrays(self):
        """
        Return the data a model is fitted on.

        Returns
        -------
        Y : numpy.ndarray, shape (N, D)
            A copy of the postures.
        sequences : numpy.ndarray, shape (N,), int, or None
            None when every row is a keyframe; else the sequence ids, with each
            keyframe given a fresh id of its own (a sequence of length one).

        """
        Y = np.array(self.postures, dtype=float)
        seq = np.array(self.sequences, dtype=np.int64)
        if np.all(seq == KEYFRAME):
            return Y, None
        keys = seq == KEYFRAME
        start = (seq.max() + 1) if seq.size else 0
        seq[keys] = start + np.arange(np.count_nonzero(keys))
        return Y, seq

    # ----------------------------------------------------------------- changes
    def set_joint_names(self, joint_names):
        """
        Fix the joint names (once; again only with the same names).

        Raises
        ------
        ValueError
            If the names are empty, duplicated, or differ from the fixed ones.

        """
        names = [str(n) for n in joint_names]
        if not names:
            raise ValueError('joint_names must not be empty')
        if len(set(names)) != len(names):
            raise ValueError(f'joint_names contain duplicates: {names}')
        if self.joint_names is not None:
            if names != self.joint_names:
                raise ValueError(f'joint_names {names} differ from the data set joints '
                                 f'{self.joint_names}')
            return
        self.joint_names = names
        self._postures = np.empty((max(self._postures.shape[0], 64), len(names)))
        if self._sequences.shape[0] < 64:
            self._sequences = np.empty(64, dtype=np.int64)
            self._stamps = np.empty(64)

    def _grow(self):
        capacity = max(64, 2 * self._postures.shape[0])
        postures = np.empty((capacity, self.n_joints))
        postures[:self._n] = self._postures[:self._n]
        sequences = np.empty(capacity, dtype=np.int64)
        sequences[:self._n] = self._sequences[:self._n]
        stamps = np.empty(capacity)
        stamps[:self._n] = self._stamps[:self._n]
        self._postures, self._sequences, self._stamps = postures, sequences, stamps

    def _append(self, posture, sequence_id, stamp):
        if self.joint_names is None:
            raise ValueError('set the joint names before appending postures')
        q = np.asarray(posture, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f'posture must have shape ({self.n_joints},), got {q.shape}')
        if not np.all(np.isfinite(q)):
            raise ValueError('posture must be finite (no NaN or inf)')
        stamp = float(stamp)
        if not np.isfinite(stamp):
            raise ValueError(f'stamp must be finite, got {stamp}')
        if self._n >= self._postures.shape[0]:
            self._grow()
        self._postures[self._n] = q
        self._sequences[self._n] = sequence_id
        self._stamps[self._n] = stamp
        self._n += 1
        return self._n - 1

    def append_keyframe(self, posture, stamp=0.0):
        """
        Append one keyframe posture (sequence id ``-1``).

        Parameters
        ----------
        posture : array_like, shape (D,)
            Radians, in ``joint_names`` order.
        stamp : float
            Seconds.

        Returns
        -------
        int
            Row index of the new posture.

        """
        return self._append(posture, KEYFRAME, stamp)

    def begin_sequence(self):
        """
        Open a new sequence; following :meth:`append_frame` calls go into it.

        Returns
        -------
        int
            The new sequence id (one more than the largest id so far).

        Raises
        ------
        ValueError
            If a sequence is already open.

        """
        if self.open_sequence is not None:
            raise ValueError(f'sequence {self.open_sequence} is still open')
        ids = self.sequence_ids
        self.open_sequence = int(ids.max()) + 1 if ids.size else 0
        return self.open_sequence

    def append_frame(self, posture, stamp=0.0):
        """
        Append one posture to the open sequence.

        Returns
        -------
        int
            Row index of the new posture.

        Raises
        ------
        ValueError
            If no sequence is open, or the posture is malformed.

        """
        if self.open_sequence is None:
            raise ValueError('no open sequence: call begin_sequence() first')
        return self._append(posture, self.open_sequence, stamp)

    def end_sequence(self):
        """
        Close the open sequence.

        Returns
        -------
        tuple of (int, int)
            The sequence id and its number of postures.

        Raises
        ------
        ValueError
            If no sequence is open.

        """
        if self.open_sequence is None:
            raise ValueError('no open sequence')
        seq = self.open_sequence
        self.open_sequence = None
        return seq, self.sequence_length(seq)

    def discard_open_sequence(self):
        """Forget the open flag without removing rows (used for interrupted recordings)."""
        self.open_sequence = None

    # ----------------------------------------------------------------- files
    def to_arrays(self):
        """Return the members of the file format as a dict of arrays."""
        header = {'format': FORMAT, 'version': VERSION, 'joint_names': self.joint_names,
                  'n_postures': len(self), 'open_sequence': self.open_sequence,
                  'saved_at': time.time()}
        return {
            'header': np.frombuffer(json.dumps(header).encode('utf-8'), dtype=np.uint8),
            'postures': np.array(self.postures, dtype=np.float64).reshape(
                len(self), self.n_joints),
            'sequences': np.array(self.sequences, dtype=np.int64),
            'stamps': np.array(self.stamps, dtype=np.float64),
        }

    def save(self, path):
        """
        Write the data set to ``path`` atomically (see the module docstring).

        Parameters
        ----------
        path : str or pathlib.Path
            Target; its directory is created if needed.

        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_npz(path, self.to_arrays())

    @classmethod
    def load(cls, path):
        """
        Read a data set written by :meth:`save`.

        Parameters
        ----------
        path : str or pathlib.Path
            A file written by :meth:`save`.

        Returns
        -------
        Dataset

        Raises
        ------
        FileNotFoundError
            If ``path`` does not exist.
        DatasetFileError
            If the file is not a readable version-1 data set (corrupt, truncated,
            foreign, or inconsistent shapes); the message names the file and the fault.

        """
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f'no data set file at {path}')
        try:
            with np.load(path, allow_pickle=False) as archive:
                missing = [m for m in _MEMBERS if m not in archive.files]
                if missing:
                    raise DatasetFileError(
                        f'{path} is not a latent_control data set (missing {missing})')
                arrays = {m: archive[m] for m in _MEMBERS}
        except DatasetFileError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as exc:
            raise DatasetFileError(f'{path} is not a readable data set file: {exc}') from exc
        try:
            header = json.loads(arrays['header'].astype(np.uint8).tobytes().decode('utf-8'))
        except (ValueError, UnicodeDecodeError) as exc:
            raise DatasetFileError(f'{path}: unreadable header: {exc}') from exc
        if not isinstance(header, dict) or header.get('format') != FORMAT:
            found = header.get('format') if isinstance(header, dict) else header
            raise DatasetFileError(f'{path} is not a latent_control data set (format {found!r})')
        if header.get('version') != VERSION:
            raise DatasetFileError(f'{path}: unsupported data set version '
                                   f'{header.get("version")!r} (this reads {VERSION})')
        postures = arrays['postures']
        sequences = arrays['sequences']
        stamps = arrays['stamps']
        names = header.get('joint_names')
        n = header.get('n_postures')
        if names is None:
            if n:
                raise DatasetFileError(f'{path}: postures without joint names')
            return cls()
        if (postures.ndim != 2 or postures.shape != (n, len(names))
                or sequences.shape != (n,) or stamps.shape != (n,)):
            raise DatasetFileError(
                f'{path}: inconsistent shapes postures {postures.shape}, sequences '
                f'{sequences.shape}, stamps {stamps.shape} for {n} postures of '
                f'{len(names)} joints')
        if not np.all(np.isfinite(postures)):
            raise DatasetFileError(f'{path}: non-finite postures')
        data = cls(names)
        data._postures = np.array(postures, dtype=np.float64).reshape(n, len(names))
        data._sequences = np.array(sequences, dtype=np.int64)
        data._stamps = np.array(stamps, dtype=np.float64)
        data._n = int(n)
        open_seq = header.get('open_sequence')
        data.open_sequence = None if open_seq is None else int(open_seq)
        return data

    @classmethod
    def load_or_new(cls, path, joint_names=None):
        """Load ``path`` if it exists, else return an empty data set."""
        if Path(path).exists():
            return cls.load(path)
        return cls(joint_names)


def clear_file(path):
    """
    Move an existing data set file aside to a backup (see :func:`backup_path`).

    Parameters
    ----------
    path : str or pathlib.Path
        The data set file.

    Returns
    -------
    pathlib.Path or None
        The backup's path, or None if there was no file.

    """
    path = Path(path)
    if not path.exists():
        return None
    backup = backup_path(path)
    os.replace(path, backup)
    atomic_file.fsync_dir(path.parent)
    return backup


__all__.append('clear_file')

"""Tests of the demonstration data set and its atomic, pickle-free file."""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
import zipfile

from latent_control import dataset as dataset_module
from latent_control.dataset import clear_file, Dataset, DatasetFileError, KEYFRAME
import numpy as np
import pytest

NAMES = ['a', 'b', 'c']


def _filled():
    data = Dataset(NAMES)
    data.append_keyframe([0.0, 0.1, 0.2], stamp=1.0)
    seq = data.begin_sequence()
    for k in range(5):
        data.append_frame([k, k + 0.5, -k], stamp=2.0 + k)
    data.end_sequence()
    data.append_keyframe([1.0, 1.1, 1.2], stamp=9.0)
    return data, seq


def test_append_and_accessors():
    data, seq = _filled()
    assert seq == 0
    assert len(data) == 7
    assert data.postures.shape == (7, 3)
    assert data.sequences.tolist() == [-1, 0, 0, 0, 0, 0, -1]
    assert data.n_keyframes == 2
    assert data.sequence_ids.tolist() == [0]
    assert data.sequence_length(0) == 5
    assert data.begin_sequence() == 1
    with pytest.raises(ValueError, match='still open'):
        data.begin_sequence()


def test_growth_keeps_every_row():
    data = Dataset(['x', 'y'])
    rows = np.arange(1000, dtype=float).reshape(500, 2)
    for r in rows:
        data.append_keyframe(r)
    np.testing.assert_array_equal(data.postures, rows)


@pytest.mark.parametrize('posture, match', [
    ([0.0, 1.0], r'shape \(3,\)'),
    ([0.0, np.nan, 1.0], 'finite'),
    ([[0.0, 1.0, 2.0]], r'shape \(3,\)'),
])
def test_bad_postures_rejected(posture, match):
    data = Dataset(NAMES)
    with pytest.raises(ValueError, match=match):
        data.append_keyframe(posture)
    assert len(data) == 0


def test_frame_without_sequence_and_names():
    with pytest.raises(ValueError, match='no open sequence'):
        Dataset(NAMES).append_frame([0, 0, 0])
    with pytest.raises(ValueError, match='joint names'):
        Dataset().append_keyframe([0, 0, 0])
    data = Dataset(NAMES)
    with pytest.raises(ValueError, match='differ'):
        data.set_joint_names(['a', 'b', 'd'])
    with pytest.raises(ValueError, match='duplicates'):
        Dataset(['a', 'a'])


def test_training_arrays():
    data, _ = _filled()
    Y, seq = data.training_arrays()
    assert Y.shape == (7, 3)
    # keyframes become sequences of their own, distinct from every recorded one
    assert seq[1:6].tolist() == [0] * 5
    assert seq[0] != seq[6] and seq[0] not in (0,) and seq[6] not in (0,)
    keys_only = Dataset(NAMES)
    keys_only.append_keyframe([0, 0, 0])
    assert keys_only.training_arrays()[1] is None


def test_round_trip(tmp_path):
    data, _ = _filled()
    data.begin_sequence()
    data.append_frame([7, 7, 7], stamp=10.0)
    path = tmp_path / 'sub' / 'data.npz'
    data.save(path)
    back = Dataset.load(path)
    assert back.joint_names == NAMES
    np.testing.assert_array_equal(back.postures, data.postures)
    np.testing.assert_array_equal(back.sequences, data.sequences)
    np.testing.assert_array_equal(back.stamps, data.stamps)
    assert back.open_sequence == 1
    # loads without pickle, and the header is plain JSON
    with np.load(path, allow_pickle=False) as archive:
        header = json.loads(archive['header'].tobytes().decode())
    assert header['format'] == 'latent_control.dataset' and header['version'] == 1
    # the loaded set keeps growing
    back.append_frame([8, 8, 8])
    assert len(back) == 9


def test_empty_round_trip(tmp_path):
    Dataset().save(tmp_path / 'e.npz')
    assert len(Dataset.load(tmp_path / 'e.npz')) == 0
    assert len(Dataset.load_or_new(tmp_path / 'none.npz', NAMES)) == 0


def test_failed_write_keeps_previous_file(tmp_path, monkeypatch):
    data, _ = _filled()
    path = tmp_path / 'data.npz'
    data.save(path)
    before = path.read_bytes()

    def broken_savez(handle, **arrays):
        handle.write(b'PK\x03\x04 half a file')
        raise OSError('disk full')

    monkeypatch.setattr(dataset_module.np, 'savez', broken_savez)
    data.append_keyframe([5, 5, 5])
    with pytest.raises(OSError, match='disk full'):
        data.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['data.npz']


def test_corrupt_and_foreign_files(tmp_path):
    data, _ = _filled()
    good = tmp_path / 'good.npz'
    data.save(good)
    raw = good.read_bytes()
    cases = {
        'truncated.npz': raw[:len(raw) // 2],
        'garbage.npz': b'\x00\x01not a zip at all' * 10,
        'empty.npz': b'',
    }
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(DatasetFileError, match=name):
            Dataset.load(tmp_path / name)
    np.savez(tmp_path / 'foreign.npz', weights=np.zeros(3))
    with pytest.raises(DatasetFileError, match='not a latent_control data set'):
        Dataset.load(tmp_path / 'foreign.npz')
    arrays = data.to_arrays()
    header = json.loads(arrays['header'].tobytes().decode())
    header['version'] = 99
    arrays['header'] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / 'future.npz', **arrays)
    with pytest.raises(DatasetFileError, match='version 99'):
        Dataset.load(tmp_path / 'future.npz')
    arrays = data.to_arrays()
    arrays['stamps'] = arrays['stamps'][:-1]
    np.savez(tmp_path / 'shapes.npz', **arrays)
    with pytest.raises(DatasetFileError, match='inconsistent shapes'):
        Dataset.load(tmp_path / 'shapes.npz')
    with pytest.raises(FileNotFoundError):
        Dataset.load(tmp_path / 'missing.npz')
    with zipfile.ZipFile(tmp_path / 'pickled.npz', 'w') as archive:
        archive.writestr('header.npy', b'\x93NUMPY garbage')
    with pytest.raises(DatasetFileError):
        Dataset.load(tmp_path / 'pickled.npz')


def test_clear_file_keeps_backups(tmp_path):
    data, _ = _filled()
    path = tmp_path / 'data.npz'
    assert clear_file(path) is None
    data.save(path)
    first = clear_file(path)
    assert not path.exists() and first.exists()
    Dataset(NAMES).save(path)
    second = clear_file(path)
    assert second != first and second.exists()
    assert len(Dataset.load(first)) == 7


_WRITER = r"""
import sys
import numpy as np
from latent_control.dataset import Dataset
data = Dataset(['a', 'b', 'c'])
data.begin_sequence()
k = 0
while True:
    data.append_frame(np.full(3, float(k)), stamp=k)
    data.save(sys.argv[1])
    print(k, flush=True)
    k += 1
"""


def test_sigkill_during_writes_loses_nothing_acknowledged(tmp_path):
    """A writer killed at any moment leaves a complete file with every saved frame."""
    path = tmp_path / 'data.npz'
    env = dict(os.environ, OMP_NUM_THREADS='1', OPENBLAS_NUM_THREADS='1')
    for attempt in range(3):
        proc = subprocess.Popen([sys.executable, '-c', _WRITER, str(path)],
                                stdout=subprocess.PIPE, env=env, text=True)
        acknowledged = -1
        deadline = time.monotonic() + 30
        target = 20 + 17 * attempt
        while acknowledged < target and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            acknowledged = int(line)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        assert acknowledged >= target, 'writer did not get going'
        data = Dataset.load(path)
        n = len(data)
        assert n >= acknowledged + 1
        np.testing.assert_array_equal(data.postures[:, 0], np.arange(n, dtype=float))
        assert data.open_sequence == 0
        leftovers = [p for p in Path(tmp_path).iterdir() if p.name != 'data.npz']
        for p in leftovers:  # a temporary file of the killed write may remain; never the target
            assert p.name.startswith('.data.npz.')
            p.unlink()
    assert KEYFRAME == -1

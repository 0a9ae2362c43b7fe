"""Tests of latent_control.atomic_file (atomic .npz writes)."""

from latent_control import atomic_file
import numpy as np
import pytest


def test_write_and_overwrite(tmp_path):
    path = tmp_path / 'a.npz'
    atomic_file.atomic_write_npz(path, {'x': np.arange(3)})
    atomic_file.atomic_write_npz(str(path), {'x': np.arange(4), 'y': np.ones(2)})
    with np.load(path, allow_pickle=False) as f:
        assert sorted(f.files) == ['x', 'y'] and np.array_equal(f['x'], np.arange(4))
    assert [p.name for p in tmp_path.iterdir()] == ['a.npz']


def test_failed_write_keeps_previous_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / 'a.npz'
    atomic_file.atomic_write_npz(path, {'x': np.arange(3)})

    def broken_savez(handle, **arrays):
        handle.write(b'partial')
        raise RuntimeError('disk full')

    monkeypatch.setattr(atomic_file.np, 'savez', broken_savez)
    with pytest.raises(RuntimeError, match='disk full'):
        atomic_file.atomic_write_npz(path, {'x': np.arange(5)})
    monkeypatch.undo()
    with np.load(path, allow_pickle=False) as f:
        assert np.array_equal(f['x'], np.arange(3))
    assert [p.name for p in tmp_path.iterdir()] == ['a.npz']


def test_fsync_dir_ignores_missing_directory(tmp_path):
    atomic_file.fsync_dir(tmp_path)
    atomic_file.fsync_dir(tmp_path / 'missing')

"""Tests of the pickle-free, versioned model file format."""

import json
import os
import zipfile

from latent_control.model_file import (
    FORMAT, load_arrays, ModelFileError, read_kind, save_arrays)
import numpy as np
import pytest


@pytest.fixture
def saved(tmp_path):
    path = tmp_path / 'f.npz'
    arrays = {'a': np.arange(6.0).reshape(2, 3), 'ids': np.array([1, 2, 3]),
              'encoder.gp+ml.X': np.eye(2), 'flag': np.array(True)}
    header = {'settings': {'q': 2, 'name': 'x', 'nested': [1, 2.5, None]}}
    save_arrays(path, 'thing', header, arrays)
    return path, header, arrays


def test_round_trip(saved):
    path, header, arrays = saved
    h, a = load_arrays(path, 'thing')
    assert h == header
    assert set(a) == set(arrays)
    for k in arrays:
        np.testing.assert_array_equal(a[k], arrays[k])
        assert a[k].dtype == np.asarray(arrays[k]).dtype
    assert read_kind(path) == 'thing'
    assert load_arrays(path)[0] == header
    # no temporary files left behind, exact name kept (no extension added)
    assert sorted(os.listdir(path.parent)) == ['f.npz']


def test_overwrite_is_atomic_replace(saved, tmp_path):
    path, header, _ = saved
    save_arrays(path, 'thing', {'v': 2}, {'b': np.zeros(3)})
    h, a = load_arrays(path, 'thing')
    assert h == {'v': 2} and set(a) == {'b'}
    save_arrays(tmp_path / 'noext', 'thing', {}, {})
    assert (tmp_path / 'noext').is_file()


def test_wrong_kind(saved):
    with pytest.raises(ModelFileError, match='kind'):
        load_arrays(saved[0], 'gplvm')


def test_truncated(saved, tmp_path):
    data = saved[0].read_bytes()
    for n in (0, 10, len(data) // 2, len(data) - 30):
        bad = tmp_path / f't{n}.npz'
        bad.write_bytes(data[:n])
        with pytest.raises(ModelFileError):
            load_arrays(bad, 'thing')


def test_corrupted_payload(saved, tmp_path):
    data = bytearray(saved[0].read_bytes())
    # flip bytes inside the stored array data (CRC check must catch it)
    with zipfile.ZipFile(saved[0]) as z:
        info = z.getinfo('a.npy')
    off = info.header_offset + 30 + len(info.filename) + len(info.extra) + 130
    data[off] ^= 0xFF
    bad = tmp_path / 'c.npz'
    bad.write_bytes(bytes(data))
    with pytest.raises(ModelFileError):
        load_arrays(bad, 'thing')


def test_foreign_files(tmp_path):
    p = tmp_path / 'text.npz'
    p.write_text('not a model')
    with pytest.raises(ModelFileError, match='not a latent_control'):
        load_arrays(p)
    p = tmp_path / 'plain.npz'
    np.savez(p, x=np.zeros(3))
    with pytest.raises(ModelFileError, match='no header'):
        load_arrays(p)
    p = tmp_path / 'other.npz'
    with open(p, 'wb') as f:
        np.savez(f, __header__=np.array(json.dumps({'format': 'someone_else', 'version': 1})))
    with pytest.raises(ModelFileError, match='foreign'):
        load_arrays(p)
    p = tmp_path / 'future.npz'
    with open(p, 'wb') as f:
        np.savez(f, __header__=np.array(json.dumps(
            {'format': FORMAT, 'version': 99, 'kind': 'x', 'arrays': {}, 'header': {}})))
    with pytest.raises(ModelFileError, match='version'):
        load_arrays(p)
    p = tmp_path / 'missing.npz'
    with open(p, 'wb') as f:
        np.savez(f, __header__=np.array(json.dumps(
            {'format': FORMAT, 'version': 1, 'kind': 'x', 'header': {},
             'arrays': {'z': {'dtype': '<f8', 'shape': [2]}}})))
    with pytest.raises(ModelFileError, match='missing'):
        load_arrays(p)
    with pytest.raises(ModelFileError, match='no such'):
        load_arrays(tmp_path / 'absent.npz')
    assert issubclass(ModelFileError, ValueError)


def test_refuses_pickles_and_bad_names(tmp_path):
    with pytest.raises(ValueError, match='dtype'):
        save_arrays(tmp_path / 'o', 'k', {}, {'o': np.array([{}, 1], dtype=object)})
    with pytest.raises(ValueError, match='name'):
        save_arrays(tmp_path / 'o', 'k', {}, {'__header__': np.zeros(1)})
    with pytest.raises(ValueError, match='JSON'):
        save_arrays(tmp_path / 'o', 'k', {'x': object()}, {})
    assert not (tmp_path / 'o').exists()


def test_check_metadata():
    from latent_control.model_file import check_metadata
    meta = {'joint_names': ('a', 'b'), 'rate': 50.0, 'nested': {'k': [1, None, True]}}
    out = check_metadata(meta)
    assert out == {'joint_names': ['a', 'b'], 'rate': 50.0, 'nested': {'k': [1, None, True]}}
    out['nested']['k'].append(2)
    assert meta['nested']['k'] == [1, None, True]          # a copy
    for bad in ([1, 2], 'names', {1: 'a'}, {'a': np.zeros(2)}, {'a': object()}):
        with pytest.raises(ValueError, match='metadata'):
            check_metadata(bad)


@pytest.mark.parametrize('sparse', [False, True])
def test_model_metadata_round_trip(tmp_path, sparse):
    from latent_control.gplvm import load_model, make_model
    rng = np.random.default_rng(0)
    t = np.linspace(0, 3, 30)
    Y = np.column_stack([np.sin(t), np.cos(t), t, t ** 2]) + 0.01 * rng.standard_normal((30, 4))
    opts = {'sparse': {'n_inducing': 8}} if sparse else {}
    model = make_model(2, seed=0, **opts).fit(Y, max_iter=20)
    assert model.metadata_ == {}
    path = tmp_path / 'm.npz'
    model.save(path)
    assert load_model(path).metadata_ == {}
    names = ['j1', 'j2', 'j3', 'j4']
    model.save(path, metadata={'joint_names': names, 'task': 'demo'})
    assert model.metadata_ == {'joint_names': names, 'task': 'demo'}
    loaded = load_model(path)
    assert type(loaded) is type(model)
    assert loaded.metadata_ == {'joint_names': names, 'task': 'demo'}
    np.testing.assert_array_equal(loaded.decode(model.latent_[:3])[0],
                                  model.decode(model.latent_[:3])[0])
    loaded.save(tmp_path / 'again.npz')                   # kept by a plain re-save
    assert load_model(tmp_path / 'again.npz').metadata_['joint_names'] == names
    with pytest.raises(ValueError, match='metadata'):
        model.save(tmp_path / 'bad.npz', metadata={'x': {1, 2}})
    assert not (tmp_path / 'bad.npz').exists()

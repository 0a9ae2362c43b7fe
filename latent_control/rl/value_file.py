"""
Saving and loading learnt value functions with a reference to their model.

The file is a :mod:`latent_control.model_file` archive (pickle-free ``.npz`` with a
JSON header) of kind ``'value_function'``: the weights as the array ``weights``
(M,), the RBF grid settings and the value function's meta data in the header, and
the model it belongs to as ``model_path`` (absolute path) and ``model_sha256`` (of
that file when saved). Loading checks the hash when the model file still exists, so
a value function is never silently used with another latent space.
"""

import hashlib
import os

from latent_control import model_file
from latent_control.rl.features import RBFGrid
import numpy as np

__all__ = ['KIND', 'save_value_function', 'load_value_function', 'load_with_model',
           'file_sha256']

KIND = 'value_function'


def file_sha256(path):
    """Return the hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, 'rb') as f:
        for chunk in iter(lambda: f.read(1 << 20), b''):
            h.update(chunk)
    return h.hexdigest()


def save_value_function(path, vf, *, model_path=None):
    """
    Write a :class:`~latent_control.rl.td0.ValueFunction`.

    Parameters
    ----------
    path : str or os.PathLike
        File name.
    vf : ValueFunction
        The value function.
    model_path : str or os.PathLike, optional
        The latent model's file (must exist).

    """
    header = {'grid': vf.grid.settings(), 'meta': vf.meta,
              'model_path': None, 'model_sha256': None}
    if model_path is not None:
        model_path = os.path.abspath(os.fspath(model_path))
        if not os.path.isfile(model_path):
            raise ValueError(f'model_path must be an existing file, got {model_path!r}')
        header['model_path'] = model_path
        header['model_sha256'] = file_sha256(model_path)
    model_file.save_arrays(path, KIND, header, {'weights': np.asarray(vf.weights, float)})


def load_value_function(path, *, check_model=True):
    """
    Read a value function written by :func:`save_value_function`.

    Parameters
    ----------
    path : str or os.PathLike
        File name.
    check_model : bool
        Raise ``ValueError`` when the referenced model file exists and its SHA-256
        differs from the stored one.

    Returns
    -------
    ValueFunction
        With ``meta['model_path']`` and ``meta['model_sha256']`` set from the file.

    """
    from latent_control.rl.td0 import ValueFunction
    header, arrays = model_file.load_arrays(path, KIND)
    g = header['grid']
    grid = RBFGrid(g['lower'], g['upper'], g['n'], width=g['width'], window=g['window'],
                   tol=g['tol'])
    meta = dict(header.get('meta') or {})
    meta['model_path'] = header.get('model_path')
    meta['model_sha256'] = header.get('model_sha256')
    mp = meta['model_path']
    if check_model and mp and os.path.isfile(mp):
        if file_sha256(mp) != meta['model_sha256']:
            raise ValueError(f'model file {mp!r} changed since the value function {path!r} '
                             'was saved (SHA-256 differs)')
    return ValueFunction(grid, arrays['weights'], meta)


def load_with_model(path):
    """
    Read a value function and the latent model it references.

    Parameters
    ----------
    path : str or os.PathLike
        File name.

    Returns
    -------
    vf : ValueFunction
    model : object
        :func:`latent_control.gplvm.load_model` of the referenced file.

    """
    vf = load_value_function(path, check_model=True)
    mp = vf.meta.get('model_path')
    if not mp:
        raise ValueError(f'value function {path!r} references no model file')
    from latent_control.gplvm import load_model
    return vf, load_model(mp)

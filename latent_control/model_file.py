"""
Versioned, pickle-free model files (numpy ``.npz`` + JSON header).

Format ``latent_control.model_file`` version 1
----------------------------------------------
A file is a ZIP archive as written by :func:`numpy.savez` (uncompressed), read
back with ``allow_pickle=False``. It holds

- ``__header__``: a 0-d numpy unicode array whose text is a JSON object::

      {"format": "latent_control.model_file", "version": 1,
       "kind": "<what the file holds, e.g. gplvm, sparse_gplvm, value_function>",
       "created": "<UTC ISO time>",
       "arrays": {"<name>": {"dtype": "<numpy dtype str>", "shape": [...]}, ...},
       "header": {<the owner's JSON settings/metadata>}}

- one ``<name>.npy`` member per array listed in ``arrays`` (numeric, bool or
  fixed-width string dtypes only; object arrays are refused). Names use the
  characters ``A-Za-z0-9_.+-`` and must not start with ``__``; owners namespace
  their arrays with dots (e.g. ``encoder.gp.alpha``).

Writes are atomic: the archive goes to a temporary file in the target directory,
is flushed and fsynced, then ``os.replace``-d over the target (and the directory
fsynced), so a reader never sees a half-written file. Reading checks the ZIP
structure and CRCs, the format name, the version, the kind and that every listed
array is present with its dtype and shape; any failure raises
:class:`ModelFileError` (a ``ValueError``) naming the file and the problem.

API
---
- ``save_arrays(path, kind, header, arrays)``: write a file.
- ``load_arrays(path, kind=None) -> (header, arrays)``: read it (``kind`` checked
  when given); ``arrays`` is a dict of numpy arrays.
- ``read_kind(path) -> str``: the kind of a valid file.
- ``check_metadata(metadata) -> dict``: validate user metadata (a JSON-serialisable
  dict with string keys) and return a deep copy. The GPLVM files store it under
  the header key ``metadata`` (``model.save(path, metadata={'joint_names': [...]})``,
  read back as ``model.metadata_``).
"""

import datetime
import json
import os
import re
import zipfile

from latent_control import atomic_file
import numpy as np

__all__ = ['ModelFileError', 'save_arrays', 'load_arrays', 'read_kind', 'check_metadata',
           'FORMAT', 'VERSION']

FORMAT = 'latent_control.model_file'
VERSION = 1
_HEADER = '__header__'
_NAME_RE = re.compile(r'^[A-Za-z0-9_.+\-]+$')


class ModelFileError(ValueError):
    """A model file is missing, corrupted, truncated, foreign or of the wrong kind."""


def _check_arrays(arrays):
    out = {}
    for name, value in arrays.items():
        if not isinstance(name, str) or not _NAME_RE.match(name) or name.startswith('__'):
            raise ValueError(f'array name {name!r} must match [A-Za-z0-9_.+-]+ and not start '
                             f'with "__"')
        a = np.asarray(value)
        if a.dtype.kind not in 'biufcUS':
            raise ValueError(f'array {name!r} has dtype {a.dtype}; only numeric, bool and '
                             f'string arrays can be stored')
        out[name] = a
    return out


def check_metadata(metadata):
    """
    Validate user metadata and return a deep copy.

    Parameters
    ----------
    metadata : dict
        String keys; values of JSON types (dict, list, str, int, float, bool, None;
        tuples become lists), e.g. ``{'joint_names': ['j1', 'j2']}``.

    Returns
    -------
    dict
        The metadata after a JSON round trip (what a saved file gives back).

    """
    if not isinstance(metadata, dict):
        raise ValueError(f'metadata must be a dict, got {type(metadata).__name__}')
    for key in metadata:
        if not isinstance(key, str):
            raise ValueError(f'metadata keys must be strings, got {key!r}')
    try:
        return json.loads(json.dumps(metadata, allow_nan=True))
    except (TypeError, ValueError) as exc:
        raise ValueError(f'metadata must be JSON-serialisable: {exc}') from exc


def save_arrays(path, kind, header, arrays):
    """
    Atomically write a model file.

    Parameters
    ----------
    path : str or os.PathLike
        Target file (written exactly there; no extension is added).
    kind : str
        What the file holds (checked by ``load_arrays``).
    header : dict
        JSON-serialisable metadata (settings, hyperparameters, ...).
    arrays : dict of str -> array
        Named numeric arrays.

    """
    if not isinstance(kind, str) or not kind:
        raise ValueError(f'kind must be a non-empty string, got {kind!r}')
    arrays = _check_arrays(arrays)
    meta = {
        'format': FORMAT, 'version': VERSION, 'kind': kind,
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(),
        'arrays': {n: {'dtype': a.dtype.str, 'shape': list(a.shape)} for n, a in arrays.items()},
        'header': header,
    }
    try:
        text = json.dumps(meta, allow_nan=True)
    except TypeError as exc:
        raise ValueError(f'header must be JSON-serialisable: {exc}') from exc
    atomic_file.atomic_write_npz(path, {_HEADER: np.array(text), **arrays})


def _read(path, kind, with_arrays):
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ModelFileError(f'{path}: no such model file')
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f'{path}: not a latent_control model file (not a ZIP/npz archive; '
                             f'corrupted or truncated?)')
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = set(npz.files)
            if _HEADER not in names:
                raise ModelFileError(f'{path}: not a latent_control model file (no header)')
            meta = json.loads(str(npz[_HEADER][()]))
            if not isinstance(meta, dict) or meta.get('format') != FORMAT:
                raise ModelFileError(f'{path}: foreign file (format {meta.get("format")!r}, '
                                     f'expected {FORMAT!r})' if isinstance(meta, dict) else
                                     f'{path}: malformed header')
            version = meta.get('version')
            if not isinstance(version, int) or version < 1 or version > VERSION:
                raise ModelFileError(f'{path}: unsupported format version {version!r} '
                                     f'(this code reads up to {VERSION})')
            if kind is not None and meta.get('kind') != kind:
                raise ModelFileError(f'{path}: holds kind {meta.get("kind")!r}, expected '
                                     f'{kind!r}')
            listed = meta.get('arrays')
            if not isinstance(listed, dict) or 'header' not in meta:
                raise ModelFileError(f'{path}: malformed header')
            missing = set(listed) - names
            if missing:
                raise ModelFileError(f'{path}: arrays missing (truncated?): {sorted(missing)}')
            arrays = {}
            if with_arrays:
                for name, spec in listed.items():
                    a = npz[name]
                    if a.dtype.str != spec['dtype'] or list(a.shape) != list(spec['shape']):
                        raise ModelFileError(f'{path}: array {name!r} is {a.dtype.str} '
                                             f'{a.shape}, header says {spec}')
                    arrays[name] = a
    except ModelFileError:
        raise
    except (zipfile.BadZipFile, ValueError, KeyError, EOFError, OSError, TypeError,
            UnicodeDecodeError) as exc:
        raise ModelFileError(f'{path}: corrupted or truncated model file: {exc}') from exc
    return meta, arrays


def load_arrays(path, kind=None):
    """
    Read a model file written by :func:`save_arrays`.

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    kind : str, optional
        Expected kind; a different kind raises ``ModelFileError``.

    Returns
    -------
    header : dict
        The owner's header as saved.
    arrays : dict of str -> numpy.ndarray

    Raises
    ------
    ModelFileError
        Missing, corrupted, truncated, foreign, newer-version or wrong-kind file.

    """
    meta, arrays = _read(path, kind, True)
    return meta['header'], arrays


def read_kind(path):
    """Return the ``kind`` of a valid model file (raises ``ModelFileError`` otherwise)."""
    meta, _ = _read(path, None, False)
    return meta.get('kind')

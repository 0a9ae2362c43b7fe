"""
Atomic ``.npz`` writes: a reader sees the previous complete file or the new one, never a mix.

The archive goes to a temporary file in the target directory, is flushed and
``fsync``-ed, then ``os.replace``-d over the target, and the directory is
``fsync``-ed (best effort). On any failure the temporary file is removed and the
target is left untouched.
"""

import os
import tempfile

import numpy as np

__all__ = ['atomic_write_npz', 'fsync_dir']


def fsync_dir(directory):
    """
    ``fsync`` a directory so a rename in it survives a crash (best effort).

    Parameters
    ----------
    directory : str or os.PathLike
        The directory; errors opening or syncing it are ignored.

    """
    try:
        fd = os.open(os.fspath(directory), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_npz(path, arrays):
    """
    Write ``arrays`` with :func:`numpy.savez` (uncompressed) to ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Target file (written exactly there; no extension is added); its directory
        must exist.
    arrays : dict of str -> array_like
        The archive members, passed to :func:`numpy.savez` as keywords.

    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', suffix='.tmp',
                               dir=directory)
    try:
        with os.fdopen(fd, 'wb') as handle:
            np.savez(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    fsync_dir(directory)

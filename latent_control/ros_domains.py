"""
Lease a ROS domain id that no other process on this machine is using right now.

Tests and the demo each run their nodes in a domain of their own so that parallel runs
never hear each other. A lease is an exclusive ``flock`` on a small file per id (in
``$LATENT_CONTROL_DOMAIN_DIR`` or the temp directory); the kernel drops it when the
holder exits, even on SIGKILL, so a crashed run never blocks an id. Pure Python (only
the standard library), so the demo launcher and the test fixtures use it before any
ROS context exists.
"""

import fcntl
import os
from pathlib import Path
import random
import tempfile

# Ids 0-101 are safe with Fast DDS's port mapping; 0 is the users' default, so skip it.
FIRST_ID = 1
LAST_ID = 101


class DomainLease:
    """
    An exclusive hold on one ROS domain id, released by :meth:`release` or at exit.

    Attributes
    ----------
    domain_id : int
        The leased id, in ``[FIRST_ID, LAST_ID]``.

    """

    def __init__(self, domain_id, handle):
        self.domain_id = domain_id
        self._handle = handle

    def release(self):
        """Give the id back (idempotent)."""
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def lock_dir():
    """Return the directory holding the lock files (created if needed)."""
    path = Path(os.environ.get('LATENT_CONTROL_DOMAIN_DIR')
                or Path(tempfile.gettempdir()) / 'latent_control_domains')
    path.mkdir(parents=True, exist_ok=True)
    return path


def acquire_domain_id(rng=None):
    """
    Lease a free domain id.

    Parameters
    ----------
    rng : random.Random or None
        Chooses where the search starts, so parallel runs rarely contend.

    Returns
    -------
    DomainLease

    Raises
    ------
    RuntimeError
        If every id in ``[FIRST_ID, LAST_ID]`` is held by another process.

    """
    rng = rng or random.Random()
    ids = list(range(FIRST_ID, LAST_ID + 1))
    start = rng.randrange(len(ids))
    directory = lock_dir()
    for domain_id in ids[start:] + ids[:start]:
        handle = open(directory / f'{domain_id}.lock', 'a+')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return DomainLease(domain_id, handle)
    raise RuntimeError(f'all ROS domain ids {FIRST_ID}-{LAST_ID} are leased on this machine')

"""
Locate the YAML and XML files shipped in the package's ``config/`` directory.

A colcon install and a wheel install put them under ``<prefix>/share/latent_control/
config``; an editable ``pip install -e .`` installs no data files, so the source tree's
``config/`` next to the package is used there.
"""

import os
from pathlib import Path
import sys

PACKAGE = 'latent_control'


def config_dir():
    """
    Return the directory that holds the installed configuration files.

    Returns
    -------
    pathlib.Path
        The first existing candidate of: ``$AMENT_PREFIX_PATH`` entries'
        ``share/latent_control/config``, ``sys.prefix/share/latent_control/config``
        and the source tree's ``config/``.

    Raises
    ------
    FileNotFoundError
        If none of the candidates exists.

    """
    candidates = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'share' / PACKAGE / 'config')
    candidates.append(Path(sys.prefix) / 'share' / PACKAGE / 'config')
    candidates.append(Path(__file__).resolve().parent.parent / 'config')
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        'latent_control config directory not found; looked in: '
        + ', '.join(str(c) for c in candidates))


def config_file(name):
    """
    Return the path of one shipped configuration file.

    Parameters
    ----------
    name : str
        File name inside ``config/``, e.g. ``'sim_driver_lwr.yaml'``.

    Returns
    -------
    pathlib.Path

    """
    path = config_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f'no config file {name!r} in {path.parent}')
    return path

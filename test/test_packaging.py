"""
The `ros2 run` layout, proven with a real colcon build.

A colcon build of the package (colcon and ament-package from PyPI) installs every
executable, the ament index marker and the config files.
"""

import configparser
import os
from pathlib import Path
import re
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = 'latent_control'


def console_scripts():
    """Return the console script names declared in setup.py."""
    text = (ROOT / 'setup.py').read_text()
    return re.findall(r"'([\w-]+) = latent_control\.[\w.]+:main'", text)


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    work = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ)
    env['PATH'] = str(Path(sys.executable).parent) + os.pathsep + env.get('PATH', '')
    result = subprocess.run(
        ['colcon', 'build', '--base-paths', str(ROOT), '--build-base', str(work / 'build'),
         '--install-base', str(work / 'install'), '--event-handlers', 'console_direct-'],
        cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return work / 'install' / PACKAGE


def test_every_interface_executable_is_declared():
    scripts = set(console_scripts())
    assert {'sim_driver', 'recorder', 'model', 'policy', 'demonstrator'} <= scripts


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    assert cfg['develop']['script_dir'] == '$base/lib/latent_control'
    assert cfg['install']['install_scripts'] == '$base/lib/latent_control'


def test_colcon_installs_executables(colcon_install):
    for name in console_scripts():
        exe = colcon_install / 'lib' / PACKAGE / name
        assert exe.is_file(), f'{exe} missing'
        assert os.access(exe, os.X_OK), f'{exe} not executable'


def test_colcon_installs_ament_marker_and_manifest(colcon_install):
    share = colcon_install / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (share / PACKAGE / 'package.xml').read_text() == (ROOT / 'package.xml').read_text()


def test_colcon_installs_config_files(colcon_install):
    shipped = sorted(p.name for p in (ROOT / 'config').iterdir()
                     if p.suffix in ('.yaml', '.xml'))
    installed = sorted(p.name for p in (colcon_install / 'share' / PACKAGE / 'config').iterdir())
    assert shipped and installed == shipped


def test_installed_package_finds_its_config(colcon_install):
    site = next((colcon_install / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ)
    env['PYTHONPATH'] = str(site)
    env['AMENT_PREFIX_PATH'] = str(colcon_install)
    code = ('import latent_control, latent_control.config_files as c; '
            'print(latent_control.__file__); print(c.config_dir())')
    out = subprocess.run([sys.executable, '-c', code], env=env, cwd=site, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    module_file, config = out.stdout.split()
    assert module_file.startswith(str(site))
    assert config == str(colcon_install / 'share' / PACKAGE / 'config')

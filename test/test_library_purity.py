"""The library part (everything outside latent_control/nodes) never imports rclpy."""

import pkgutil
import subprocess
import sys

import latent_control

LIBRARY = sorted(
    m.name for m in pkgutil.walk_packages(latent_control.__path__, 'latent_control.')
    if not m.name.startswith('latent_control.nodes'))


def test_library_modules_import_without_rclpy():
    # A child interpreter whose rclpy import fails: any library module that needs it
    # (directly or through another module) raises, and its name is reported.
    code = (
        'import sys, importlib\n'
        'class Block:\n'
        '    def find_spec(self, name, path=None, target=None):\n'
        "        if name == 'rclpy' or name.startswith('rclpy.'):\n"
        "            raise ImportError('rclpy blocked')\n"
        'sys.meta_path.insert(0, Block())\n'
        'bad = []\n'
        'for name in sys.argv[1:]:\n'
        '    try:\n'
        '        importlib.import_module(name)\n'
        '    except ImportError as exc:\n'
        "        bad.append(f'{name}: {exc}')\n"
        "print('\\n'.join(bad))\n")
    out = subprocess.run([sys.executable, '-c', code] + LIBRARY, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert LIBRARY and 'latent_control.gplvm' in LIBRARY
    assert out.stdout.strip() == '', out.stdout

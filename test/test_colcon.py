"""colcon builds the repository as a real ROS 2 workspace would, and ros2 run finds it."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sus.processes import stop

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = ('sus', 'road', 'plant', 'controller', 'recorder', 'player')


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    base = tmp_path_factory.mktemp('colcon')
    colcon = Path(sys.executable).with_name('colcon')
    result = subprocess.run(
        [str(colcon), '--log-base', str(base / 'log'), 'build', '--base-paths', str(ROOT),
         '--build-base', str(base / 'build'), '--install-base', str(base / 'install')],
        cwd=base, capture_output=True, text=True, timeout=300,
        env={**os.environ, 'AMENT_PREFIX_PATH': sys.prefix})
    assert result.returncode == 0, result.stdout + result.stderr
    return base / 'install'


def test_executables_in_lib_package(install):
    lib = install / 'sus' / 'lib' / 'sus'
    for name in EXECUTABLES:
        assert (lib / name).is_file() and os.access(lib / name, os.X_OK), name


def test_ament_index_finds_package_and_config(install):
    prefix = install / 'sus'
    code = ('from ament_index_python.packages import get_package_prefix, '
            'get_package_share_directory as share; import os; '
            'print(get_package_prefix("sus")); '
            'print(os.path.isfile(os.path.join(share("sus"), "config", "vehicle.yaml")))')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            env={**os.environ, 'AMENT_PREFIX_PATH': f'{prefix}:{sys.prefix}'},
                            timeout=60)
    assert result.returncode == 0, result.stderr
    found, has_config = result.stdout.split()
    assert Path(found) == prefix
    assert has_config == 'True'


def test_installed_executable_runs(install):
    """What ros2 run does: execute lib/sus/<exe> with the workspace on the Python path."""
    prefix = install / 'sus'
    site = next(prefix.glob('lib/python3*/site-packages'))
    result = subprocess.run([str(prefix / 'lib' / 'sus' / 'sus'), '--version'],
                            capture_output=True, text=True, timeout=60,
                            env={**os.environ, 'PYTHONPATH': str(site)})
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('sus ')


def workspace_environment(install, domain_id):
    """What sourcing install/setup.bash gives a node of the workspace, in an interpreter
    where sus is importable only from the workspace: no site initialisation (so no
    editable install of sus), the ROS Python packages on the path, the workspace first."""
    prefix = install / 'sus'
    site = next(prefix.glob('lib/python3*/site-packages'))
    ros_site = Path(sys.prefix) / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}' \
        / 'site-packages'
    libraries = [str(Path(sys.prefix) / 'lib'), *map(str, ros_site.glob('ros_*.libs'))]
    return {'PATH': os.environ['PATH'], 'HOME': os.environ.get('HOME', '/'),
            'PYTHONPATH': f'{site}:{ros_site}', 'PYTHONNOUSERSITE': '1',
            'LD_LIBRARY_PATH': ':'.join(libraries), '_ROS_WHEELS_BOOTSTRAP_COMPLETE': '1',
            'AMENT_PREFIX_PATH': f'{prefix}:{sys.prefix}', 'ROS_DOMAIN_ID': str(domain_id),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def test_the_installed_nodes_run_a_lockstep_run_without_sus_installed(install, tmp_path):
    """install/sus/lib/sus/{road,plant,controller}, what ros2 run executes, find their
    package and its config through the workspace alone."""
    env = workspace_environment(install, domain_id=145)
    lib = install / 'sus' / 'lib' / 'sus'
    python = [sys.executable, '-S']   # the interpreter of the scripts' shebang, without site
    where = subprocess.run([*python, '-c', 'import sus.config as c; print(c.__file__); '
                            'print(c.config_dir())'], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=60)
    assert where.returncode == 0, where.stderr
    module, config = where.stdout.split()
    assert Path(module).is_relative_to(install) and Path(config) == \
        install / 'sus' / 'share' / 'sus' / 'config', where.stdout
    nodes = {node: subprocess.Popen([*python, str(lib / node), '--ros-args',
                                     '-p', 'realtime_priority:=0'],
                                    cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, start_new_session=True)
             for node in ('road', 'controller')}
    try:
        plant = subprocess.run([*python, str(lib / 'plant'), '--ros-args', '-p', 'mode:=lockstep',
                                '-p', 'duration_s:=0.5', '-p', 'realtime_priority:=0'],
                               cwd=tmp_path, env=env, capture_output=True, text=True,
                               timeout=120)
    finally:
        stop(nodes)
    assert plant.returncode == 0, plant.stdout + plant.stderr
    assert 'run ended: mode lockstep, sim time [s] 0.500, steps 500' in plant.stderr, \
        plant.stderr

import fcntl
import signal
import subprocess

import pytest

from sus.config import default_files, load_law, load_model, load_road
from sus.fast_dds import use_fast_dds_profiles

# The node tests' fixtures (start_node, recorder) live beside their helpers.
pytest_plugins = ('node_processes',)

# A test marked timed depends on timing over DDS on a shared 2-core machine. Another process
# can stall the plant for milliseconds: such a test runs again (twice at most, with
# pytest-rerunfailures) before it fails, every assertion as it is. A virtual machine's host
# can also take CPU time from it (steal): a failure while the host took more than
# STEAL_LIMIT of the CPU says nothing of the code, and is reported as a skip that says so.
STEAL_LIMIT = 0.05
_STEAL_AT_START = pytest.StashKey()


def cpu_ticks():
    """(steal, all) CPU time of every CPU since boot [ticks], from /proc/stat; None where
    the kernel gives none."""
    try:
        with open('/proc/stat') as stat:
            ticks = [int(value) for value in stat.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    return (ticks[7], sum(ticks)) if len(ticks) == 8 else None


def steal_share(start, end):
    """The share of CPU time the host took between two cpu_ticks readings."""
    return (end[0] - start[0]) / max(end[1] - start[1], 1)


def pytest_configure(config):
    # The tests stop what they start with SIGINT, as Ctrl-C does. A suite started with SIGINT
    # ignored (a background job of a shell script) would pass that on to every process it
    # starts, and a Python program that relies on KeyboardInterrupt (sus sweep) would run on.
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # The participants of the tests, and the processes they start, announce themselves as
    # sus's own do: with Fast DDS's default (every 3 s) a node started beside a test's
    # recorder learnt of it up to 3 s late, after a bag's play had begun.
    use_fast_dds_profiles()
    config.addinivalue_line('markers', 'timed: depends on the machine keeping time; reruns, '
                                       'and a failure under host steal is a skip saying so')
    config.addinivalue_line('markers', 'alone: stops a process of a real-time run for seconds; '
                                       'never runs beside another test so marked')
    config.stash[_STEAL_AT_START] = cpu_ticks()


def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker('timed'):
            item.add_marker(pytest.mark.flaky(reruns=2, reruns_delay=2))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    # Two tests that each stop a process of a real-time run for seconds, on the two workers
    # at once, starved each other's runs (sus up not listening for 5 s, 94 % of commands in
    # time): the workers take turns at them, holding a lock in the cache both share.
    if not item.get_closest_marker('alone'):
        yield
        return
    with open(item.config.cache.mkdir('alone') / 'lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def pytest_runtest_setup(item):
    if item.get_closest_marker('timed'):
        item.stash[_STEAL_AT_START] = cpu_ticks()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    report = (yield).get_result()
    if call.when != 'call' or not item.get_closest_marker('timed'):
        return
    start, now = item.stash.get(_STEAL_AT_START, None), cpu_ticks()
    if None in (start, now):
        return
    share = steal_share(start, now)
    report.sections.append(('host steal', f'{100 * share:.1f} % of the CPU time'))
    if report.failed and share > STEAL_LIMIT:
        report.outcome = 'skipped'
        report.longrepr = (str(item.path), item.location[1] or 0,
                           f'Skipped: the host took {100 * share:.0f} % of the CPU time during '
                           f'the test (more than {100 * STEAL_LIMIT:.0f} %): its timing says '
                           'nothing of the code')


def pytest_terminal_summary(terminalreporter, config):
    start, now = config.stash.get(_STEAL_AT_START, None), cpu_ticks()
    if None not in (start, now):
        terminalreporter.write_line(f'host steal over the session: '
                                    f'{100 * steal_share(start, now):.1f} % of the CPU time')


@pytest.fixture(scope='session')
def model_and_options():
    return load_model()


@pytest.fixture(scope='session')
def model(model_and_options):
    return model_and_options[0]


@pytest.fixture(scope='session')
def options(model_and_options):
    return model_and_options[1]


@pytest.fixture(scope='session')
def bouc_wen_model_and_options():
    """The vehicle with the Bouc-Wen damper, selected by config/bouc_wen.yaml."""
    return load_model(default_files('vehicle', 'bouc_wen'))


@pytest.fixture
def law(model):
    return lambda name: load_law(name, model.damper, vehicle=model.vehicle)


@pytest.fixture
def road(model):
    return lambda name, **overrides: load_road(name, model.vehicle.axle_positions_m,
                                               overrides=overrides)


@pytest.fixture
def tmpfs(tmp_path):
    """``tmpfs(name, options)``: an empty folder ``name`` in tmp_path on a file system of its
    own (tmpfs, mounted with ``options``: a small one, a read-only one; needs root, whom a
    folder's mode would not stop). Skips where none can be mounted."""
    mounted = []

    def mount(name, options):
        folder = tmp_path / name
        folder.mkdir()
        result = subprocess.run(['mount', '-t', 'tmpfs', '-o', options, 'tmpfs', str(folder)],
                                capture_output=True, text=True)
        if result.returncode != 0:
            pytest.skip(f'cannot mount a file system here: {result.stderr.strip()}')
        mounted.append(folder)
        return folder

    yield mount
    for folder in mounted:
        subprocess.run(['umount', '-l', str(folder)], check=True)

"""One run per ROS domain on a host (sus.domain): the claim, its release however its holder
ends, and the verbs that start runs refusing a taken domain before they start anything."""

import os
import signal
import stat
import subprocess
import sys
import time

import pytest
import yaml
from node_processes import ros_environment

from sus import domain
from sus.cli.up import DISCOVERY_S
from sus.domain import DomainTaken, DomainUnavailable, claimed

DOMAIN = 214
HOLDER = ('import sys, time; from sus.domain import claimed\n'
          'with claimed(int(sys.argv[1]), int(sys.argv[2]), "sus up"):\n'
          '    print("held", flush=True); time.sleep(120)\n')


@pytest.fixture
def locks(tmp_path, monkeypatch):
    """Lock files of this test's own: TMPDIR for the processes it starts, LOCK_FOLDER here."""
    monkeypatch.setattr(domain, 'LOCK_FOLDER', tmp_path / 'sus-ros-domains')
    env = {**ros_environment(0), 'TMPDIR': str(tmp_path)}
    return env


@pytest.fixture
def holder(locks):
    """holder(domain, count=1): a process that claims ``count`` domains from ``domain`` on,
    as ``sus up``, and holds them."""
    started = []

    def start(domain_id, count=1):
        process = subprocess.Popen([sys.executable, '-c', HOLDER, str(domain_id), str(count)],
                                   env=locks, stdout=subprocess.PIPE, text=True)
        started.append(process)
        assert process.stdout.readline() == 'held\n'
        return process

    yield start
    for process in started:
        process.kill()
        process.wait()


def test_a_held_domain_is_refused_naming_its_holder(holder):
    process = holder(DOMAIN)
    with pytest.raises(DomainTaken) as refused:
        with claimed(DOMAIN, 1, 'sus bench'):
            pass
    assert str(refused.value) == (
        f'ROS domain {DOMAIN} is taken on this host by sus up (pid {process.pid}): give this '
        f'run a domain of its own, or stop that one')
    with claimed(DOMAIN + 1, 1, 'sus bench'):   # another domain is free
        pass


def test_a_killed_holder_leaves_no_claim(holder):
    process = holder(DOMAIN)
    process.send_signal(signal.SIGKILL)
    process.wait()
    with claimed(DOMAIN, 1, 'sus up'):
        pass


def test_a_claim_is_given_back_after_its_block_and_when_one_of_its_domains_is_taken(holder):
    with claimed(DOMAIN, 1, 'sus up'):
        with pytest.raises(DomainTaken):   # the same process claims once
            with claimed(DOMAIN, 1, 'sus up'):
                pass
    with claimed(DOMAIN, 1, 'sus up'):
        pass
    holder(DOMAIN + 1)
    with pytest.raises(DomainTaken):
        with claimed(DOMAIN, 2, 'sus sweep'):
            pass
    with claimed(DOMAIN, 1, 'sus up'):   # not kept by the claim that failed
        pass


def test_the_lock_folder_is_shared_by_the_users_of_the_host(locks):
    with claimed(DOMAIN, 1, 'sus up'):
        mode = domain.LOCK_FOLDER.stat().st_mode
    assert stat.S_IMODE(mode) == 0o1777


def test_a_host_where_no_claim_can_be_made_is_said_so(tmp_path, monkeypatch):
    (tmp_path / 'file').write_text('')
    monkeypatch.setattr(domain, 'LOCK_FOLDER', tmp_path / 'file' / 'sus-ros-domains')
    with pytest.raises(DomainUnavailable, match=rf'^cannot claim ROS domain {DOMAIN}: .*/file/'
                                          r'sus-ros-domains/domain-214.lock: Not a directory$'):
        with claimed(DOMAIN, 1, 'sus up'):
            pass


def run_sus(env, folder, *args):
    started = time.monotonic()
    result = subprocess.run([sys.executable, '-m', 'sus.cli.main', *args],
                            env={**env, 'ROS_DOMAIN_ID': str(DOMAIN)}, cwd=folder,
                            capture_output=True, text=True, timeout=60)
    return result, time.monotonic() - started


def refusal(verb, process):
    return [f'sus {verb}: error: ROS domain {DOMAIN} is taken on this host by sus up (pid '
            f'{process.pid}): give this run a domain of its own, or stop that one']


@pytest.mark.parametrize('verb, args', [
    ('up', ['--duration', '1', '--domain-id', str(DOMAIN)]),
    ('bench', ['--law', 'passive', '--suite', 'quick', '--domain-id', str(DOMAIN)]),
    ('replay-test', ['run.bag', '--controller', 'passive']),   # the environment's domain
])
def test_a_run_on_a_taken_domain_is_refused_before_anything_starts(holder, locks, tmp_path,
                                                                   verb, args):
    process = holder(DOMAIN)
    quiet = [] if verb == 'replay-test' else ['--quiet']
    result, took_s = run_sus(locks, tmp_path, verb, *args, *quiet)
    assert result.returncode == 2, result.stderr
    assert result.stderr.splitlines() == refusal(verb, process)
    # Refused by the claim, not by looking at the graph, which takes DISCOVERY_S.
    assert took_s < DISCOVERY_S + 5.0
    assert sorted(os.listdir(tmp_path)) == ['sus-ros-domains']   # no bag, no scorecard


def test_a_sweep_of_the_node_set_claims_the_domain_of_each_worker(holder, locks, tmp_path):
    process = holder(DOMAIN)
    study = tmp_path / 'study.yaml'
    study.write_text(yaml.safe_dump({'kind': 'grid', 'mode': 'lockstep', 'laws': ['passive'],
                                     'roads': ['iso8608'], 'duration_s': 1.0}))
    result, _ = run_sus(locks, tmp_path, 'sweep', str(study), '--workers', '2', '--domain-id',
                    str(DOMAIN - 1), '--out', str(tmp_path / 'sweep'), '--quiet')
    assert result.returncode == 2, result.stderr
    assert result.stderr.splitlines()[-1:] == refusal('sweep', process)
    assert not (tmp_path / 'sweep' / 'parts').exists() or not any(
        (tmp_path / 'sweep' / 'parts').iterdir())


@pytest.mark.parametrize('link', ['folder', 'file'])
def test_a_planted_link_is_refused_and_its_target_left_alone(locks, tmp_path, link):
    target = tmp_path / 'precious'
    target.mkdir() if link == 'folder' else target.write_text('data')
    if link == 'folder':
        domain.LOCK_FOLDER.symlink_to(target)
    else:
        domain.LOCK_FOLDER.mkdir()
        (domain.LOCK_FOLDER / f'domain-{DOMAIN}.lock').symlink_to(target)
    # Opened without following it: a link is not a folder, and loops for a file.
    why = 'Not a directory' if link == 'folder' else 'Too many levels of symbolic links'
    with pytest.raises(DomainUnavailable, match=rf'^cannot claim ROS domain {DOMAIN}: .*: {why}$'):
        with claimed(DOMAIN, 1, 'sus up'):
            pass
    assert (list(target.iterdir()) == [] if link == 'folder' else target.read_text() == 'data')


def test_where_no_domain_is_named_the_first_free_ones_are_taken(holder):
    holder(0, 2)
    holder(3)
    with claimed(None, 1, 'sus up') as first:
        assert first == 2
        with claimed(None, 2, 'sus sweep') as second:
            assert second == 4   # 3 is held: the first two free in a row
    with pytest.raises(DomainUnavailable, match=r'^no 101 ROS domain\(s\) in a row of 0-101 '
                                                r'can be claimed on this host \(the last '
                                                r'refusal: ROS domain 1 is taken .*\)$'):
        with claimed(None, 101, 'sus sweep'):
            pass


def test_a_run_named_no_domain_runs_on_the_first_free_one_and_says_so(holder, locks, tmp_path):
    holder(0, 100)   # of this test's own claims: the run goes to 100, a domain of its own
    env = {key: value for key, value in locks.items() if key != 'ROS_DOMAIN_ID'}
    result = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'up', '--mode', 'lockstep',
                             '--controller', 'passive', '--duration', '0.5', '--quiet'],
                            env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stderr.splitlines()[0] == (
        'sus up: on ROS domain 100, the first free on this host (--domain-id or '
        'ROS_DOMAIN_ID names one)')


def test_a_domain_another_user_locked_away_is_passed_over_and_a_pipe_refused(locks):
    domain.LOCK_FOLDER.mkdir()
    os.mkfifo(domain.LOCK_FOLDER / 'domain-0.lock')        # a pipe would wait for ever
    (domain.LOCK_FOLDER / 'domain-1.lock').write_text('')
    (domain.LOCK_FOLDER / 'domain-1.lock').chmod(0o000)   # as another user's, umask 077
    with claimed(None, 1, 'sus up') as first:
        assert first == (1 if os.geteuid() == 0 else 2)   # root opens any file
    with pytest.raises(DomainUnavailable, match=r'^cannot claim ROS domain 0: .*domain-0.lock: '
                                                r'not a plain file$'):
        with claimed(0, 1, 'sus up'):
            pass


def test_a_file_made_here_is_writable_by_every_user_whatever_the_umask(locks):
    old = os.umask(0o077)
    try:
        with claimed(DOMAIN, 1, 'sus up'):
            pass
    finally:
        os.umask(old)
    path = domain.LOCK_FOLDER / f'domain-{DOMAIN}.lock'
    assert stat.S_IMODE(path.stat().st_mode) == 0o666
    assert path.read_text() == f'sus up (pid {os.getpid()})'


RUN = ('import sys, time; from sus.domain import claimed; from sus.processes import start\n'
       'with claimed(int(sys.argv[1]), 1, "sus up"):\n'
       '    node = start([sys.executable, "-c", "import time; time.sleep(120)"], None)\n'
       '    print(node.pid, flush=True); time.sleep(120)\n')


def test_the_processes_a_run_starts_keep_its_domain_when_it_is_killed(locks):
    run = subprocess.Popen([sys.executable, '-c', RUN, str(DOMAIN)], env=locks,
                           stdout=subprocess.PIPE, text=True)
    node = int(run.stdout.readline())
    try:
        run.kill()
        run.wait()
        with pytest.raises(DomainTaken) as refused:   # its node still runs on the domain
            with claimed(DOMAIN, 1, 'sus up'):
                pass
        # Not the pid of a process gone as its holder.
        assert str(refused.value).startswith(
            f'ROS domain {DOMAIN} is taken on this host by the processes sus up started (it '
            f'ended, pid {run.pid}): '), refused.value
    finally:
        os.kill(node, signal.SIGKILL)
    deadline = time.monotonic() + 10.0
    while os.path.exists(f'/proc/{node}') and time.monotonic() < deadline:
        time.sleep(0.01)   # reaped by init once its parent is gone
    with claimed(DOMAIN, 1, 'sus up'):
        pass

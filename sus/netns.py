"""Two hosts on one machine: network namespaces ``plant`` and ``controller`` joined by a link.

The link is a veth pair, or sus.delay_line (two TUN devices carried by a process that
delays, jitters and drops packets) where the kernel has no netem. Nodes started with a
side's ``prefix`` and ``environment`` discover the other side over DDS across the link
alone (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, the other's address in ROS_STATIC_PEERS), as
on two machines (docs/deployment.md). Needs root, iproute2 and, for the delay line,
/dev/net/tun.
"""

import os
import shutil
import subprocess
import sys

SIDES = ('plant', 'controller')
ADDRESSES = {'plant': '10.200.1.1', 'controller': '10.200.1.2'}


def ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


def unavailable(delay_line=False):
    """Why namespaces (and a delay line) cannot be made here, or '' if they can."""
    if os.geteuid() != 0:
        return 'network namespaces need root'
    if not shutil.which('ip') or not shutil.which('tc'):
        return 'iproute2 (ip, tc) is not installed'
    if delay_line and not os.path.exists('/dev/net/tun'):
        return '/dev/net/tun is missing'
    probe = f'sus_probe_{os.getpid()}'
    made = ip('netns', 'add', probe, check=False)
    if made.returncode != 0:
        return f'ip netns add fails: {made.stderr.strip()}'
    ip('netns', 'del', probe, check=False)
    return ''


def other(side):
    return SIDES[1 - SIDES.index(side)]


class Link:
    """The namespaces of one link, named after ``tag``; a veth pair joins them, or, given
    ``delay_line`` (its options: ``['--delay-ms', '1']`` and such), sus.delay_line."""

    def __init__(self, tag, delay_line=None):
        self.namespaces = {'plant': f'sus_plant_{tag}', 'controller': f'sus_ctrl_{tag}'}
        self.devices = {'plant': f'susp{tag}', 'controller': f'susc{tag}'}
        self.delay_line_options = delay_line
        self.delay_line = None

    def create(self):
        for namespace in self.namespaces.values():
            ip('netns', 'add', namespace)
        if self.delay_line_options is None:
            ip('link', 'add', self.devices['plant'], 'type', 'veth',
               'peer', 'name', self.devices['controller'])
        else:
            self.delay_line = subprocess.Popen(
                [sys.executable, '-m', 'sus.delay_line', self.devices['plant'],
                 self.devices['controller'], *self.delay_line_options],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            ready = self.delay_line.stdout.readline()
            if ready != 'ready\n':
                raise RuntimeError(ready + self.delay_line.communicate()[0])
        for side, namespace in self.namespaces.items():
            device = self.devices[side]
            ip('link', 'set', device, 'netns', namespace)
            if self.delay_line is None:
                ip('-n', namespace, 'addr', 'add', f'{ADDRESSES[side]}/24', 'dev', device)
            else:   # TUN devices are point to point
                ip('-n', namespace, 'addr', 'add', ADDRESSES[side], 'peer',
                   ADDRESSES[other(side)], 'dev', device)
            ip('-n', namespace, 'link', 'set', device, 'up')
            ip('-n', namespace, 'link', 'set', 'lo', 'up')
            # DDS discovery multicasts: route it over the link, the only one there is.
            ip('-n', namespace, 'route', 'add', '224.0.0.0/4', 'dev', device)

    def delete(self):
        """Remove the namespaces; returns what the delay line said it carried, if any."""
        carried = ''
        try:
            if self.delay_line is not None:
                self.delay_line.terminate()
                try:
                    carried = self.delay_line.communicate(timeout=10)[0]
                except subprocess.TimeoutExpired:
                    self.delay_line.kill()
                    carried = self.delay_line.communicate()[0]
        finally:
            for namespace in self.namespaces.values():
                ip('netns', 'del', namespace, check=False)   # takes its end of the link along
        return carried

    def shape(self, side, *qdisc):
        """Give the end of ``side`` the root qdisc ``qdisc`` (``tc qdisc add ... root``)."""
        subprocess.run([*self.prefix(side), 'tc', 'qdisc', 'add', 'dev', self.devices[side],
                        'root', *qdisc], check=True, capture_output=True, text=True)

    def prefix(self, side):
        """What runs a command in the namespace of ``side``."""
        return ('ip', 'netns', 'exec', self.namespaces[side])

    @staticmethod
    def environment(side):
        """The variables a node of ``side`` needs to discover the other side."""
        return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
                'ROS_STATIC_PEERS': ADDRESSES[other(side)]}

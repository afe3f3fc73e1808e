"""Open-loop replay harness: a bag's plant topics into a controller node, commands compared.

The controller node (``python -m sus.nodes.controller --ros-args -p law:=LAW``) runs as a
child process. Samples go out one stamp at a time and the harness waits for the command
with that stamp before the next (lockstep), so the comparison does not depend on timing. An
unanswered sample goes again, as the plant repeats a state: the controller sends its answer
again, so that a state or a command lost on the way (the loop topics are best effort) costs
time, not a sample. A controller that ends, or answers none of UNANSWERED_IN_A_ROW samples
in a row, ends the replay at once: the samples asked until then are compared.
"""

import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from sus.bag.analyze import read_recording, run_model
from sus.bag.errors import BagError
from sus.bag.reader import Bag
from sus.bag.topics import COMMAND, PLANT_TOPICS, stamp_ns
from sus.cdr import header_stamp_ns
from sus.nodes.main import run_node
from sus.nodes.stopping import running, signals_received
from sus.processes import new_run_id
from sus_plant import CORNERS

#: Time for the controller process to start and match our endpoints [s].
STARTUP_S = 20.0
REPEAT_S = 0.1   # an unanswered sample is sent again this often
#: A controller that answers none of this many samples in a row is taken for stuck.
UNANSWERED_IN_A_ROW = 5


@dataclass
class Result:
    """Recorded and replayed commands at the compared stamps, (n, 8) each."""

    recorded_A: np.ndarray
    replayed_A: np.ndarray
    recorded_N: np.ndarray
    replayed_N: np.ndarray
    unanswered: int
    #: Why the replay ended before the last sample ('' if it did not): no verdict.
    cut_short: str = ''

    def max_abs_A(self):
        return float(np.max(np.abs(self.replayed_A - self.recorded_A), initial=0.0))

    def table(self):
        current = self.replayed_A - self.recorded_A
        force = self.replayed_N - self.recorded_N
        lines = [f'{len(current)} samples compared, {self.unanswered} unanswered',
                 f'{"corner":<12} {"max |dI| A":>12} {"rms dI A":>12} {"max |dF| N":>12} '
                 f'{"rms dF N":>12}']
        for i, corner in enumerate(CORNERS):
            lines.append(f'{corner:<12} {np.max(np.abs(current[:, i]), initial=0):12.3g} '
                         f'{_rms(current[:, i]):12.3g} '
                         f'{np.nanmax(np.abs(force[:, i]), initial=0):12.3g} '
                         f'{_rms(force[:, i]):12.3g}')
        return '\n'.join(lines)


def _rms(x):
    """rms of the finite values (a recording may lack some force demands)."""
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if len(x) else 0.0


class Harness(Node):
    """The ``replay_test`` node: publishes a recording's plant samples and keeps the
    commands answering them, by stamp."""

    def __init__(self, recording, samples):
        super().__init__('replay_test')
        self.recording = recording
        self.samples = samples
        self.answers = {}
        self.asked = 0   # samples sent so far
        self.cut_short = ''   # Result.cut_short
        self.create_subscription(JointState, COMMAND, self._on_command, 1000)
        self.plant_publishers = {t: self.create_publisher(JointState, t, 1000)
                                 for t in PLANT_TOPICS}

    def publish(self, messages):
        """Publish one sample's messages, [(topic, bytes)]."""
        for topic, data in messages:
            self.plant_publishers[topic].publish(data)

    def _on_command(self, message):
        self.answers[stamp_ns(message)] = (np.asarray(message.position),
                                           np.asarray(message.effort))


def replay(program, path, law, judge, timeout_s=2.0):
    """Replay the bag at ``path`` into a controller running ``law``, as the node
    ``replay_test`` (run_node); returns the exit status ``judge(result)`` gives for the
    Result, 130 if a signal cut the replay short, or 2 and one error line."""
    def make(argv):
        bag = Bag(path)
        return Harness(read_recording(bag, run_model(bag)), _samples(bag))

    def run(harness, executor):
        # A run of its own (sus replay-test claimed the domain): the controller need not
        # look for another before it starts (sus.nodes.graph.refuse_another_run).
        controller = subprocess.Popen([sys.executable, '-m', 'sus.nodes.controller',
                                       '--ros-args', '-p', f'law:={law}', '-p',
                                       f'run_id:={new_run_id()}'])

        def going():
            return running() and controller.poll() is None

        try:
            _wait_for(executor, lambda: harness.count_publishers(COMMAND) and any(
                p.get_subscription_count() for p in harness.plant_publishers.values()),
                      STARTUP_S, 'the controller node did not come up', going)
            stuck = _ask_each(harness, executor, timeout_s, going)
            if controller.poll() is not None:
                stuck = _ended(controller.returncode)
            if stuck:
                harness.cut_short = f'the controller node ({law}) {stuck} after ' \
                                    f'{harness.asked} of {len(harness.samples)} samples'
        finally:
            controller.send_signal(signal.SIGINT)
            try:
                controller.wait(timeout=5)
            except subprocess.TimeoutExpired:
                controller.kill()

    def end(harness):
        if signals_received():
            return 130   # a part compared is no verdict; the status of sus's Ctrl-C
        last_asked = harness.samples[harness.asked - 1][0] if harness.asked else -1
        return judge(_compare(harness.recording, harness.answers, last_asked,
                              harness.cut_short))

    return run_node(program, make, run, end=end, errors=(BagError, RuntimeError, ValueError))


def _samples(bag):
    """[(stamp, [(topic, bytes), ...])] of the plant topics, in stamp order."""
    by_stamp = {}
    for message in bag.messages(PLANT_TOPICS):
        by_stamp.setdefault(header_stamp_ns(message.data), []).append(
            (message.topic, message.data))
    return sorted(by_stamp.items())


def _ask_each(harness, executor, timeout_s, going):
    """Ask for the answer to each sample in turn while ``going()``, counting them in
    ``harness.asked``; '' or, where the controller answered none of UNANSWERED_IN_A_ROW
    samples in a row, that said."""
    in_a_row = 0
    for stamp, messages in harness.samples:
        if not going():
            break
        # The first sample may wait longer: the controller may not read every topic or be
        # active yet.
        first = not harness.asked
        harness.asked += 1
        if _ask(harness, executor, stamp, messages, STARTUP_S if first else timeout_s,
                going):
            in_a_row = 0
            continue
        if first and going():
            raise RuntimeError('the controller did not answer the first sample within '
                               f'{STARTUP_S:g} s')
        in_a_row += 1
        if in_a_row == UNANSWERED_IN_A_ROW:
            return f'answered none of the last {in_a_row} samples ({timeout_s:g} s each)'
    return ''


def _ended(status):
    """How a process that ended with ``status`` (Popen.returncode) ended."""
    if status < 0:
        return f'was killed by {signal.Signals(-status).name}'
    return f'exited with status {status}'


def _ask(harness, executor, stamp, messages, timeout_s, going):
    """Publish one sample's ``messages`` every REPEAT_S until the command answering
    ``stamp`` comes, for at most ``timeout_s`` and while ``going()``; True if it came."""
    give_up = time.monotonic() + timeout_s
    while going() and time.monotonic() < give_up:
        harness.publish(messages)
        _wait_for(executor, lambda: stamp in harness.answers, REPEAT_S, None, going)
        if stamp in harness.answers:
            return True
    return False


def _wait_for(executor, condition, timeout_s, error, going):
    deadline = time.monotonic() + timeout_s
    while not condition() and going():
        if time.monotonic() > deadline:
            if error:
                raise RuntimeError(error)
            return
        executor.spin_once(timeout_sec=0.01)


def _compare(recording, answers, last_asked, cut_short):
    """The Result of the stamps of ``recording`` up to ``last_asked`` [ns]."""
    stamps = np.round(recording.run.time_s * 1e9).astype(np.int64)
    recorded = ~np.isnan(recording.run.current_A[:, 0]) & (stamps <= last_asked)
    hit = np.array([s in answers for s in stamps], dtype=bool) & recorded
    replayed = [answers[s] for s in stamps[hit]]
    current = np.array([r[0] for r in replayed]).reshape(-1, len(CORNERS))
    force = np.array([r[1] for r in replayed]).reshape(-1, len(CORNERS))
    return Result(recording.run.current_A[hit], current, recording.run.force_N[hit], force,
                  int(np.count_nonzero(recorded & ~hit)), cut_short)

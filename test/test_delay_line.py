"""The delay line's behaviour, without devices: each packet held for its delay, jittered
packets overtaking each other, a share dropped, bad settings refused."""

import subprocess
import sys

import numpy as np
import pytest

from sus.delay_line import DelayLine


def carried(line, sent):
    """(end, packet, release time) of ``sent`` [(time, end, packet)], in release order."""
    released = []
    for now, to, packet in sent:
        line.offer(packet, to, now)
    while line.next_due() is not None:
        due = line.next_due()
        released += [(to, packet, due) for to, packet in line.due(due)]
    return released


def test_each_packet_is_held_for_the_delay_in_order():
    sent = [(0.001 * i, i % 2, bytes([i])) for i in range(10)]
    released = carried(DelayLine(delay_s=0.0005), sent)
    assert [packet for _, packet, _ in released] == [packet for _, _, packet in sent]
    assert [to for to, _, _ in released] == [to for _, to, _ in sent]
    np.testing.assert_allclose([due for *_, due in released],
                               [now + 0.0005 for now, _, _ in sent], rtol=0, atol=1e-12)


def test_nothing_is_released_before_its_time():
    line = DelayLine(delay_s=0.001)
    line.offer(b'a', 0, 0.0)
    assert list(line.due(0.000999)) == []
    assert list(line.due(0.001)) == [(0, b'a')]
    assert line.forwarded == [1, 0]


def test_jitter_spreads_the_delay_and_reorders_close_packets():
    sent = [(0.00001 * i, 0, i.to_bytes(2, 'little')) for i in range(2000)]
    released = carried(DelayLine(delay_s=0.001, jitter_s=0.0002, seed=3), sent)
    delays = [due - 0.00001 * int.from_bytes(packet, 'little') for _, packet, due in released]
    assert 0.0008 <= min(delays) and max(delays) <= 0.0012
    assert abs(np.mean(delays) - 0.001) < 1e-5
    order = [int.from_bytes(packet, 'little') for _, packet, _ in released]
    assert order != sorted(order) and sorted(order) == list(range(2000))


def test_loss_drops_its_share_the_same_for_the_same_seed():
    def dropped(seed):
        line = DelayLine(loss=0.05, seed=seed)
        carried(line, [(0.0, 1, b'x')] * 20_000)
        return line.dropped[1], line.forwarded[1]

    lost, forwarded = dropped(7)
    assert lost + forwarded == 20_000
    assert abs(lost / 20_000 - 0.05) < 0.005
    assert dropped(7) == (lost, forwarded)


@pytest.mark.parametrize('settings', [
    dict(delay_s=-0.001), dict(delay_s=0.001, jitter_s=0.002), dict(loss=1.5),
    dict(delay_s=float('nan'))])
def test_settings_no_link_has_are_refused(settings):
    with pytest.raises(ValueError, match='need delay >= jitter >= 0'):
        DelayLine(**settings)


def test_the_command_line_says_what_is_wrong_in_one_line():
    done = subprocess.run([sys.executable, '-m', 'sus.delay_line', 'a', 'b', '--delay-ms',
                           '1', '--jitter-ms', '2'], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        'sus.delay_line: need delay >= jitter >= 0 and 0 <= loss <= 1, got delay 0.001 s, '
        'jitter 0.002 s, loss 0.0']


@pytest.mark.parametrize('ends, problem', [
    (['sus_dl_same', 'sus_dl_same'], 'Device or resource busy'),
    (['sus_dl_a_name_too_long', 'sus_dl_b'], 'a device name has 1 to 15 bytes'),
])
def test_ends_it_cannot_make_are_one_line(ends, problem):
    from sus.netns import unavailable

    reason = unavailable(delay_line=True)
    if reason:
        pytest.skip(reason)
    done = subprocess.run([sys.executable, '-m', 'sus.delay_line', *ends],
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 2, done.stdout
    assert len(done.stderr.strip().splitlines()) == 1 and problem in done.stderr, done.stderr

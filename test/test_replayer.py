"""sus replay-test's harness asks again for an answer lost on the way, as the plant does."""

import pytest

from sus.nodes import replayer
from sus.topics import SUSPENSION_TOPIC


class LossyLink:
    """A harness and an executor over a link that loses the first ``lost`` publications of
    a sample; the controller answers each one that arrives."""

    def __init__(self, lost):
        self.lost = lost
        self.published = 0
        self.answers = {}

    def publish(self, messages):
        self.published += 1
        if self.published > self.lost:
            self.answers[messages[0][1]] = 'answer'

    def spin_once(self, timeout_sec):
        pass


@pytest.fixture(autouse=True)
def quick(monkeypatch):
    """Asked again every ms, running as if rclpy were up."""
    monkeypatch.setattr(replayer, 'REPEAT_S', 0.001)
    monkeypatch.setattr(replayer, 'running', lambda: True)


def test_a_sample_lost_on_the_way_is_sent_again_until_answered():
    link = LossyLink(lost=2)
    assert replayer._ask(link, link, 7, [(SUSPENSION_TOPIC, 7)], timeout_s=5.0)
    assert link.published == 3 and link.answers == {7: 'answer'}


def test_a_sample_never_answered_is_given_up_after_the_timeout():
    link = LossyLink(lost=10**9)
    assert not replayer._ask(link, link, 7, [(SUSPENSION_TOPIC, 7)], timeout_s=0.05)
    assert 10 <= link.published <= 60 and link.answers == {}

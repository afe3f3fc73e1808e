"""``sus switch`` against services that drop answers, as a service does to a client whose
reply reader it has not matched yet: state queries are sent again, transitions are not.
"""

import pytest
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.task import Future

from sus.cli import switch
from sus.cli.switch import Switcher


class DroppingService:
    """A service client whose requests get ``answers`` in turn (None: the answer is lost)."""

    def __init__(self, answers):
        self.answers = list(answers)
        self.requests = []

    def service_is_ready(self):
        return True

    def call_async(self, request):
        self.requests.append(request)
        future = Future()
        answer = self.answers.pop(0)
        if answer is not None:
            future.set_result(answer)
        return future

    def remove_pending_request(self, future):
        pass


class Services:
    """The node and executor a Switcher uses, with ``services`` for clients."""

    def __init__(self, services):
        self.services = services

    def create_client(self, kind, name):
        return self.services[name]

    def create_subscription(self, *args):
        pass

    def spin_once(self, timeout_sec):
        pass


def state(label):
    return GetState.Response(current_state=State(label=label))


def switcher(monkeypatch, get_state, change_state):
    monkeypatch.setattr(switch, 'ASK_AGAIN_S', 0.01)
    monkeypatch.setattr(switch, 'TRANSITION_ANSWER_S', 0.01)
    services = Services({'/c/get_state': get_state, '/c/change_state': change_state})
    return Switcher(services, services, timeout_s=1.0)


def test_a_lost_state_answer_is_asked_again(monkeypatch):
    get_state = DroppingService([None, None, state('inactive')])
    assert switcher(monkeypatch, get_state, DroppingService([])).state('/c') == 'inactive'
    assert len(get_state.requests) == 3


def test_a_lost_transition_answer_is_read_from_the_state_reached(monkeypatch):
    change_state = DroppingService([None])
    get_state = DroppingService([None, state('active')])
    switcher(monkeypatch, get_state, change_state).transition(
        '/c', Transition.TRANSITION_ACTIVATE, 'active')
    assert len(change_state.requests) == 1   # not sent twice


def test_a_lost_transition_answer_and_the_state_not_reached_is_a_refusal(monkeypatch):
    change_state = DroppingService([None])
    get_state = DroppingService([state('inactive')])
    with pytest.raises(RuntimeError, match='refused'):
        switcher(monkeypatch, get_state, change_state).transition(
            '/c', Transition.TRANSITION_ACTIVATE, 'active')
    assert len(change_state.requests) == 1


def test_a_refused_transition_is_reported(monkeypatch):
    change_state = DroppingService([ChangeState.Response(success=False)])
    with pytest.raises(RuntimeError, match='refused'):
        switcher(monkeypatch, DroppingService([]), change_state).transition(
            '/c', Transition.TRANSITION_ACTIVATE, 'active')


def test_no_answer_at_all_ends_at_the_timeout(monkeypatch):
    get_state = DroppingService([None] * 1000)
    with pytest.raises(RuntimeError, match='no answer within 1 s'):
        switcher(monkeypatch, get_state, DroppingService([])).state('/c')

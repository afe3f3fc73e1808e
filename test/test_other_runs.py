"""What the ROS graph says of another run on the domain (sus.nodes.graph.other_runs), from
the publishers' names alone."""

from types import SimpleNamespace

from sus.nodes.graph import (
    BEFORE_A_ROAD,
    BEFORE_A_RUN,
    IN_A_RUN,
    UNNAMED,
    WATCHED_TOPICS,
    other_runs,
    writers,
)
from sus.topics import CLOCK_TOPIC, COMMAND_TOPIC, ROAD_TOPIC, SUSPENSION_TOPIC


def graph(plants=('/plant',), roads=('/road',), controllers=('/controller',), clocks=None):
    return {SUSPENSION_TOPIC: list(plants), ROAD_TOPIC: list(roads),
            CLOCK_TOPIC: list(plants if clocks is None else clocks),
            COMMAND_TOPIC: list(controllers)}


def test_one_run_with_several_controllers_is_alone():
    assert other_runs(graph(controllers=('/passive', '/continuous_skyhook')), IN_A_RUN) == ''
    assert other_runs(graph(roads=()), IN_A_RUN) == ''   # a road not started yet


def test_a_second_plant_or_road_is_another_run():
    # A second plant ticks /clock too.
    assert other_runs(graph(plants=('/plant', '/plant')), IN_A_RUN) == \
        'suspension/state is published by /plant, /plant; /clock is published by /plant, /plant'
    assert other_runs(graph(roads=('/road', '/vehicle2/road')), IN_A_RUN) == \
        'road/heights is published by /road, /vehicle2/road'


def test_a_second_clock_writer_is_another_run():
    # The road answers every tick: a stray /clock publisher drives it as the plant does.
    assert CLOCK_TOPIC in WATCHED_TOPICS
    assert other_runs(graph(clocks=('/plant', '/stray')), IN_A_RUN) == \
        '/clock is published by /plant, /stray'
    assert other_runs(graph(plants=(), roads=(), controllers=(), clocks=('/stray',)),
                      BEFORE_A_ROAD) == '/clock is published by /stray'


def test_before_a_run_a_players_own_clock_is_no_run():
    # sus play --clock makes its /clock writer before it looks (BEFORE_A_RUN).
    found = graph(plants=(), roads=(), controllers=(), clocks=('/player',))
    assert other_runs(found, BEFORE_A_RUN) == ''


def test_two_controllers_of_one_name_are_another_run():
    found = graph(controllers=('/controller', '/passive', '/controller'))
    assert other_runs(found, IN_A_RUN) == \
        'damper/command is published by 2 nodes named /controller'


def test_every_finding_is_named_in_one_line():
    found = graph(plants=('/plant', '/plant'), controllers=('/controller', '/controller'))
    assert other_runs(found, IN_A_RUN) == (
        'suspension/state is published by /plant, /plant; '
        '/clock is published by /plant, /plant; '
        'damper/command is published by 2 nodes named /controller')


def test_before_a_run_any_publisher_is_another_run():
    assert other_runs(graph(plants=(), roads=(), controllers=()), BEFORE_A_RUN) == ''
    assert other_runs(graph(plants=(), roads=()), BEFORE_A_RUN) == \
        'damper/command is published by /controller'
    assert other_runs(graph(roads=(), controllers=()), BEFORE_A_RUN) == \
        'suspension/state is published by /plant'


def test_writers_not_yet_named_are_counted_but_never_share_a_name():
    # Until a participant's node names are discovered the rmw names its writers
    # '_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_': two controllers starting together.
    unknown = SimpleNamespace(node_namespace='_NODE_NAMESPACE_UNKNOWN_',
                              node_name='_NODE_NAME_UNKNOWN_')
    named = SimpleNamespace(node_namespace='/', node_name='plant')
    node = SimpleNamespace(resolve_topic_name=lambda topic: '/' + topic,
                           get_publishers_info_by_topic=lambda topic: [named, unknown])
    found = writers(node, [SUSPENSION_TOPIC])
    assert found == {SUSPENSION_TOPIC: ['/plant', UNNAMED]}
    assert other_runs(found, IN_A_RUN) == \
        f'suspension/state is published by /plant, {UNNAMED}'
    assert other_runs(graph(controllers=(UNNAMED, UNNAMED)), IN_A_RUN) == ''

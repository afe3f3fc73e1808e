"""Another run on this ROS domain, as the graph shows it (docs/topics.md, "One run per
domain"): a second plant, road or /clock writer, or two controllers under one name. Runs
that share a domain take each other's states, road samples, ticks and commands.

``writers`` asks the graph; ``other_runs`` is the plain judgement of what it answered;
``refuse_another_run`` is what a node started by hand does with it before it starts.
"""

import time
from collections import Counter

from sus.nodes.interface import UNKNOWN_NODE_NAME
from sus.topics import CLOCK_TOPIC, COMMAND_TOPIC, NS_PER_S, ROAD_TOPIC, SUSPENSION_TOPIC

#: Where a run has one writer: its plant's states and /clock (a second /clock writer ticks
#: the road, which answers each tick), its road's samples.
SINGLE_WRITER_TOPICS = (SUSPENSION_TOPIC, ROAD_TOPIC, CLOCK_TOPIC)
#: Each controller of a run has its own name (the plant follows a name).
NAMED_WRITER_TOPICS = (COMMAND_TOPIC,)
WATCHED_TOPICS = SINGLE_WRITER_TOPICS + NAMED_WRITER_TOPICS
#: The writers a running plant sees of its own run.
IN_A_RUN = {SUSPENSION_TOPIC: 1, ROAD_TOPIC: 1, CLOCK_TOPIC: 1}
#: Before a run, no plant, road or controller. /clock is not counted: sus play's player
#: makes its own /clock writer (--clock) before it looks.
BEFORE_A_RUN = {SUSPENSION_TOPIC: 0, ROAD_TOPIC: 0, COMMAND_TOPIC: 0}
#: What a tool about to start a run's road allows (sus up): no plant, road or /clock writer
#: (the road answers each tick). A controller waiting on the domain may stay (one started
#: by hand to be swapped in): the plant applies its owner's commands only.
BEFORE_A_ROAD = {SUSPENSION_TOPIC: 0, ROAD_TOPIC: 0, CLOCK_TOPIC: 0}
#: What a node of each kind may see of its own run before it makes its writers: the plant
#: a road, the road a plant, a controller both. The plant's /clock too: a plant whose states
#: are remapped away from another's still ticks its road.
BESIDE = {
    'plant': {SUSPENSION_TOPIC: 0, ROAD_TOPIC: 1, CLOCK_TOPIC: 0},
    'road': {SUSPENSION_TOPIC: 1, ROAD_TOPIC: 0, CLOCK_TOPIC: 1},
    'controller': {SUSPENSION_TOPIC: 1, ROAD_TOPIC: 1, CLOCK_TOPIC: 1},
}
#: How a writer is named whose node's name has not been discovered yet (the rmw answers
#: with placeholders until it has).
UNNAMED = 'a node not yet named'
#: A node started beside running ones has seen them within this long: config/fastdds.xml
#: has every participant announce itself every 0.5 s (a waiting plant was seen within
#: 0.01-0.91 s).
DISCOVERY_NS = 1_000_000_000


class AnotherRun(Exception):
    """The graph shows another run on a node's ROS domain."""


def writers(node, topics=WATCHED_TOPICS):
    """{topic: [fully qualified name of each node publishing it]} as ``node`` sees the
    graph; each topic resolved in ``node``'s namespace."""
    found = {}
    for topic in topics:
        infos = node.get_publishers_info_by_topic(node.resolve_topic_name(topic))
        found[topic] = [UNNAMED if info.node_name == UNKNOWN_NODE_NAME
                        else f'{info.node_namespace.rstrip("/")}/{info.node_name}'
                        for info in infos]
    return found


def other_runs(found, allowed):
    """What in ``found`` ({topic: [node names]}) says another run shares the domain, in one
    line ('' if nothing): more writers of a topic than ``allowed`` ({topic: count}), or two
    writers under one name (writers not yet named may be any)."""
    problems = []
    for topic, names in found.items():
        limit = allowed.get(topic)
        if limit is not None and len(names) > limit:
            problems.append(f'{topic} is published by {", ".join(sorted(names))}')
            continue
        problems += [f'{topic} is published by {count} nodes named {name}'
                     for name, count in sorted(Counter(names).items())
                     if count > 1 and name != UNNAMED]
    return '; '.join(problems)


def refuse_another_run(node, kind, created_ns):
    """Raise AnotherRun, naming the domain and what the graph shows, if another run is on
    ``node``'s ROS domain: more than a ``kind`` of node (BESIDE) sees of its own run, or
    another node of its name. Looked at once DISCOVERY_NS have passed since ``created_ns``
    (monotonic), before the node makes its writers: a node started by hand (no run id)
    does this before it starts, so that it neither joins a run it was not started for nor
    shows the run already there a second plant. The nodes of ``sus up`` and ``sus bench``
    skip it: their tool looked before it started them, and claims the domain.
    """
    time.sleep(max(created_ns + DISCOVERY_NS - time.monotonic_ns(), 0) / NS_PER_S)
    problems = [other_runs(writers(node), BESIDE[kind])]
    name = node.get_fully_qualified_name()
    namesakes = sum(f'{namespace.rstrip("/")}/{other}' == name
                    for other, namespace in node.get_node_names_and_namespaces())
    if namesakes > 1:
        problems.append(f'another node is named {name}')
    found = '; '.join(problem for problem in problems if problem)
    if found:
        raise AnotherRun(f'another run is on ROS domain {node.context.get_domain_id()} '
                         f'({found}): give this node a ROS_DOMAIN_ID of its own, or a '
                         f'namespace (--ros-args -r __ns:=/<name>)')

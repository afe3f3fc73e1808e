"""Another run on this ROS domain, as the graph shows it (docs/topics.md, "One run per
domain"): a second plant or road, or two controllers under one name. Runs that share a
domain take each other's states, road samples and commands.

``writers`` asks the graph; ``other_runs`` is the plain judgement of what it answered.
"""

from collections import Counter

from sus.topics import COMMAND_TOPIC, ROAD_TOPIC, SUSPENSION_TOPIC

#: Where a run has one writer: its plant's states, its road's samples.
SINGLE_WRITER_TOPICS = (SUSPENSION_TOPIC, ROAD_TOPIC)
#: Each controller of a run has its own name (the plant follows a name).
NAMED_WRITER_TOPICS = (COMMAND_TOPIC,)
WATCHED_TOPICS = SINGLE_WRITER_TOPICS + NAMED_WRITER_TOPICS
#: The writers a running plant sees of its own run; before a run, none.
IN_A_RUN = {SUSPENSION_TOPIC: 1, ROAD_TOPIC: 1}
BEFORE_A_RUN = {topic: 0 for topic in WATCHED_TOPICS}
#: How a writer is named whose node's name has not been discovered yet (the rmw answers
#: with placeholders until it has).
UNNAMED = 'a node not yet named'
_UNKNOWN_NAME = '_NODE_NAME_UNKNOWN_'


def writers(node, topics=WATCHED_TOPICS):
    """{topic: [fully qualified name of each node publishing it]} as ``node`` sees the
    graph; each topic resolved in ``node``'s namespace."""
    found = {}
    for topic in topics:
        infos = node.get_publishers_info_by_topic(node.resolve_topic_name(topic))
        found[topic] = [UNNAMED if info.node_name == _UNKNOWN_NAME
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

"""Writing an offline run (sus.simulation.Run) as the bag the ROS nodes would have recorded.

Same topics and messages as the plant and controller publish (sus.bag.topics), stamped and
logged at the plant time of each sample, so that ``sus analyze`` reads both alike.
"""

import numpy as np

from sus.bag.topics import (
    APPLIED,
    APPLIED_FIELDS,
    COMMAND,
    COMMAND_FIELDS,
    PLANT_TOPICS,
)
from sus.bag.writer import BagWriter
from sus.topics import JOINT_STATE
from sus_plant import CORNERS


def write_run_bag(run, path, metadata=None, law=None, start_ns=0):
    """Write ``run`` to a new bag folder ``path``; returns the BagWriter's information.

    Parameters
    ----------
    run : sus.simulation.Run
    path : path
        Bag folder to create.
    metadata : dict, optional
        Run description (see sus.bag.describe); its ``law`` names the law if ``law`` is None.
    law : str, optional
        Control law of the run, written as the command's frame_id.
    start_ns : int
        Stamp of time 0 [ns].
    """
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    metadata = dict(metadata or {})
    law = law or metadata.get('law', '')
    joint_state = store.types[JOINT_STATE]
    header = store.types['std_msgs/msg/Header']
    time = store.types['builtin_interfaces/msg/Time']
    series = {**run.outputs, 'current_A': run.current_A, 'force_N': run.force_N}
    topics = {**PLANT_TOPICS, APPLIED: APPLIED_FIELDS, COMMAND: COMMAND_FIELDS}
    empty = np.empty(0)
    names = list(CORNERS)
    with BagWriter(path, metadata, flush_period_s=None) as writer:
        handles = {topic: writer.add_topic(topic, JOINT_STATE) for topic in topics}
        for k, t in enumerate(run.time_s):
            stamp = start_ns + int(round(t * 1e9))
            sec, nanosec = divmod(stamp, 1_000_000_000)
            for topic, fields in topics.items():
                frame = law if topic in (APPLIED, COMMAND) else ''
                values = [empty if f is None else np.asarray(series[f][k], dtype=float)
                          for f in fields]
                message = joint_state(header(time(sec, nanosec), frame), names, *values)
                writer.write(handles[topic], stamp, store.serialize_cdr(message, JOINT_STATE))
        return writer.information()

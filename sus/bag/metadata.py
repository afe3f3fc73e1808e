"""metadata.yaml of a rosbag2 bag (version 9, as ROS 2 Jazzy writes it), and the custom data.

The run description (vehicle, road, controllers, mode, version) travels twice: as
``custom_data`` strings in metadata.yaml (rosbag2 allows only string values, so each is a
YAML document) and as an MCAP metadata record named ``sus`` in every file of the bag.
"""

import contextlib
from collections import Counter
from pathlib import Path, PurePosixPath

import yaml

from sus.bag.errors import BagError
from sus.text_file import NotAText, read_text

VERSION = 9
ROS_DISTRO = 'jazzy'
FILE_NAME = 'metadata.yaml'
CUSTOM_RECORD = 'sus'
#: The MCAP metadata record rosbag2 ends each file with: the bag's metadata.yaml so far.
ROSBAG2_RECORD = 'rosbag2'


def encode_custom(custom):
    """{key: any YAML-able value} -> {key: str}, as custom_data and MCAP metadata need."""
    return {str(key): value if isinstance(value, str) else _flow_yaml(value)
            for key, value in custom.items()}


def _flow_yaml(value):
    """``value`` as one line of YAML, without the end-of-document marker YAML puts after a
    lone scalar ('5.0', not '5.0\\n...', which a user would see in Foxglove)."""
    text = yaml.safe_dump(value, default_flow_style=True, sort_keys=False).strip()
    return text.removesuffix('\n...')


def decode_custom(strings, source='the run description'):
    """Inverse of encode_custom: strings that hold YAML become values again.

    A string written as a YAML collection (encode_custom's of any value but a string) that
    does not parse, cut short, is BagError naming ``source`` and the key, as is custom data
    that is no mapping of strings.
    """
    if not strings:
        return {}
    if not isinstance(strings, dict):
        raise BagError(f'{source}: custom_data is not a mapping of strings')
    decoded = {}
    for key, text in strings.items():
        try:
            decoded[key] = yaml.safe_load(text)
        except yaml.YAMLError:
            if text.lstrip().startswith(('{', '[')):
                raise BagError(f'{source}: custom_data {key}: not valid YAML (cut short?)') \
                    from None
            decoded[key] = text
        except AttributeError:   # not a string
            raise BagError(f'{source}: custom_data {key}: not a string but {text!r}') from None
    return decoded


def topic_entry(topic, message_count):
    """One item of ``topics_with_message_count``; ``topic`` is a sus.bag.writer.Topic."""
    return {
        'topic_metadata': {
            'name': topic.name,
            'type': topic.type,
            'serialization_format': 'cdr',
            'offered_qos_profiles': list(topic.qos),
            'type_description_hash': topic.type_hash,
        },
        'message_count': message_count,
    }


def file_entry(path, start_ns, duration_ns, message_count):
    return {'path': path, 'starting_time': {'nanoseconds_since_epoch': start_ns},
            'duration': {'nanoseconds': duration_ns}, 'message_count': message_count}


def bag_information(files, topics, custom):
    """The ``rosbag2_bagfile_information`` mapping.

    Parameters
    ----------
    files : list of dict
        file_entry() of each storage file, in order.
    topics : list of (Topic, int)
        Each topic with its message count over the whole bag.
    custom : dict of str to str
        custom_data (already encoded).
    """
    start = min((f['starting_time']['nanoseconds_since_epoch'] for f in files
                 if f['message_count']), default=0)
    end = max((f['starting_time']['nanoseconds_since_epoch'] + f['duration']['nanoseconds']
               for f in files if f['message_count']), default=start)
    return {
        'version': VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f['message_count'] for f in files),
        'topics_with_message_count': [topic_entry(t, n) for t, n in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f['path'] for f in files],
        'files': files,
        'custom_data': custom or None,
        'ros_distro': ROS_DISTRO,
    }


class _Dumper(yaml.SafeDumper):
    """Indents sequences inside mappings, as yaml-cpp (rosbag2) does."""

    def increase_indent(self, flow=False, indentless=False):
        return super().increase_indent(flow, False)


def dump(information):
    """YAML text of a bag_information() mapping (also the MCAP ``rosbag2`` record's value)."""
    return yaml.dump(information, Dumper=_Dumper, default_flow_style=False, sort_keys=False)


def write(folder, information):
    """Write ``folder/metadata.yaml`` atomically (a crash leaves the old one or none);
    BagError, with no temporary file left, if it cannot be written whole."""
    path = Path(folder) / FILE_NAME
    tmp = path.with_suffix('.yaml.tmp')
    try:
        tmp.write_text(dump({'rosbag2_bagfile_information': information}))
        tmp.replace(path)
    except OSError as error:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        state = 'the one there is left as it was' if path.exists() else 'there is none'
        raise BagError(f'{path}: cannot write: {error.strerror}; {state}') from None


def read(folder):
    """The ``rosbag2_bagfile_information`` of ``folder/metadata.yaml``."""
    path = Path(folder) / FILE_NAME
    try:
        document = yaml.safe_load(read_text(path))
    except NotAText as error:
        raise BagError(f'{path}: {error}') from None
    except OSError as error:
        raise BagError(f'{path}: cannot read: {error.strerror}') from error
    except UnicodeDecodeError:
        raise BagError(f'{path}: not text (not UTF-8)') from None
    except yaml.YAMLError as error:
        raise BagError(f'{path}: not valid YAML: {error}') from error
    if not isinstance(document, dict) or not isinstance(
            document.get('rosbag2_bagfile_information'), dict):
        raise BagError(f'{path}: no rosbag2_bagfile_information mapping')
    return document['rosbag2_bagfile_information']


def count_differences(information, counted, lost_only=False):
    """Each message count of ``information`` (the bag's, each topic's, each file's) that
    differs from what the files hold, as '<what> <listed> against <held>'; ``lost_only``:
    each it gives above what they hold.

    ``counted`` is {file name: {topic: messages}} of every file the bag lists, read whole.
    A topic or file metadata.yaml does not list counts as listed with none; files are
    compared only where metadata.yaml has a ``files`` list (rosbag2 writes one since its
    version 5).
    """
    topics = Counter()
    for held in counted.values():
        topics.update(held)
    pairs = [('message_count', information.get('message_count'), sum(topics.values()))]
    listed = _counts(information.get('topics_with_message_count'),
                     lambda entry: entry['topic_metadata']['name'])
    pairs += [(f'topic {name}', listed.get(name, 'none'), topics.get(name, 0))
              for name in {**listed, **topics}]
    if information.get('files') is not None:
        listed = _counts(information.get('files'), lambda entry: entry['path'])
        pairs += [(f'file {name}', listed.get(name, 'none'),
                   sum(counted[name].values()) if name in counted else 0)
                  for name in {**listed, **counted}]
    return [f'{what} {listed} against {held}' for what, listed, held in pairs
            if listed != held and (not lost_only or isinstance(listed, int) and listed > held)]


def _counts(entries, name_of):
    """{name_of(entry): its message_count} of the mappings in ``entries``; an entry out of
    shape is left out (its messages then count as listed with none)."""
    counts = {}
    for entry in entries if isinstance(entries, list) else []:
        with contextlib.suppress(AttributeError, KeyError, TypeError):
            counts[name_of(entry)] = entry['message_count']
    return counts


def file_names(information, folder):
    """The ``relative_file_paths`` of ``information``: file names in ``folder``, nothing
    else (a path outside it would read another bag under this bag's description)."""
    names = information.get('relative_file_paths')
    if not isinstance(names, list) or len(set(map(str, names))) < len(names) or not all(
            isinstance(name, str) and PurePosixPath(name).name == name
            and name not in ('', '.', '..') for name in names):
        raise BagError(f'{Path(folder) / FILE_NAME}: relative_file_paths must be a list of '
                       f'distinct file names in the bag folder, not {names!r}')
    return names

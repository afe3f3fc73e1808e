"""Argument types shared by the verbs; they raise ArgumentTypeError with the valid range."""

import argparse
import math
import os
import sys
from contextlib import contextmanager


def positive_float(text):
    return _finite(text, '>')


def non_negative_float(text):
    """A finite number >= 0 (a time [s]): NaN and infinity are no time to wait or skip."""
    return _finite(text, '>=')


def _finite(text, bound):
    """The finite number ``text`` names, ``bound`` ('>' or '>=') 0.0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(value) and (value > 0.0 if bound == '>' else value >= 0.0)):
        raise argparse.ArgumentTypeError(f'{text!r} is not in the valid range (finite, '
                                         f'{bound} 0.0)')
    return value


def realtime_priority(text):
    """A SCHED_FIFO priority, 0 (none) to 99, its range said in one short line."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if not 0 <= value <= 99:
        raise argparse.ArgumentTypeError(f'{text!r} is not in the valid range (0 to 99)')
    return value


def domain_id(text):
    """A ROS domain id (sus.domain.parse_domain_id), as an argparse type."""
    from sus.domain import parse_domain_id

    try:
        return parse_domain_id(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def environment_domain_id():
    """ROS_DOMAIN_ID of the environment (sus.domain.environment_domain_id), its error an
    argparse one."""
    from sus import domain

    try:
        return domain.environment_domain_id()
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


@contextmanager
def run_domains(flag, count, program, naming='--domain-id or ROS_DOMAIN_ID'):
    """Claim the ROS domains of a run of ``program`` (sus.domain) while the block runs: the
    ``count`` domains from --domain-id (``flag``), else from ROS_DOMAIN_ID, else the first
    free ones on this host, said on stderr with ``naming`` (what names one). Yields the
    first."""
    from sus.domain import claimed

    named = flag if flag is not None else (
        environment_domain_id() if os.environ.get('ROS_DOMAIN_ID') else None)
    with claimed(named, count, program) as first:
        if named is None:
            domains = f'domain {first}' if count == 1 else \
                f'domains {first}-{first + count - 1}'
            print(f'{program}: on ROS {domains}, the first free on this host ({naming} '
                  f'names one)', file=sys.stderr)
        yield first


def key_value(text):
    """``name=value`` with value parsed as YAML, as ROS 2 parses ``-p name:=value`` (so 0.1
    and 1e-1 are floats, C a string); spaces around the name are dropped, a name holding
    one or an empty value is refused."""
    import yaml

    from sus import params_yaml

    name, sep, value = text.partition('=')
    name = name.strip()   # 'height_m = 0.2' names height_m
    if not sep or not name:
        raise argparse.ArgumentTypeError(f'{text!r} is not of the form name=value')
    if any(character.isspace() for character in name):
        raise argparse.ArgumentTypeError(f'{text!r}: {name!r} is not a name (it holds a space)')
    if not value.strip():   # YAML would read it as null, which no parameter takes
        raise argparse.ArgumentTypeError(f'{text!r} has no value')
    try:
        return name, params_yaml.load(value)
    except yaml.YAMLError:
        raise argparse.ArgumentTypeError(f'{text!r}: {value!r} is not a YAML value') from None


def check_params_files(paths, family, option):
    """Refuse in the params files ``paths``, given with ``option`` (--vehicle) for the
    sections of config/<family>.yaml (vehicle), what an offline run would not read: a
    section of another family's (a law's gains in a vehicle file), and in a node's section,
    what that node would refuse or never read (sus.config.check_node_sections)."""
    if not paths:
        return
    from sus.config import check_family, check_node_sections
    from sus.node_parameters import NODES
    from sus.nodes.parameters import ROS_PARAMETERS

    check_family(paths, family, option)
    check_node_sections(paths, NODES, ROS_PARAMETERS)


def run_duration(text):
    """A node set's run length [s]: 0 (until stopped) up to what the plant's duration_s
    allows (sus.node_parameters)."""
    from sus.node_parameters import PlantParameters
    from sus_plant.schema import schema

    low, high = schema(PlantParameters)['duration_s'].range
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f'{text!r} is not in the valid range ({low:g} to '
                                         f'{high:g} s; 0 runs until stopped)')
    return value

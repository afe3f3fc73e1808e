"""Two test files run at once (setup.cfg: -n 2 --dist loadfile), so each ROS domain a test
names is its file's alone: two files on one domain took each other's nodes for another run
(test_nodes_up and test_study_nodes shared 212 and 213)."""

import re
from collections import defaultdict
from pathlib import Path

# Where a test names a domain: a DOMAIN... constant, a domain_id= argument, --domain-id, or
# the first number given to the helpers that take one.
NAMED = re.compile(r"(?:\bDOMAIN\w*\s*=\s*|\bdomain_id\s*=\s*|'--domain-id',\s*'|"
                   r"\b(?:ros_environment|run|bench|recorder|Recorder|node_processes|node_pid|"
                   r"sus_up)\(|\bstart_node\('\w+',\s*)(\d+)\b")


def domains_named(text):
    return {int(number) for number in NAMED.findall(text)}


def test_the_pattern_finds_each_way_a_test_names_a_domain():
    named = domains_named("DOMAIN_ID = 5\nrun(6, '--x')\nstart_node('plant', 7, '-p')\n"
                          "bench(8, tmp)\n['--domain-id', '9']\nf(domain_id=10)")
    assert named == set(range(5, 11))


def test_no_two_test_files_name_one_domain():
    files = defaultdict(set)
    for path in sorted(Path(__file__).parent.glob('test_*.py')):
        if path == Path(__file__):
            continue
        for domain in domains_named(path.read_text()):
            files[domain].add(path.name)
    # ros_environment(0) comes with a --domain-id, or no ROS_DOMAIN_ID at all.
    shared = {domain: sorted(names) for domain, names in files.items()
              if len(names) > 1 and domain != 0}
    assert shared == {}

"""What a bag says of itself: the run description as plain YAML strings, read back whole;
its topics, those without a message too."""

from sus.bag.metadata import decode_custom, encode_custom

DESCRIPTION = {'duration_s': 5.0, 'seed': 3, 'mode': 'lockstep', 'flag': True, 'none': None,
               'laws': {'passive': {'damping_N_s_per_m': 4500.0}}, 'axles_m': [1.8, 0.6]}


def test_custom_data_holds_no_yaml_document_markers():
    encoded = encode_custom(DESCRIPTION)
    assert encoded['duration_s'] == '5.0' and encoded['seed'] == '3'
    assert encoded['mode'] == 'lockstep'
    assert encoded['laws'] == '{passive: {damping_N_s_per_m: 4500.0}}'
    assert not any('...' in text or '\n' in text for text in encoded.values())


def test_custom_data_reads_back_as_it_was():
    assert decode_custom(encode_custom(DESCRIPTION)) == DESCRIPTION


def test_bag_info_lists_a_topic_without_messages(tmp_path, capsys):
    from sus.bag.writer import BagWriter
    from sus.cli.main import main

    writer = BagWriter(tmp_path / 'bag', custom={})
    writer.add_topic('/silent', 'std_msgs/msg/Empty')
    talking = writer.add_topic('/talking', 'std_msgs/msg/Empty')
    for i in range(3):
        writer.write(talking, 10**18 + i * 10**6, bytes([0, 1, 0, 0]))
    writer.close()
    assert main(['bag', 'info', str(tmp_path / 'bag')]) == 0
    rows = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines()
            if line.startswith('/')}
    assert rows['/silent'][1:3] == ['std_msgs/msg/Empty', '0']
    assert rows['/talking'][1:3] == ['std_msgs/msg/Empty', '3']

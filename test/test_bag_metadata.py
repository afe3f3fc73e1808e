"""The run description a bag carries: custom data as plain YAML strings, read back whole."""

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

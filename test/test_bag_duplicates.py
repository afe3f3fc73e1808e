"""A bag folder holding one file's messages twice (a copy of a split file beside it, whole or
cut short), and one whose listed file is there but no regular file (a FIFO, a folder, a link
to /dev/zero): refused in one line, naming the files, by the reader (sus bag info, sus
analyze, sus play) and by sus bag repair, which leaves metadata.yaml as it was."""

import os
import shutil

import pytest
from test_bag_defects import _headers_bag

from sus.bag import metadata
from sus.bag.errors import BagError, CopiedFile
from sus.bag.reader import Bag
from sus.cli.main import main


@pytest.fixture(autouse=True)
def ros_domain(monkeypatch):
    """A domain of these tests' own, should a player get as far as starting."""
    monkeypatch.setenv('ROS_DOMAIN_ID', '188')
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.fixture(scope='module')
def split(tmp_path_factory):
    """A whole bag of 3000 headers split every 0.5 s (several files), and its file names."""
    path = _headers_bag(tmp_path_factory.mktemp('bags') / 'split', 3000, max_duration_s=0.5)
    names = metadata.read(path)['relative_file_paths']
    assert len(names) >= 3
    return path, names


def _copy(split, tmp_path, name='dupm'):
    path, names = split
    bag = tmp_path / name
    shutil.copytree(path, bag)
    return bag, names


def _one_line(capsys, *needles):
    err = capsys.readouterr().err
    assert err.count('\n') == 1, err
    for needle in needles:
        assert str(needle) in err, err
    return err


def _refused_everywhere(capsys, bag, earlier, later):
    before = (bag / metadata.FILE_NAME).read_bytes()
    with pytest.raises(CopiedFile, match='would be read twice'):
        Bag(bag)
    for verb in (['bag', 'info'], ['analyze'], ['play'], ['bag', 'repair']):
        assert main([*verb, str(bag)]) == 2, verb
        _one_line(capsys, earlier, later, 'read twice')
    assert (bag / metadata.FILE_NAME).read_bytes() == before


def test_a_copy_of_a_file_beside_it_is_refused_and_not_taken_in(split, tmp_path, capsys):
    bag, names = _copy(split, tmp_path)
    # The folder's files keep the names they were split under: split_<n>.mcap.
    copy = bag / f'split_{len(names)}.mcap'
    shutil.copy2(bag / names[0], copy)
    _refused_everywhere(capsys, bag, bag / names[0], copy)


def test_a_cut_copy_is_refused_too(split, tmp_path, capsys):
    bag, names = _copy(split, tmp_path)
    copy = bag / f'split_{len(names)}.mcap'
    data = (bag / names[1]).read_bytes()
    copy.write_bytes(data[:len(data) // 2])
    _refused_everywhere(capsys, bag, bag / names[1], copy)


def test_a_copy_metadata_yaml_lists_is_refused(split, tmp_path, capsys, monkeypatch):
    """As an older repair left it: the copy listed, every count doubled to match."""
    import sus.bag.repair

    bag, names = _copy(split, tmp_path)
    copy = bag / f'split_{len(names)}.mcap'
    shutil.copy2(bag / names[-1], copy)
    monkeypatch.setattr(sus.bag.repair, 'copies', lambda paths: [], raising=False)
    assert main(['bag', 'repair', str(bag)]) == 0
    assert metadata.read(bag)['relative_file_paths'] == [*names, copy.name]
    monkeypatch.undo()
    capsys.readouterr()
    _refused_everywhere(capsys, bag, bag / names[-1], copy)


def test_files_of_one_run_are_not_copies(split):
    path, names = split
    bag = Bag(path)
    assert [f.name for f in bag.files] == names
    assert sum(1 for _ in bag.messages()) == 3000


@pytest.mark.parametrize('kind, make', [
    ('FIFO', os.mkfifo),
    ('directory', os.mkdir),
    ('character device', lambda path: os.symlink('/dev/zero', path)),
])
def test_a_listed_file_that_is_no_regular_file_is_said_so(split, tmp_path, capsys, kind,
                                                         make):
    bag, names = _copy(split, tmp_path, 'fifo')
    listed = bag / names[1]
    listed.unlink()
    make(listed)
    with pytest.raises(BagError, match='not a regular file'):
        Bag(bag)
    for verb in (['bag', 'info'], ['analyze'], ['play'], ['bag', 'repair']):
        assert main([*verb, str(bag)]) == 2, verb
        err = _one_line(capsys, f'{listed}: not a regular file (a {kind})')
        assert 'missing' not in err


def test_a_listed_file_that_is_not_there_is_missing(split, tmp_path, capsys):
    bag, names = _copy(split, tmp_path)
    (bag / names[1]).unlink()
    assert main(['bag', 'info', str(bag)]) == 2
    _one_line(capsys, 'metadata.yaml lists missing files', bag / names[1])

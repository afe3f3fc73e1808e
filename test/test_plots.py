"""A plot is written whole or not at all: a full disk leaves an earlier one as it was."""

import errno

import pytest

from sus.plots import plt, save


def test_a_plot_that_cannot_be_written_leaves_the_earlier_one_whole(tmp_path, monkeypatch):
    path = tmp_path / 'run.png'
    path.write_bytes(b'the earlier plot')
    figure = plt.figure()

    def disk_full(target, **_):
        with open(target, 'wb') as file:
            file.write(b'cut sh')
        raise OSError(errno.ENOSPC, 'No space left on device')

    monkeypatch.setattr(figure, 'savefig', disk_full)
    with pytest.raises(OSError, match='No space left'):
        save(figure, path)
    assert path.read_bytes() == b'the earlier plot'
    assert [p.name for p in tmp_path.iterdir()] == ['run.png']   # nothing half-written left
    assert not plt.fignum_exists(figure.number)


def test_a_plot_replaces_the_earlier_one(tmp_path):
    path = tmp_path / 'run.png'
    path.write_bytes(b'the earlier plot')
    figure, axis = plt.subplots()
    axis.plot([0, 1], [1, 0])
    save(figure, path)
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert [p.name for p in tmp_path.iterdir()] == ['run.png']

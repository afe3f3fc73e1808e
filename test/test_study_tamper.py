"""A study's folder edited by hand between two sweeps (sus.study.run, docs/studies.md,
"Stopping and going on" and runs/): a chunk's rows edited to values a run could give are
run again, not taken into the table; a bag at a case's runs/case-NNNNN that is not that
case's time history (another case's copied there, another study's, one linking another's
files) is written again, and a symlink there is refused."""

import json
import os
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from sus.config import ConfigError
from sus.study.report import write_table
from sus.study.run import Parts, chunks, run_study
from sus.study.spec import load_study

STUDY = {'laws': ['passive'], 'roads': ['bump'], 'duration_s': 0.5,
         'axes': {'vehicle.sprung_mass_kg': [20000.0, 24000.0]}}
HISTORIES = {'laws': ['passive', 'continuous_skyhook'], 'roads': ['bump'], 'duration_s': 1.0,
             'histories': [0, 1]}


def study_of(tmp_path, document, name='study.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(document))
    return load_study(str(path))


def table_of(study, out):
    write_table(study, run_study(study, out), out)
    return (out / 'results.csv').read_text()


@pytest.fixture(scope='module')
def swept(tmp_path_factory):
    """(study, out, results.csv text) of STUDY run at once."""
    tmp_path = tmp_path_factory.mktemp('swept')
    study = study_of(tmp_path, STUDY)
    out = tmp_path / 'out'
    return study, out, table_of(study, out)


def _half(row):
    row['cg_acceleration_rms_m_per_s2'] = 0.5


def _a_digit(row):
    row['wk_rms_m_per_s2'] *= 1.0000001


@pytest.mark.parametrize('edit', [_half, _a_digit])
def test_a_metric_edited_to_a_value_a_run_could_give_is_run_again(swept, tmp_path, capsys,
                                                                  edit):
    study, kept, expected = swept
    out = tmp_path / 'out'
    shutil.copytree(kept, out)
    chunk = out / 'parts' / 'chunk-00000.json'
    content = json.loads(chunk.read_text())
    before = dict(content['rows'][0])
    edit(content['rows'][0])
    assert content['rows'][0] != before
    chunk.write_text(json.dumps(content))
    capsys.readouterr()
    assert table_of(study, out) == expected
    assert capsys.readouterr().err.splitlines() == [
        f"sus sweep: {out / 'parts'}: 1 kept chunk is not this study's rows, run again: "
        f"chunk-00000.json: its rows differ from those written (edited since?)"]
    # Run again, the chunk is the one written: taken, and nothing said.
    assert json.loads(chunk.read_text())['rows'][0] == before
    assert table_of(study, out) == expected and capsys.readouterr().err == ''


def test_a_chunk_keeps_the_hash_of_the_rows_it_holds(swept, tmp_path):
    from sus.study.run import rows_digest

    study, kept, _ = swept
    chunk = json.loads((kept / 'parts' / 'chunk-00000.json').read_text())
    assert chunk['computed_from']['rows'] == rows_digest(chunk['rows'])
    parts = Parts(tmp_path / 'out', study)
    cases = chunks(study.cases, 4)[0]
    try:
        parts.save(0, chunk['rows'])
        assert parts.chunk(0, cases) == (chunk['rows'], None)
        # Written again in another layout, the same rows: taken.
        parts.path(0).write_text(json.dumps(json.loads(parts.path(0).read_text()), indent=2))
        assert parts.chunk(0, cases) == (chunk['rows'], None)
        # One without the hash (its computed_from as a sus before it wrote one).
        older = json.loads(parts.path(0).read_text())
        del older['computed_from']['rows']
        parts.path(0).write_text(json.dumps(older))
        assert parts.chunk(0, cases) == (None, 'no hash of its rows (a chunk of an older '
                                               'sus?)')
    finally:
        parts.release()


@pytest.fixture(scope='module')
def histories(tmp_path_factory):
    """(study, out) of HISTORIES run at once, its two bags kept."""
    tmp_path = tmp_path_factory.mktemp('histories')
    study = study_of(tmp_path, HISTORIES, 'h.yaml')
    out = tmp_path / 'oh'
    table_of(study, out)
    return study, out


def _described(bag):
    from sus.bag.reader import Bag

    return Bag(bag).custom


def _resumed(histories, tmp_path):
    study, kept = histories
    out = tmp_path / 'oh'
    shutil.copytree(kept, out, symlinks=True)
    return study, out


def test_a_bag_of_another_case_is_written_again(histories, tmp_path, capsys):
    study, out = _resumed(histories, tmp_path)
    bag = out / 'runs' / 'case-00000'
    shutil.rmtree(bag)
    shutil.copytree(out / 'runs' / 'case-00001', bag)
    assert _described(bag)['case'] == 1
    capsys.readouterr()
    rows = run_study(study, out)
    assert capsys.readouterr().err.splitlines() == [
        f'sus sweep: {bag}: not the time history of case 0 (its run description says '
        f'case 1), written again']
    assert rows[0]['law'] == 'passive' and rows[0]['bag'] == str(bag.resolve())
    described = _described(rows[0]['bag'])
    assert described['case'] == 0 and list(described['controllers']) == ['passive']
    run_study(study, out)   # its own now: kept, nothing said
    assert capsys.readouterr().err == ''


def test_a_bag_of_another_study_is_written_again(histories, tmp_path, capsys):
    study, out = _resumed(histories, tmp_path)
    other = study_of(tmp_path, {**HISTORIES, 'duration_s': 0.5}, 'other.yaml')
    run_study(other, tmp_path / 'other')
    bag = out / 'runs' / 'case-00001'
    shutil.rmtree(bag)
    shutil.copytree(tmp_path / 'other' / 'runs' / 'case-00001', bag)
    capsys.readouterr()
    rows = run_study(study, out)
    assert capsys.readouterr().err.splitlines() == [
        f'sus sweep: {bag}: not the time history of case 1 (its run description is of '
        f'another study), written again']
    assert _described(rows[1]['bag'])['duration_s'] == study.duration_s


def test_a_bag_linking_another_bags_file_is_written_again(histories, tmp_path, capsys):
    study, out = _resumed(histories, tmp_path)
    bag = out / 'runs' / 'case-00000'
    mcap = next(bag.glob('*.mcap'))
    elsewhere = tmp_path / 'elsewhere.mcap'
    os.link(mcap, elsewhere)   # as cp -al leaves it: one file, two bags
    held = elsewhere.read_bytes()
    capsys.readouterr()
    run_study(study, out)
    assert capsys.readouterr().err.splitlines() == [
        f'sus sweep: {bag}: not the time history of case 0 ({mcap.name}: a link, not a '
        f'file of its own), written again']
    assert elsewhere.read_bytes() == held and elsewhere.stat().st_nlink == 1
    assert mcap.stat().st_nlink == 1


@pytest.mark.parametrize('number, target', [(0, 'case-00001'), (0, 'nothing'),
                                            (1, '../../elsewhere')])
def test_a_symlink_at_a_bag_is_refused_and_left_alone(histories, tmp_path, number, target):
    study, out = _resumed(histories, tmp_path)
    (tmp_path / 'elsewhere').mkdir()
    shutil.copytree(out / 'runs' / 'case-00001', tmp_path / 'elsewhere' / 'case-00001')
    link = out / 'runs' / f'case-{number:05d}'
    shutil.rmtree(link)
    link.symlink_to(target)
    with pytest.raises(ConfigError, match=rf'case-{number:05d}: a symlink in the way of the '
                                          rf'time history of case {number}'):
        run_study(study, out)
    assert link.is_symlink() and os.readlink(link) == target
    assert (tmp_path / 'elsewhere' / 'case-00001').is_dir()


def test_a_symlink_at_a_case_asked_for_no_history_is_refused(histories, tmp_path):
    # Not asked for, a bag there is still named in the table: a link's target would be.
    study, out = _resumed(histories, tmp_path)
    shutil.rmtree(out / 'runs' / 'case-00001')
    (out / 'runs' / 'case-00001').symlink_to('case-00000')
    with pytest.raises(ConfigError, match='case-00001: a symlink in the way'):
        run_study(replace(study, histories=(0,)), out)


def test_a_symlink_at_the_partial_folder_is_refused(histories, tmp_path):
    study, out = _resumed(histories, tmp_path)
    (tmp_path / 'elsewhere' / 'case-00000').mkdir(parents=True)
    (out / 'runs' / '.partial').symlink_to(tmp_path / 'elsewhere')
    shutil.rmtree(out / 'runs' / 'case-00000')   # written again: through .partial
    with pytest.raises(ConfigError, match=r'\.partial: a symlink in the way'):
        run_study(study, out)
    assert (tmp_path / 'elsewhere' / 'case-00000').is_dir()
    assert Path(out / 'runs' / '.partial').is_symlink()

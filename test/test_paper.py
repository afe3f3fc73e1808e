import json
import shutil
import subprocess

import pytest

from sus.cli.main import main
from sus.paper import PAPER_RMS_M_PER_S2


@pytest.fixture(scope='module')
def computed(tmp_path_factory):
    out = tmp_path_factory.mktemp('paper')
    capture = out / 'stdout.json'
    import contextlib
    with open(capture, 'w') as stream, contextlib.redirect_stdout(stream):
        assert main(['paper', '--json']) == 0
    return json.loads(capture.read_text())


def test_json_layout(computed):
    assert set(computed) == {'pitch', 'roll', 'step'}
    for by_law in computed.values():
        assert set(by_law) == {'passive', 'onoff_skyhook', 'continuous_skyhook'}


def test_semi_active_ordering_as_in_the_paper(computed):
    for scenario, by_law in computed.items():
        assert by_law['passive'] > by_law['onoff_skyhook'] > by_law['continuous_skyhook'], scenario


def test_passive_reproduces_the_paper(computed):
    # Roll-mode passive is the calibration target of the tyre stiffness (docs/model.md).
    assert computed['roll']['passive'] == pytest.approx(PAPER_RMS_M_PER_S2['roll']['passive'],
                                                        rel=0.005)
    # The other two passive values are predictions.
    assert computed['pitch']['passive'] == pytest.approx(3.06, rel=0.02)
    assert computed['step']['passive'] == pytest.approx(0.58, rel=0.10)


def test_paper_writes_plots(tmp_path, capsys):
    # A short check of the PNG output through the CLI (the full job runs in the fixture).
    from sus import plots
    from sus.config import load_law, load_model, load_road
    from sus.simulation import simulate
    model, options = load_model()
    run = simulate(model, load_law('passive', model.damper),
                   load_road('step', model.vehicle.axle_positions_m), 0.2, **options)
    path = tmp_path / 'step.png'
    plots.time_histories({'passive': run}, 'step', path)
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_recorded_paper_bags_analyse_to_the_same_table(tmp_path, capsys):
    from sus import paper
    from sus.cli.paper import record
    runs = paper.run_paper()
    record(runs, tmp_path)
    capsys.readouterr()
    assert main(['analyze', str(tmp_path), '--json']) == 0
    analysed = json.loads(capsys.readouterr().out)
    computed = paper.comparison(runs)
    for scenario, by_law in computed.items():
        for law, value in by_law.items():
            metrics = analysed[str(tmp_path / f'{scenario}_{law}')][law]
            assert metrics['cg_acceleration_rms_m_per_s2'] == pytest.approx(value, rel=1e-9)


def test_the_report_is_also_a_page_with_its_plots(tmp_path, capsys):
    from test_bag_offline import assert_a_page_with_its_images

    assert main(['paper', '--out', str(tmp_path)]) == 0
    assert f'wrote {tmp_path / "report.md"} and {tmp_path / "report.html"}' in \
        capsys.readouterr().out
    assert_a_page_with_its_images(tmp_path / 'report.html', 0)   # the table is preformatted


@pytest.mark.skipif(shutil.which('chromium') is None, reason="Debian's chromium is not installed")
def test_the_page_renders_in_a_headless_browser_without_console_errors(tmp_path):
    assert main(['paper', '--out', str(tmp_path)]) == 0
    result = subprocess.run(['chromium', '--headless', '--no-sandbox', '--disable-gpu',
                             '--enable-logging=stderr', '--dump-dom',
                             (tmp_path / 'report.html').as_uri()],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count('<img') == 3
    console = [line for line in result.stderr.splitlines() if 'CONSOLE' in line
               or 'Failed to load resource' in line]
    assert console == []


class Ran(Exception):
    """Raised where sus paper would start its runs."""


@pytest.fixture
def no_runs(monkeypatch):
    """sus paper raises Ran where its runs would start: what is refused is refused before."""
    def run_paper(*args, **kwargs):
        raise Ran

    monkeypatch.setattr('sus.paper.run_paper', run_paper)


def test_record_into_a_folder_holding_its_bags_is_one_line_before_the_runs(tmp_path, capsys,
                                                                           no_runs):
    # It was a 23-line traceback (BagError ... exists already) after every run.
    bag = tmp_path / 'bags' / 'pitch_passive'
    bag.mkdir(parents=True)
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    assert main(['paper', '--out', str(tmp_path / 'out'), '--record',
                 str(tmp_path / 'bags')]) == 2
    assert capsys.readouterr().err == (f'sus paper: error: --record: {tmp_path / "bags"}: holds '
                                       f'pitch_passive: give a new or empty folder\n')


@pytest.mark.parametrize('record', ['out', 'out/bags2'])
def test_record_into_out_is_refused_before_the_runs(tmp_path, capsys, no_runs, record):
    # Taken, its bags were what the next sus paper into --out refused as not its own.
    out, bags = tmp_path / 'out', tmp_path / record
    assert main(['paper', '--out', str(out), '--record', str(bags)]) == 2
    assert capsys.readouterr().err == (f'sus paper: error: --record: {bags} is in --out {out}: '
                                       f'give a folder of its own (--nodes records into '
                                       f'{out / "bags"})\n')
    assert not out.exists()


def test_record_into_a_bag_is_refused_before_the_runs(tmp_path, capsys, no_runs):
    # Its 9 bags were written inside the bag.
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag_0.mcap').write_bytes(b'')
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    assert main(['paper', '--out', str(tmp_path / 'out'), '--record', str(bag)]) == 2
    assert capsys.readouterr().err == (f'sus paper: error: --record: {bag}: holds bag_0.mcap: '
                                       f'give a new or empty folder\n')
    assert sorted(path.name for path in bag.iterdir()) == ['bag_0.mcap', 'metadata.yaml']


@pytest.mark.parametrize('name, problem', [
    ('report.md', 'its report.md is not one of sus paper'),
    ('notes.txt', 'holds notes.txt, which sus paper does not write'),
    ('pitch.png', 'holds pitch.png but no report of sus paper'),
])
def test_an_out_of_someone_else_s_files_is_refused_before_the_runs(tmp_path, capsys, no_runs,
                                                                   name, problem):
    # Their report.md and plots were overwritten without a word.
    mine = tmp_path / name
    mine.write_text('# my own report\n')
    assert main(['paper', '--out', str(tmp_path)]) == 2
    assert capsys.readouterr().err == (f'sus paper: error: --out: {tmp_path}: {problem}: give a '
                                       f'new or empty folder, or one of an earlier sus paper '
                                       f'(whose report and plots it replaces)\n')
    assert mine.read_text() == '# my own report\n'


def test_an_out_of_an_earlier_sus_paper_is_written_again(tmp_path, no_runs):
    from sus.cli.paper import report_markdown

    (tmp_path / 'report.md').write_text(report_markdown('table', None, ['pitch.png'], False))
    (tmp_path / 'pitch.png').write_bytes(b'')
    with pytest.raises(Ran):
        main(['paper', '--out', str(tmp_path)])
    # Its bags are kept: the bags of a run through the nodes again would be refused.
    bag = tmp_path / 'bags' / 'roll_onoff_skyhook'
    bag.mkdir(parents=True)
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    with pytest.raises(Ran):
        main(['paper', '--out', str(tmp_path)])
    assert main(['paper', '--out', str(tmp_path), '--nodes']) == 2


def test_json_with_record_writes_the_bags_and_prints_only_the_json(tmp_path, capsys,
                                                                   monkeypatch):
    # --record was ignored with --json.
    from sus import paper
    from sus.config import load_law, load_model, load_road
    from sus.simulation import simulate

    model, options = load_model()
    runs = {scenario: {law: simulate(model, load_law(law, model.damper), load_road(
        profile, model.vehicle.axle_positions_m), 0.05, **options) for law in paper.LAWS}
        for scenario, profile in paper.SCENARIOS.items()}
    monkeypatch.setattr(paper, 'run_paper', lambda *args, **kwargs: runs)
    assert main(['paper', '--json', '--record', str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out) == paper.comparison(runs)
    names = [f'{scenario}_{law}' for scenario in paper.SCENARIOS for law in paper.LAWS]
    assert err.splitlines() == [f'wrote {tmp_path / name}' for name in names]
    assert sorted(path.name for path in tmp_path.iterdir()) == sorted(names)
    assert all((tmp_path / name / 'metadata.yaml').is_file() for name in names)

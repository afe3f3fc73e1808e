"""The bench's --out folder: written when new or empty, replaced as a whole when it holds
an earlier sus bench's output, refused when it holds anything else (docs/bench.md).

An earlier bench's folder is known by the mark it wrote before its first scenario
(MARKER), so that one stopped before its scorecard is known too, or by its scorecard.json
(a bench of before the mark). Replacing it removes its bags before a scenario starts: the
recorder refuses a bag folder that exists, and the old bag would be read back instead.
"""

import json
import re
import shutil

from sus.bench.suite import SCENARIO_NAME
from sus.config import ConfigError

MARKER = '.sus-bench'
MARKER_TEXT = 'Written by sus bench: the next sus bench into this folder replaces it all.\n'
#: What sus bench writes in its --out, besides the plots of each scenario (FIGURE).
OUT_NAMES = {MARKER, 'scorecard.json', 'scorecard.md', 'ratios.png', 'budget.png', 'bags',
             'budget'}
#: A scenario's plots (sus.bag.report.write_figures).
FIGURE = re.compile(rf'{SCENARIO_NAME.pattern}_(time|psd|wk)\.png')
#: What sus bench writes in bags/ and budget/: each run's bag folder (its files named after
#: it, a repair's kept original too) and each of its processes' log beside it.
RUN_FOLDERS = ('bags', 'budget')
RUN_LOG = re.compile(r'.+\.(recorder|road|plant|controller)\.log')
#: The keys every scorecard.json has held (sus.bench.report.scorecard).
CARD_KEYS = {'suite', 'controller', 'passed', 'scenarios'}


def check_out(out):
    """Refuse (ConfigError) an --out ``out`` that is no folder, or that holds what sus bench
    did not write: a name it does not write, or no mark of an earlier bench beside them."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f'--out: {out}: is not a folder')
    try:
        names = sorted(path.name for path in out.iterdir()) if out.is_dir() else []
    except OSError as error:
        raise ConfigError(f'--out: {out}: cannot read the folder: {error.strerror}') from None
    if not names:
        return   # new or empty
    others = [name for name in names if name not in OUT_NAMES and not FIGURE.fullmatch(name)]
    try:
        # Replacing removes these folders whole: what they hold must be a bench's too.
        others += [path for folder in RUN_FOLDERS for path in _not_runs(out / folder)]
    except OSError as error:
        raise ConfigError(f'--out: {out}: cannot read the folder: {error.strerror}') from None
    if others:
        problem = f'holds {others[0]}, which sus bench does not write'
    elif MARKER in names:
        problem = None if _is_marker(out / MARKER) else f'its {MARKER} is not one of sus bench'
    elif 'scorecard.json' in names:
        problem = None if _is_scorecard(out / 'scorecard.json') else \
            'its scorecard.json is not one of sus bench'
    else:
        problem = f'holds {names[0]} but no {MARKER} or scorecard.json of sus bench'
    if problem is None:
        return   # an earlier bench's
    raise ConfigError(f'--out: {out}: {problem}: give a new or empty folder, or one of an '
                      f'earlier sus bench (which it replaces as a whole)')


def _bag_file(name):
    """The names of the files of the bag folder ``name``, as the recorder writes them."""
    return re.compile(rf'metadata\.yaml|{re.escape(name)}_\d+\.mcap(\.damaged)?')


def _not_runs(folder):
    """The paths (relative to the --out) in ``folder`` (bags/ or budget/) that are neither a
    run's bag folder nor a run's log; none if it is no folder or a link (replace_out
    removes a link, never what it names)."""
    if folder.is_symlink() or not folder.is_dir():
        return []
    found = []
    for path in sorted(folder.iterdir()):
        if path.is_symlink():
            found.append(path)
        elif path.is_dir():
            bag_file = _bag_file(path.name)
            found += [inner for inner in sorted(path.iterdir()) if inner.is_symlink()
                      or not inner.is_file() or not bag_file.fullmatch(inner.name)]
        elif not RUN_LOG.fullmatch(path.name):
            found.append(path)
    return [str(path.relative_to(folder.parent)) for path in found]


def replace_out(out):
    """Empty ``out``, checked by check_out, and mark it as this bench's: nothing of an
    earlier bench (a bag, a scorecard, a plot) outlives this one."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        for path in out.iterdir():
            # A link is removed, never the folder it names.
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
        (out / MARKER).write_text(MARKER_TEXT)
    except OSError as error:
        raise ConfigError(f'--out: {out}: cannot write the folder: {error.strerror}') from None


def _is_marker(path):
    try:
        return path.is_file() and path.read_text(encoding='utf-8') == MARKER_TEXT
    except (OSError, UnicodeDecodeError):
        return False


def _is_scorecard(path):
    """Whether ``path`` is a scorecard.json of sus bench."""
    try:
        card = json.loads(path.read_bytes())
    except (OSError, ValueError, RecursionError):   # unreadable, not UTF-8, not JSON
        return False
    return isinstance(card, dict) and CARD_KEYS <= card.keys()

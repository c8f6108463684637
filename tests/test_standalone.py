"""The repository stands alone: no tracked file points at documents outside it.

A clone has no sibling folders, style guides or issue tracker of the team that wrote it, so a
file that points at one of those, or at a ticket by its number, tells its reader nothing: it
must state the fact or the definition itself.
"""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Built from pieces, so that this file does not match itself.
OUTSIDE = re.compile('|'.join((
    r'\.\./' + 'shared', 'STYLE' + r'_ANCHORS', 'STYLE' + r'\.md', 'ROS' + '_ENV',
    r'\b[Ii]ssues? ' + r'#?\d+\b', r'(?<![\w&])#1[0-9](?!\d)',
)))
TEXT_SUFFIXES = {'.py', '.md', '.xml', '.yaml', '.yml', '.toml', '.txt', '.cfg', '.msg', ''}


def tracked_text_files() -> list[Path]:
    names = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    return [ROOT / n for n in names if Path(n).suffix in TEXT_SUFFIXES]


def test_no_tracked_file_cites_documents_outside_the_repository() -> None:
    files = tracked_text_files()
    assert len(files) > 100, 'git ls-files found too few files'  # the check sees the tree
    hits = []
    for path in files:
        try:
            text = path.read_text()
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        for number, line in enumerate(text.splitlines(), 1):
            if OUTSIDE.search(line):
                hits.append(f'{path.relative_to(ROOT)}:{number}: {line.strip()}')
    assert not hits, '\n'.join(hits)

"""Every command line's --help names the subcommands the README and docs use, in plain text."""

from __future__ import annotations

import re

import pytest

from helpers import REPO, run_module

SUBCOMMANDS = {
    'hsehv_analysis': ['fleet'],
    'hsehv_opt': ['optimise', 'identify', 'table2', 'evaluate', 'compare', 'direct', 'sweep'],
    'hsehv_control': ['evaluate', 'tune'],
    'hsehv_sim': ['evaluate', 'reproduce'],
}


def test_the_docs_use_no_other_subcommand() -> None:
    """What the README and docs run (``python -m PKG WORD``, WORD not a file) is in SUBCOMMANDS."""
    used: set[tuple[str, str]] = set()
    for doc in [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md'))]:
        for pkg, word in re.findall(r'python -m (hsehv_\w+) ([a-z]\w*)\b(?![./])', doc.read_text()):
            used.add((pkg, word))
    files = {('hsehv_analysis', w) for w in ('out', 'ride', 'trip', 'up')}  # file names in examples
    assert used - files <= {(p, w) for p, words in SUBCOMMANDS.items() for w in words}


@pytest.mark.parametrize('module', sorted(SUBCOMMANDS))
def test_help_names_every_subcommand_in_plain_text(module: str) -> None:
    proc = run_module(module, '--help', timeout=120)
    assert proc.returncode == 0, proc.stderr
    for word in SUBCOMMANDS[module]:
        assert re.search(rf'\b{word}\b', proc.stdout), f'{module} --help does not name {word}'
    assert '``' not in proc.stdout, proc.stdout[:400]  # reST markup is for docstrings, not terminals

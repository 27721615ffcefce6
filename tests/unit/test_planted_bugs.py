"""The planted-bug list stays replayable: every patch applies once and names tests that exist.

(Replaying them runs many pytest sessions: scripts/planted_bugs, not the suite; tests/PLANTED_BUGS.md.)"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.planted.bugs import PLANTED_BUGS

ROOT = Path(__file__).resolve().parents[2]


def test_names_are_unique() -> None:
    names = [b.name for b in PLANTED_BUGS]
    assert len(names) == len(set(names)) and len(names) >= 12


@pytest.mark.parametrize("bug", PLANTED_BUGS, ids=lambda b: b.name)
def test_the_patch_applies_once_and_changes_the_code(bug) -> None:
    text = (ROOT / bug.path).read_text()
    assert text.count(bug.old) == 1, f"{bug.name}: the code moved; update tests/planted/bugs.py"
    assert bug.new != bug.old


@pytest.mark.parametrize("bug", PLANTED_BUGS, ids=lambda b: b.name)
def test_the_named_tests_exist(bug) -> None:
    assert bug.tests
    for node in bug.tests:
        path, _, name = node.partition("::")
        assert re.search(rf"^def {re.escape(name)}\(", (ROOT / path).read_text(), re.M), node

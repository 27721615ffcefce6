"""Source, docs and generated reports say what is, not where a rule came from: no issue numbers and no references
to the external specification. The project's own contract is docs/design.md; CHANGELOG.rst is the one place that
tells the history. Files under tests/ are exempt (a test may name the case that found a bug).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# What is scanned: every tracked text file under these paths.
ROOTS = ("catkin_ws/src", "perception", "calibration", "scripts", "docs", "bags/README.md", "README.md", ".ci")
SUFFIXES = frozenset({".py", ".md", ".yaml", ".launch", ".msg", ".xml", ".txt", ".rst", ".toml", ".sh", ".cfg"})
EXEMPT_NAMES = frozenset({"CHANGELOG.rst"})

# "issue 16", "Issue 13", "issues 13-16", "issue #4", "(before #17)"; "tissue 3", a bare "issues", a Markdown anchor
# "(#4-robot-goal)" and another project's "PR #65" are not this project's history.
ISSUE = re.compile(r"\b[Ii]ssues?\s+#?\d+|\b(?:before|after|since) #\d+\b")
# "SPEC 3.3", "SPEC §6", "SPEC.md", "SPEC section 4", "SPEC Eq. 1" (upper case only: the name of the document).
SPEC = re.compile(r"\bSPEC(?:\.md\b|\s*(?:\d|§|[Ss]ection\b|[Ee]q\b))")


def history_refs(line: str) -> list[str]:
    """The history references in one line of text, in order of appearance."""
    found = [(m.start(), m.group(0)) for pattern in (ISSUE, SPEC) for m in pattern.finditer(line)]
    return [text for _, text in sorted(found)]


def scanned_files(repo: Path = REPO) -> list[Path]:
    """Tracked text files under ROOTS: the listed suffixes and extensionless scripts, minus the exempt ones."""
    listed = subprocess.run(["git", "-C", str(repo), "ls-files", "-z", "--", *ROOTS], check=True,
                            capture_output=True).stdout.decode().split("\0")
    out = []
    for rel in filter(None, listed):
        path = repo / rel
        if path.name in EXEMPT_NAMES or rel.startswith("tests/") or "/tests/" in rel or not path.is_file():
            continue
        if path.suffix in SUFFIXES or (path.suffix == "" and _is_text(path)):
            out.append(path)
    return out


def _is_text(path: Path) -> bool:
    head = path.read_bytes()[:4096]
    return b"\0" not in head and head.startswith(b"#!")


def hits(paths: list[Path], repo: Path = REPO) -> list[str]:
    """Every history reference as ``path:line: text``."""
    out = []
    for path in paths:
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if history_refs(line):
                out.append(f"{path.relative_to(repo)}:{number}: {line.strip()}")
    return out


@pytest.mark.parametrize(("line", "expected"), [
    ("see issue 16 for the fault campaign", ["issue 16"]),
    ("## The study (Issue 13)", ["Issue 13"]),
    ("what issues 13-16 added", ["issues 13"]),
    ("fixed in issue #4", ["issue #4"]),
    ("accurate (before #17)", ["before #17"]),
    ("[4 ROS graph](#4-ros-graph-of-the-tool); pupil-labs/apriltags PR #65", []),
    ("a rule of SPEC 3.3 and SPEC §6", ["SPEC 3", "SPEC §"]),
    ("read SPEC.md first", ["SPEC.md"]),
    ("The simulated station of SPEC section 4", ["SPEC section"]),
    ("linear = SPEC Eq. 1", ["SPEC Eq"]),
    ("soft tissue 3 mm thick", []),
    ("known issues are listed below", []),
    ("no issue: 16 m/s is the limit", []),
    ("the specification's 3 rules; spec 4 in lower case", []),
    ("SPECTRUM 3", []),
])
def test_the_matcher_finds_history_references_and_nothing_else(line: str, expected: list[str]) -> None:
    assert history_refs(line) == expected


def test_a_hit_is_reported_as_path_line_text(tmp_path: Path) -> None:
    (tmp_path / "a.md").write_text("fine\n  see issue 7 here\nSPEC §2 too\n")
    assert hits([tmp_path / "a.md"], tmp_path) == ["a.md:2: see issue 7 here", "a.md:3: SPEC §2 too"]


def test_the_scan_covers_source_docs_and_scripts() -> None:
    rels = {str(p.relative_to(REPO)) for p in scanned_files()}
    assert "README.md" in rels and "scripts/lockstep_digest" in rels and "docs/design.md" in rels
    assert "catkin_ws/src/hrc_tool/src/hrc_tool/tool/robot_goals.py" in rels
    assert "catkin_ws/src/hrc_tool/launch/tool.launch" in rels
    assert not any(r.endswith("CHANGELOG.rst") or r.startswith("tests/") for r in rels)


def test_no_issue_numbers_or_specification_references_outside_tests_and_changelog() -> None:
    found = hits(scanned_files())
    assert not found, f"{len(found)} history reference(s); say the rule instead:\n" + "\n".join(found)

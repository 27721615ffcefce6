"""Security baseline (docs/security.md): every YAML and NPZ load in the project's sources is a safe one,
and no node turns a message field into a path or a command."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TREES = [ROOT / "catkin_ws/src/hrc_tool/src", ROOT / "catkin_ws/src/hrc_tool/nodes", ROOT / "perception",
         ROOT / "calibration", ROOT / "scripts"]
UNSAFE = re.compile(r"yaml\.(load|unsafe_load|full_load)\(|Loader\s*=|allow_pickle\s*=\s*True|pickle\.loads?\(|"
                    r"\beval\(|\bexec\(|shell\s*=\s*True|os\.system\(")


def _sources() -> list[Path]:
    out = []
    for tree in TREES:
        for p in tree.rglob("*"):
            if p.is_file() and ".venv" not in p.parts and (p.suffix == ".py" or (p.parent.name in ("scripts", "nodes")
                                                                                  and not p.suffix)):
                out.append(p)
    return out


def test_only_safe_loaders_and_no_shell():
    files = _sources()
    assert len(files) > 50
    bad = [f"{p.relative_to(ROOT)}:{i + 1}: {line.strip()}" for p in files
           for i, line in enumerate(p.read_text(errors="replace").splitlines()) if UNSAFE.search(line)]
    assert bad == []


def test_no_subscriber_callback_opens_a_file_or_runs_a_command():
    # Files are written only where a parameter names them (summary_file, record_file, bag); node modules that
    # subscribe must not pass message data to open()/Popen. Checked crudely: no 'msg.' inside such a call.
    call = re.compile(r"(open|Popen|run|Path)\([^)]*\bmsg\.")
    nodes = list((ROOT / "catkin_ws/src/hrc_tool/src/hrc_tool/ros").glob("*.py"))
    assert nodes
    bad = [f"{p.name}:{i + 1}" for p in nodes for i, line in enumerate(p.read_text().splitlines()) if call.search(line)]
    assert bad == []

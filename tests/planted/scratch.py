"""A scratch copy of the tree for planted bugs and mutants: what is patched there never touches the work tree.

The copy holds the ROS-free Python packages, the tests and the lint/type configuration; ``env()`` puts
its package tree first on ``PYTHONPATH``, ahead of the devel space and the editable installs (whose
finders Python consults after ``sys.path``), so the tests in the copy import the copy's code.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = Path("catkin_ws/src/hrc_tool/src")
COPIED = (PACKAGES, Path("tests"), Path("perception"), Path("calibration"), Path("catkin_ws/src/hrc_tool/config"),
          Path("pyproject.toml"))
# The catkin-generated message modules (devel space): the copy's hrc_tool package shadows the devel space's,
# so without them every test that imports hrc_tool.ros (hrc_tool.msg) fails in the copy, and each mutant
# would count as killed.
GENERATED = Path("catkin_ws/devel/lib/python3/dist-packages/hrc_tool")
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis", ".pytest_cache", "*.egg-info")


def make_copy(dest: Path) -> Path:
    """Copy what the unit tests need from the work tree into ``dest`` (created); returns ``dest``."""
    for rel in COPIED:
        src, out = ROOT / rel, dest / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, out, ignore=IGNORE)
        elif src.exists():
            shutil.copy2(src, out)
    for sub in ("msg", "srv"):
        if (ROOT / GENERATED / sub).is_dir():
            shutil.copytree(ROOT / GENERATED / sub, dest / PACKAGES / "hrc_tool" / sub, ignore=IGNORE)
    return dest


def env(copy: Path) -> dict[str, str]:
    """The environment for running the copy's tests: its packages first (hrc_tool, and hrc_perception and
    hrc_calibration ahead of the venv's editable installs of the work tree's), no bytecode written."""
    out = dict(os.environ)
    first = [str(copy / PACKAGES), str(copy / "perception"), str(copy / "calibration")]
    out["PYTHONPATH"] = os.pathsep.join([*first, *filter(None, [out.get("PYTHONPATH", "")])])
    out["PYTHONDONTWRITEBYTECODE"] = "1"
    return out

"""docs/user-guide.md is generated from the launch files and the YAML: the committed file must be what the generator
writes now, and the generator must carry every arg's doc= and every key's unit comment into its rows."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from hrc_tool.userguide import difference, launch_section, parse_launch, parse_yaml, render, yaml_section

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "catkin_ws/src/hrc_tool"
GUIDE = REPO / "docs/user-guide.md"
SCRIPT = REPO / "scripts/make_user_guide"


def test_the_committed_user_guide_is_what_the_generator_writes() -> None:
    generated = render(PACKAGE)
    assert difference(GUIDE.read_text(), generated) == "", "docs/user-guide.md is stale: run scripts/make_user_guide"


def test_every_launch_file_and_yaml_has_a_section() -> None:
    guide = render(PACKAGE)
    for path in sorted((PACKAGE / "launch").glob("*.launch")):
        assert f"\n### {path.name}\n" in guide
    for path in sorted((PACKAGE / "config").glob("*.yaml")) + sorted((PACKAGE / "config/scenes").glob("*.yaml")):
        assert f"\n### {path.relative_to(PACKAGE)}\n" in guide


LAUNCH = """\
<launch>
  <!-- A test station: one node and the tool. -->
  <arg name="seed" default="0" doc="participant seed"/>
  <arg name="rate" default="30"/>
  <arg name="_mode" value="$(eval 1 if arg('seed') == '0' else 2)"/>
  <include if="$(arg tool)" file="$(find hrc_tool)/launch/tool.launch">
    <arg name="profile" value="paper"/>
    <arg name="output" value="log"/>
  </include>
  <group if="$(arg seed)">
    <node pkg="hrc_tool" type="robot_sim" name="sim"/>
  </group>
</launch>
"""


def test_launch_rows_carry_doc_and_report_an_arg_without_it(tmp_path: Path) -> None:
    path = tmp_path / "test.launch"
    path.write_text(LAUNCH)
    launch = parse_launch(path)
    assert launch.description == "A test station: one node and the tool."
    assert [(a.name, a.value, a.fixed, a.doc) for a in launch.args] == [
        ("seed", "0", False, "participant seed"),
        ("rate", "30", False, None),
        ("_mode", "$(eval 1 if arg('seed') == '0' else 2)", True, None),
    ]
    assert [(i.file, i.condition, i.args) for i in launch.includes] == [
        ("tool.launch", "if=$(arg tool)", (("profile", "paper"), ("output", "log")))]
    assert launch.nodes == ("hrc_tool/robot_sim as `sim`",)
    lines = launch_section(launch).splitlines()
    assert "| `seed` | `0` | participant seed |" in lines
    assert "| `rate` | `30` | *(no doc)* |" in lines
    assert "| `_mode` | *fixed:* `$(eval 1 if arg('seed') == '0' else 2)` | *(computed in the file)* |" in lines
    assert "Arguments without `doc=`: `rate`." in lines   # a fixed value is not an argument to document
    assert "- `tool.launch` (if=$(arg tool)): `profile`=`paper`, `output`=`log`" in lines


YAML = """\
# Parameters of a test node (SI units).
# Second line of the file's description.
probability_threshold: 0.9   # P^T, in (0, 1)
robot_goal:
  # Algorithm I's node.
  rate_hz: 100.0             # Hz, cycle
  timer_mode: continuous     # continuous | cumulative: what a dip below P^T does
                             # (continued on the next line)
  # a preceding comment
  stall_after_s: 10.0
  label: "a # in quotes"     # not a comment inside the quotes
workpieces:                  # scene order
  - name: wp1
    tag: {id: 0, size_m: 0.05}
    size_m: [0.3, 0.07, 0.04]  # m, length, width, height
  - name: wp2
    tag: {id: 1, size_m: 0.05}
"""


def test_yaml_rows_carry_each_keys_unit_comment(tmp_path: Path) -> None:
    path = tmp_path / "node.yaml"
    path.write_text(YAML)
    config = parse_yaml(path)
    assert config.description == "Parameters of a test node (SI units). Second line of the file's description."
    rows = {p.path: (p.value, p.meaning, p.is_block) for p in config.params}
    assert list(rows) == ["probability_threshold", "robot_goal", "robot_goal/rate_hz", "robot_goal/timer_mode",
                          "robot_goal/stall_after_s", "robot_goal/label", "workpieces", "workpieces[0]/name",
                          "workpieces[0]/tag", "workpieces[0]/size_m", "workpieces[1]/name", "workpieces[1]/tag"]
    assert rows["probability_threshold"] == (0.9, "P^T, in (0, 1)", False)
    assert rows["robot_goal"] == (None, "Algorithm I's node.", True)
    assert rows["robot_goal/rate_hz"] == (100.0, "Hz, cycle", False)
    assert rows["robot_goal/timer_mode"][1] == ("continuous | cumulative: what a dip below P^T does "
                                                "(continued on the next line)")
    assert rows["robot_goal/stall_after_s"] == (10.0, "a preceding comment", False)
    assert rows["robot_goal/label"] == ("a # in quotes", "not a comment inside the quotes", False)
    assert rows["workpieces"] == (None, "scene order", True)
    assert rows["workpieces[0]/tag"] == ({"id": 0, "size_m": 0.05}, "", False)
    assert rows["workpieces[0]/size_m"] == ([0.3, 0.07, 0.04], "m, length, width, height", False)
    assert rows["workpieces[1]/name"] == ("wp2", "", False)
    lines = yaml_section("config/node.yaml", config).splitlines()
    assert "| `robot_goal/rate_hz` | `100.0` | Hz, cycle |" in lines
    assert "| `robot_goal/timer_mode` | `continuous` | continuous \\| cumulative: what a dip below P^T does " \
           "(continued on the next line) |" in lines
    assert "| `workpieces[0]/tag` | `{id: 0, size_m: 0.05}` |  |" in lines
    assert "| `robot_goal` | *(block)* | Algorithm I's node. |" in lines


def test_difference_names_the_first_differing_line() -> None:
    assert difference("a\nb\n", "a\nb\n") == ""
    assert difference("a\nb\nc\n", "a\nB\nc\n") == "line 2: committed 'b', generated 'B'"
    assert difference("a\n", "a\nb\n") == "line 2: generated has 1 more line(s), from 'b'"
    assert difference("a\nb\n", "a\n") == "line 2: committed has 1 more line(s), from 'b'"


def test_check_exits_1_on_a_stale_file_and_0_on_a_fresh_one(tmp_path: Path) -> None:
    stale = tmp_path / "guide.md"
    stale.write_text(render(PACKAGE).replace("| `seed` |", "| `seed_old` |", 1))
    run = subprocess.run([sys.executable, str(SCRIPT), "--check", "--out", str(stale)], capture_output=True, text=True)
    assert run.returncode == 1 and "stale" in run.stderr and "seed_old" in run.stderr
    fresh = tmp_path / "fresh.md"
    assert subprocess.run([sys.executable, str(SCRIPT), "--out", str(fresh)], capture_output=True).returncode == 0
    run = subprocess.run([sys.executable, str(SCRIPT), "--check", "--out", str(fresh)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert fresh.read_text() == render(PACKAGE)

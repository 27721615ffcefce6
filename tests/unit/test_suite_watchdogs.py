"""The suite's own guards (tests/conftest.py), each run on a throwaway suite in a pytest subprocess with our conftest:
a crashed worker must not hang a two-worker run, and a test stuck where pytest-timeout cannot reach it must be
ended by the hard watchdog. CI stop 26 ran out of its 90 minutes on the first."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CONFTEST = Path(__file__).resolve().parents[1] / "conftest.py"
# A hang is what these tests look for, so they need a limit; it is not a speed target (a run takes a few s).
HANG_S = 120


def run_suite(tmp_path: Path, tests: str, *args: str, env: dict[str, str] | None = None) -> tuple[int, str]:
    suite = tmp_path / "tests"
    suite.mkdir()
    shutil.copy(CONFTEST, suite / "conftest.py")
    (suite / "test_throwaway.py").write_text(tests)
    cmd = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q", "-rA", "--rootdir", str(tmp_path),
           "-c", os.devnull, *args, str(suite)]
    # Not this run's timeline, nor its worker's identity: the throwaway suite is a run of its own.
    base = {k: v for k, v in os.environ.items() if k != "HRC_TEST_TIMELINE" and not k.startswith("PYTEST_XDIST")}
    try:
        done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S,
                              env={**base, "HRC_MARKER_DIR": str(tmp_path), **(env or {})})
    except subprocess.TimeoutExpired as hung:
        out = hung.stdout.decode() if isinstance(hung.stdout, bytes) else hung.stdout
        pytest.fail(f"the throwaway suite hung for {HANG_S} s; its output:\n{out}")
    return done.returncode, done.stdout + done.stderr


def outcomes(output: str) -> dict[str, set[str]]:
    """The -rA summary: {'PASSED': {test ids}, 'FAILED': {...}}."""
    found: dict[str, set[str]] = {"PASSED": set(), "FAILED": set()}
    for kind, test in re.findall(r"^(PASSED|FAILED) \S+::(\S+)", output, flags=re.MULTILINE):
        found[kind].add(test)
    return found


# Test k aborts its process the first time it runs (a marker file says it has), as a native crash would.
CRASHING = '''
import os
import time
import pytest

def crash_once(name):
    marker = os.path.join(os.environ["HRC_MARKER_DIR"], name)
    if not os.path.exists(marker):
        open(marker, "w").close()
        os.abort()

@pytest.mark.parametrize("k", range(30))
def test_single(k):
    time.sleep(0.05)
    if k == 8:
        crash_once("single")

@pytest.mark.xdist_group("station")
@pytest.mark.parametrize("k", range(4))
def test_grouped(k):
    time.sleep(0.05)
    if k == 1:
        crash_once("grouped")
'''


def test_a_crashed_worker_fails_its_test_and_the_rest_of_the_run_goes_on(tmp_path):
    pytest.importorskip("xdist")
    status, output = run_suite(tmp_path, CRASHING, "-n", "2", "--dist", "loadgroup")
    found = outcomes(output)
    assert found["FAILED"] == {"test_single[8]", "test_grouped[1]@station"}, output
    assert found["PASSED"] == ({f"test_single[{k}]" for k in range(30) if k != 8}
                               | {f"test_grouped[{k}]@station" for k in (0, 2, 3)}), output
    assert status == 1


STUCK = '''
import signal
import time

def test_stuck_where_the_timeout_signal_cannot_reach():
    signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGALRM])  # as a test blocked inside C code would be
    time.sleep(60)

def test_after_it():
    pass
'''


def test_a_test_stuck_past_its_limits_is_ended_with_its_stack_printed(tmp_path):
    pytest.importorskip("xdist")
    status, output = run_suite(tmp_path, STUCK, "-n", "2", "--timeout=1",
                               env={"HRC_TEST_HARD_TIMEOUT_MARGIN_S": "2"})
    found = outcomes(output)
    assert found["FAILED"] == {"test_stuck_where_the_timeout_signal_cannot_reach"}, output
    assert found["PASSED"] == {"test_after_it"}, output
    assert "in test_stuck_where_the_timeout_signal_cannot_reach" in output  # faulthandler's stack of the stuck test
    assert status == 1


# Both workers abort on their first tests, at about the same time: one replacement finishes collecting while the
# other is still collecting (xdist then handed work to the one still collecting: a KeyError that ended the run; 3 of 8
# runs of this test with the scheduler without the fix, 0 of 15 with it).
BOTH_CRASH = '''
import os
import time
import pytest

@pytest.mark.parametrize("k", range(20))
def test_single(k):
    time.sleep(0.05)
    marker = os.path.join(os.environ["HRC_MARKER_DIR"], f"crashed{k}")
    if k in (0, 1) and not os.path.exists(marker):
        open(marker, "w").close()
        os.abort()
'''


def test_two_workers_crashing_together_are_both_replaced_and_the_run_goes_on(tmp_path):
    pytest.importorskip("xdist")
    status, output = run_suite(tmp_path, BOTH_CRASH, "-n", "2", "--dist", "loadgroup")
    found = outcomes(output)
    assert "INTERNALERROR" not in output, output
    assert found["FAILED"] == {"test_single[0]", "test_single[1]"}, output
    assert found["PASSED"] == {f"test_single[{k}]" for k in range(2, 20)}, output
    assert status == 1

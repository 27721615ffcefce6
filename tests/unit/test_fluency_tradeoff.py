"""scripts/fluency_tradeoff's pieces by hand: the participant ranges, the mean and its 95 % interval, a cell's row."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import math
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts/fluency_tradeoff"


def load():
    loader = importlib.machinery.SourceFileLoader("fluency_tradeoff", str(SCRIPT))
    spec = importlib.util.spec_from_loader("fluency_tradeoff", loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules["fluency_tradeoff"] = module   # its dataclasses look their module up
    loader.exec_module(module)
    return module


def test_participant_ranges_and_the_interval() -> None:
    from hrc_tool.experiment.study import participants_arg

    ft = load()
    assert participants_arg("0-2,5") == [0, 1, 2, 5] and participants_arg("0-14") == list(range(15))
    # mean 2, sd 1, n 3: half-width t(0.975, 2) / sqrt(3) = 4.3027 / 1.7321 = 2.4841
    m, h, n = ft.mean_ci([1.0, 2.0, 3.0, math.nan])
    assert (m, n) == (2.0, 3) and h == pytest.approx(2.4841, abs=1e-4)
    assert ft.mean_ci([4.0])[:2] == (4.0, pytest.approx(math.nan, nan_ok=True))


def test_a_cell_row_from_hand_made_records() -> None:
    ft = load()
    cell = ft.Cell("table1", "ssm", "alg2")

    def doc(total, frozen, done=True):
        return {"completed": done, "summary": {"robot_idle_pct": 50.0, "human_idle_pct": 10.0, "total_s": total,
                                               "concurrent_pct": 20.0, "frozen_pct": frozen, "human_wait_hc_s": 1.0,
                                               "simultaneous_work_wps": [],
                                               "contact": {"min_separation_m": 0.1, "max_speed_near_hand_mps": 0.05,
                                                           "pfl_exceedances": 0}}}

    row = ft.table([cell], {cell: [doc(80.0, 30.0), doc(100.0, 40.0), doc(300.0, 90.0, done=False)]}, "table1").splitlines()[2]
    # over the two completed trials: total 90 ± t(0.975, 1) 14.142 / 1.414 = 12.706 * 10 = 127.1
    assert row.startswith("| ssm | Alg. 2 (ref.) | 2/3 | 50.0 ± 0.0 | 10.0 ± 0.0 | 90.0 ± 127.1 | 20.0 ± 0.0 | 35.0 ± 63.5 |")

"""The safety-effect tables (hrc_tool.experiment.ssm_effect): cells from hand-made session rows."""

from __future__ import annotations

import math

from hrc_tool.experiment.ssm_effect import HEAD, safety_params, summarise, table


def _row(**kw: object) -> dict:
    row = {"completed": True, "total_s": 80.0, "robot_idle_pct": 50.0, "hand_ee_min_m": 0.1, "hand_ee_mean_m": 0.4,
           "hand_arm_min_m": 0.1, "hand_arm_mean_m": 0.4, "violations": 0, "photo_aborts": 0, "inside": 0,
           "inside_moving": 0, "max_inside_mps": 0.0, "true_inside": 0, "true_inside_moving": 0, "max_true_inside_mps": 0.0}
    row.update(kw)
    return row


def test_summarise_means_minima_sums_and_shares() -> None:
    rows = [_row(total_s=80.0, hand_ee_min_m=0.12, inside=100, inside_moving=5, max_inside_mps=0.0246),
            _row(completed=False, total_s=100.0, hand_ee_min_m=0.09, violations=1, inside=300, inside_moving=3,
                 max_inside_mps=0.002, hand_arm_mean_m=math.nan)]
    cells = summarise(rows)
    assert len(cells) == len(HEAD)
    assert cells[0] == "1/2" and cells[1] == "90.0"          # completed of all; mean total (80 + 100) / 2
    assert cells[3] == "0.090"                               # the smaller minimum
    assert cells[6] == "0.400"                               # NaN left out of the mean
    assert cells[7] == "1"                                   # violations summed
    assert cells[9] == "400 / 2.0" and cells[10] == "24.6"   # (5 + 3) / 400 moving; the largest speed in mm/s
    assert cells[11] == "0 / –"                              # no step inside: no share


def test_table_has_the_group_key_first() -> None:
    text = table(["scene", "SSM"], {("table1", "on"): [_row()]}).splitlines()
    assert text[0].startswith("| scene | SSM | done |") and text[2].startswith("| table1 | on | 1/1 | 80.0 |")


def test_safety_params_override_one_term() -> None:
    assert safety_params(human_speed_mps=0.8).human_speed_mps == 0.8
    assert safety_params().human_speed_mps == 1.6             # config/safety.yaml

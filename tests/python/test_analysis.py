"""intruder.paper.analysis: a study's measures aggregated over packings."""
import numpy as np
import pandas as pd
import pytest

from intruder.paper import analysis


def test_aggregate_gives_mean_sd_and_count_per_case():
    rows = pd.DataFrame(
        {
            "K": [1, 1, 2],
            "V": [1, 1, 1],
            "packing": ["p00", "p01", "p00"],
            "max_tension_N": [1.0, 3.0, 5.0],
            "stick_slip": [True, False, True],
        }
    )
    a = analysis.aggregate(rows).set_index(["K", "V"])
    assert a.loc[(1, 1), "max_tension_N"] == 2.0
    assert a.loc[(1, 1), "max_tension_N_sd"] == pytest.approx(np.sqrt(2.0))
    assert a.loc[(1, 1), "n"] == 2 and a.loc[(2, 1), "n"] == 1
    # a measure undefined in one drag: its own count says from how many packings it is
    rows["traverse_time_s"] = [0.5, np.nan, 0.7]
    a = analysis.aggregate(rows).set_index(["K", "V"])
    assert a.loc[(1, 1), "traverse_time_s_n"] == 1 and a.loc[(1, 1), "n"] == 2
    assert a.loc[(1, 1), "stick_slip"] == 0.5

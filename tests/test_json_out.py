import json
import math

import numpy as np

from loadshare.json_out import nonfinite_to_null


def test_nonfinite_floats_become_null_at_any_depth_and_finite_values_stay():
    figures = {"a": math.nan, "b": [1.5, math.inf, {"c": -math.inf, "d": 2}], "e": (np.float64("nan"), "x")}
    clean = nonfinite_to_null(figures)
    assert clean == {"a": None, "b": [1.5, None, {"c": None, "d": 2}], "e": [None, "x"]}
    json.dumps(clean, allow_nan=False)  # strict JSON now accepts it

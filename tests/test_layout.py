"""The step loop's per-channel tuples: each one holds every row of its matrix, in order."""

from __future__ import annotations

import numpy as np
import pytest

from ftsmc.core.layout import N_COEFFS, N_GAINS, coeffs_of, gains_of
from ftsmc.core.metrics import N_LIM, limits_of
from ftsmc.core.plants import N_PLANT_PARAMS, param_tuple


@pytest.mark.parametrize("to_tuple, rows", [(gains_of, N_GAINS), (coeffs_of, N_COEFFS), (limits_of, N_LIM)])
def test_a_channels_tuple_is_its_column(to_tuple, rows: int) -> None:
    matrix = np.arange(rows * 2, dtype=np.float64).reshape(rows, 2)
    for c in (0, 1):
        assert to_tuple(matrix, c) == tuple(matrix[:, c])


def test_the_parameter_tuple_is_the_packed_vector() -> None:
    p = np.arange(N_PLANT_PARAMS, dtype=np.float64) + 0.5
    assert param_tuple(p) == tuple(p)

"""csv_text writes what pandas' to_csv(index=False) writes, byte for byte, for the
reports' dtypes (float64, int64, bool, string), edge values included."""

import numpy as np
import pandas as pd
import pytest

from footforce.benchmarks.reports import csv_text


def tricky_table(rows: int) -> pd.DataFrame:
    """``rows`` rows of every dtype, with signed zeros, NaN, infinities, tiny and huge
    floats, repeated values, and text needing quotes (commas, quotes, line breaks, a
    carriage return), empty and missing."""
    rng = np.random.default_rng(0)
    specials = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 1e-300, -5e-324, 1.7e308,
                         0.1 + 0.2, 1.0, -1.0, 123456789.125])
    floats = np.where(rng.random(rows) < 0.5, rng.choice(specials, rows),
                      rng.normal(size=rows) * 10.0 ** rng.integers(-8, 8, rows))
    words = ["qp-force", "a,b", 'say "hi"', "two\nlines", "cr\rhere", "", " pad ", "min-power"]
    text = pd.array(rng.choice(words, rows), dtype="string")
    text[rng.random(rows) < 0.1] = pd.NA
    return pd.DataFrame({
        "t_s": np.repeat(np.linspace(0.0, 1.0, (rows + 3) // 4), 4)[:rows],
        "name, with comma": text,
        "joint": rng.integers(-3, 10**12, rows),
        "stance": rng.random(rows) < 0.5,
        "value_N": floats,
    }).astype({"joint": "int64"})


@pytest.mark.parametrize("rows", [0, 1, 7, 3000])
def test_csv_text_is_to_csv(rows):
    table = tricky_table(rows)
    assert csv_text(table) == table.to_csv(index=False)


@pytest.mark.parametrize("column", ["t_s", "name, with comma", "joint", "stance", "value_N"])
def test_csv_text_of_one_column_is_to_csv(column):
    table = tricky_table(50)[[column]]
    assert csv_text(table) == table.to_csv(index=False)

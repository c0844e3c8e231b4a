"""The record's column enum and its list of names agree, and every column has a unit."""

from mmtele.experiment.record import COLUMNS, N_COLUMNS, UNITS, Col


def test_col_enum_matches_the_column_names() -> None:
    assert [c.name for c in Col] == [name.upper() for name in COLUMNS]
    assert [int(c) for c in Col] == list(range(N_COLUMNS))
    assert set(UNITS) == set(COLUMNS) and all(UNITS.values())

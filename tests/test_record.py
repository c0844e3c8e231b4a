"""The record's column enum and its list of names agree, and every column has a unit."""

from mmtele.record import COLUMNS, N_COLUMNS, UNITS, Col


def test_col_enum_matches_the_column_names() -> None:
    assert [c.name for c in Col] == [name.upper() for name in COLUMNS]
    assert [int(c) for c in Col] == list(range(N_COLUMNS))
    assert set(UNITS) == set(COLUMNS) and all(UNITS.values())


def test_the_sequence_columns_show_the_links_delay() -> None:
    """Under a constant 50 ms each way, the command followed at tick k is the one sent at k - 50,
    and the parameters rendered are the newest packet sent 50 or more ticks before."""
    import numpy as np

    from mmtele.scenario import load_scenario
    from mmtele.simulation import build

    sim = build(load_scenario("teleop"))
    sim.advance(2000)
    r = sim.record[:2000]
    k = np.arange(2000)
    cmd_tx, cmd_rx = r[:, Col.SEQ_CMD_TX], r[:, Col.SEQ_CMD_RX]
    assert np.array_equal(cmd_tx, k)
    assert np.all(np.isnan(cmd_rx[:50])) and np.array_equal(cmd_rx[50:], k[50:] - 50)
    par_tx, par_rx = r[:, Col.SEQ_PARAM_TX], r[:, Col.SEQ_PARAM_RX]
    sent_at = {int(q): int(t) for t, q in zip(k, par_tx, strict=True) if np.isfinite(q)}
    for t in range(60, 2000):
        newest = max(q for q, ts in sent_at.items() if ts <= t - 50)
        assert par_rx[t] == newest, t


def test_the_column_dictionary_page_is_the_codes() -> None:
    from pathlib import Path

    from mmtele.record import _SPEC, COLUMNS, MEANING, dictionary_markdown

    assert set(MEANING) == {name for name, _, _ in _SPEC}  # every column has its meaning
    page = (Path(__file__).resolve().parents[1] / "docs" / "columns.md").read_text()
    assert page.endswith(dictionary_markdown())
    assert f"and {len(COLUMNS)} columns" in page

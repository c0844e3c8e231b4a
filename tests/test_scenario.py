"""Scenario validation: every bad file fails with a message that names what is wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from mmtele.errors import ScenarioError
from mmtele.scenario import list_scenarios, load_scenario, scenario_from_dict
from mmtele.units import parse_quantity


def _write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_shipped_scenarios_load() -> None:
    names = set(list_scenarios())
    assert {"paper", "paper-squeeze", "paper-rigid"} <= names
    paper = load_scenario("paper")
    assert paper.duration == 150.0 and paper.n_ticks == 150_000
    assert paper.object.mass == pytest.approx(0.305)
    assert paper.operator.hold_width == pytest.approx(0.054)
    squeeze = load_scenario("paper-squeeze")
    assert squeeze.operator.grip and squeeze.operator.motion == paper.operator.motion
    rigid = load_scenario("paper-rigid")
    assert rigid.object.shift is False and rigid.object.contact.K > 50 * paper.object.contact.K


def test_units_convert_to_si() -> None:
    assert parse_quantity("305 g", "mass") == pytest.approx(0.305)
    assert parse_quantity("50 ms", "time") == pytest.approx(0.05)
    assert parse_quantity("1.5e-3", "length") == pytest.approx(1.5e-3)
    assert parse_quantity(2, "frequency") == 2.0


@pytest.mark.parametrize(
    "text, expected",
    [
        ("name: a\nobject: {mass: 0.3, colour: red}\n", r"object.colour: unknown key 'colour'"),
        ("name: a\nbogus: 1\n", r"unknown key 'bogus'"),
        ("name: a\nobject: {mass: -1}\n", r"object.mass: Input should be greater than 0"),
        ("name: a\nobject: {mass: 3 m}\n", r"object.mass: unit 'm' is not a unit of mass"),
        ("name: a\nchannel: {forward: {delay: 20 kg}}\n", r"channel.forward.delay: unit 'kg'"),
        ("name: a\nchannel: {forward: {delay: 10 ms, vary: 20 ms}}\n", r"vary .* must not exceed"),
        ("name: a\nchannel: {backward: {loss: 1.0}}\n", r"channel.backward.loss"),
        ("name: a\nduration: fast\n", r"duration: expected a time"),
        ("name: a\nobject: {contact: {n: 7}}\n", r"object.contact.n: Input should be less than"),
        ("name: a\nestimation: {flexible: {forgetting: 1.2}}\n",
         r"estimation.flexible.forgetting"),
        ("name: a\noperator: {hold_width: 70 mm}\n", r"operator.hold_width: 0.07 m must be below"),
        ("name: a\nduration: 10\noperator: {motion: [{start: 5, duration: 10, frequency: 1, "
         "amplitude: [0.01, 0.01]}]}\n", r"operator.motion\[0\]: ends at 15"),
        ("name: a\nobject: {contact: {K: 1.0e9}}\n", r"stiffest mode"),
        ("name: a\nsensors: {finger_force: {rate: 300 Hz}}\n", r"must divide the base rate"),
        ("name: a\nsensors: {finger_force: {range: [5, 1]}}\n", r"lo < hi"),
        ("name: a\nsignals: {cutoff: 800 Hz}\n", r"below Nyquist"),
        ("name: a\nanalysis: {inertial_windows: {fast: [10, 200]}}\n",
         r"analysis.inertial_windows.fast"),
        ("name: a\nseed: -3\n", r"seed: Input should be greater than or equal to 0"),
    ],
)
def test_bad_scenarios_are_rejected_by_name(tmp_path: Path, text: str, expected: str) -> None:
    with pytest.raises(ScenarioError, match=expected):
        load_scenario(_write(tmp_path, text))


def test_broken_files_are_rejected(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="not valid YAML at line 3"):
        load_scenario(_write(tmp_path, "name: a\nobject: {mass: [\n"))
    with pytest.raises(ScenarioError, match="must be a mapping"):
        load_scenario(_write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "missing.yaml")
    with pytest.raises(ScenarioError, match="no scenario named 'nope'.*paper"):
        load_scenario("nope")


def test_base_and_overrides_merge(tmp_path: Path) -> None:
    p = _write(tmp_path, "base: paper\nname: mine\nchannel: {forward: {delay: 200 ms}}\n")
    sc = load_scenario(p, ["object.mass=0.5", "seed=9"])
    assert sc.name == "mine" and sc.seed == 9 and sc.object.mass == 0.5
    assert sc.channel.forward.delay == pytest.approx(0.2)
    assert sc.channel.backward.delay == pytest.approx(0.05)  # from the defaults
    assert len(sc.operator.motion) == 2  # from paper
    with pytest.raises(ScenarioError, match="key.sub=value"):
        load_scenario(p, ["object.mass"])
    cyc = _write(tmp_path, "base: cyc\nname: cyc\n", "cyc.yaml")
    with pytest.raises(ScenarioError, match="too deep"):
        load_scenario(cyc)


def test_scenario_is_frozen_and_carries_its_seed() -> None:
    sc = scenario_from_dict({"name": "x", "seed": 4})
    assert sc.seed == 4
    with pytest.raises(Exception, match="frozen"):
        sc.seed = 5  # type: ignore[misc]


def test_override_replaces_a_mapping_whole() -> None:
    sc = load_scenario("paper", ["duration=5", "operator.motion=[]",
                                 "analysis.inertial_windows={}", "analysis.flexible_windows={}"])
    assert sc.windows("inertial") == {"all": (0.0, 5.0)}
    assert sc.operator.hold_width == pytest.approx(0.054)  # siblings untouched


def test_a_sensor_given_in_part_keeps_its_defaults() -> None:
    sc = load_scenario("paper", ["sensors.wrist_wrench.bias=[0.02, -0.02, 0.05]"])
    assert sc.sensors.wrist_wrench.noise == (0.03, 0.03, 0.03)
    assert sc.sensors.wrist_wrench.bias == (0.02, -0.02, 0.05)
    assert sc.sensors.finger_force.noise == 0.01


def test_the_safety_section_is_checked() -> None:
    sc = load_scenario("paper", ["safety.acceleration_max=500 mm/s^2",
                                 "safety.finger_force_max=40 N"])
    assert sc.safety.acceleration_max == pytest.approx(0.5) and sc.safety.finger_force_max == 40.0
    for bad, says in (("safety.workspace_hi=[0.4, 0.5, 0.9]", "outside the workspace"),
                      ("safety.workspace_lo=[0.9, -0.5, 0.0]", "must lie below"),
                      ("safety.speed_max=5 N", "not a unit of velocity"),
                      ("safety.stop_deceleration=0", "greater than 0"),
                      ("safety.reflex=1", "reflex")):
        with pytest.raises(ScenarioError, match=says):
            load_scenario("paper", [bad])


@pytest.mark.parametrize("override", [
    "robot.start_position=[.nan, 0, 0.35]", "sensors.wrist_wrench.bias=[.inf, 0, 0]",
    "sensors.finger_force.noise=.inf", "safety.clock_tolerance=.nan",
    "operator.motion=[{start: 2, duration: 26, frequency: 0.5, amplitude: [0.05, 0.05], "
    "phase: [.nan, 0]}]"])
def test_nan_and_infinity_are_refused_by_name(override: str) -> None:
    key = override.split("=")[0]
    with pytest.raises(ScenarioError, match="finite number") as exc:
        load_scenario("paper", [override])
    assert key.split(".")[0] in str(exc.value)


def test_the_old_master_key_loads_with_a_deprecation_and_not_beside_its_new_name(
        tmp_path: Path) -> None:
    with pytest.warns(FutureWarning, match="'master' is now 'operator_side'"):
        sc = load_scenario("paper", ["master.grip_force_limit=6"])
    assert sc.operator_side.grip_force_limit == 6.0
    old = tmp_path / "old.yaml"
    old.write_text("base: paper\nmaster: {architecture: wave, operator: hand}\n")
    with pytest.warns(FutureWarning, match="key 'master' is now 'operator_side'"):
        assert load_scenario(old).operator_side.architecture == "wave"
    both = tmp_path / "both.yaml"
    both.write_text("base: paper\nmaster: {fade_time: 1}\noperator_side: {fade_time: 2}\n")
    with pytest.raises(ScenarioError, match="'master' is the old name of 'operator_side'"):
        load_scenario(both)


def test_an_older_runs_device_columns_are_read_under_their_new_names(tmp_path: Path) -> None:
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from mmtele.analysis.source import ParquetSource

    pq.write_table(pa.table({"t": [0.0, 0.001], "w_grip_master": [0.05, 0.04],
                             "a_hand_y_master": [1.0, 2.0], "E_pc_master": [0.0, 0.1]}),
                   tmp_path / "old.parquet")
    src = ParquetSource(tmp_path / "old.parquet")
    assert src.columns == ("t", "w_grip_dev", "a_hand_y_dev", "E_pc_render")
    assert np.array_equal(src.load(("a_hand_y_dev", "w_grip_dev")), [[1.0, 0.05], [2.0, 0.04]])

"""The README: its scenario example loads, its commands parse and name their extras, and the
wheel it installs carries the scenarios."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from mmtele.scenario import load_scenario

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_scenario_example_loads(tmp_path: Path) -> None:
    blocks = re.findall(r"```yaml\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert blocks, "README has no yaml example"
    for i, block in enumerate(blocks):
        path = tmp_path / f"example{i}.yaml"
        path.write_text(block, encoding="utf-8")
        sc = load_scenario(path)
        assert sc.name == yaml.safe_load(block)["name"]


def _readme_commands() -> list[tuple[str, list[str]]]:
    """``(command line, extras)`` of every row of the README's command table."""
    rows = re.findall(r"^\| `(mmtele [^`]*|\.\.\. [^`]*)`[^|]*\| [^|]* \| ([a-z0-9`, -]*?) *\|$",
                      README.read_text(encoding="utf-8"), re.M)
    assert len(rows) >= 10, rows
    return [(line, sorted(re.findall(r"[a-z][a-z0-9-]*", extras))) for line, extras in rows]


def _concrete(line: str) -> list[str]:
    """A README command line as argv: its metavariables filled in, optional parts dropped."""
    line = line.split(" / ")[0]
    line = re.sub(r"\[--set [^\]]*\]", "--set seed=2", line)
    line = re.sub(r"\[--seeds N\]", "--seeds 2", line)
    line = re.sub(r"\[SCENARIO\]", "paper", line)
    line = re.sub(r"\[--out DIR\]", "--out DIR", line)
    return line.replace("RUN_DIR", "runs/paper").replace("PORT", "8765").split()[1:]


def test_every_readme_command_parses_and_names_its_extra() -> None:
    from mmtele.cli import build_parser
    from mmtele.extras import needed

    parser = build_parser()
    for line, extras in _readme_commands():
        argv = (["operator", "--foxglove", "8765"] if line.startswith("...")
                else _concrete(line))
        args = parser.parse_args(argv)  # every option the README shows exists
        bag = args.command == "replay" and "/bag" in args.source  # a bag not on this disk
        got = sorted({e for e, _ in needed(args)} | ({"bag"} if bag else set()))
        if line.startswith("..."):  # an option on a live side, which needs live besides
            assert got == sorted({*extras, "live"}), (line, got)
        else:
            assert got == extras, (line, got)


def test_make_run_installs_every_extra_the_readme_names() -> None:
    from mmtele.extras import EXTRAS

    make = (README.parent / "Makefile").read_text(encoding="utf-8")
    base = re.search(r"pip install --quiet -e '\.\[([a-z0-9,-]+)\]'", make)
    assert base is not None
    named = {extra for _, extras in _readme_commands() for extra in extras}
    assert named <= set(base.group(1).split(",")) and named <= set(EXTRAS)


def test_an_installed_wheel_carries_the_scenarios(tmp_path: Path) -> None:
    """``pip wheel .``, unpacked away from the clone: from another directory, ``paper`` is
    found among the wheel's own files, and the studies' and the sweeps' specs are in it, so
    every file the README's commands name (``mujoco-short``, ``delay-methods``) comes with an
    install."""
    import subprocess
    import sys
    import zipfile

    root = README.parent
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w",
                        str(tmp_path / "w"), str(root)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    (wheel,) = (tmp_path / "w").glob("mmtele-*.whl")
    with zipfile.ZipFile(wheel) as z:
        shipped = {n for n in z.namelist() if n.startswith("mmtele/scenarios/")}
        specs = {n for n in z.namelist() if n.startswith("mmtele/studies/specs/")}
        sweeps = {n for n in z.namelist() if n.startswith("mmtele/sweeps/specs/")}
        z.extractall(tmp_path / "site")
    assert {f"mmtele/scenarios/{p.name}" for p in (root / "scenarios").glob("*.yaml")} == shipped
    assert specs == {"mmtele/studies/specs/estimators.yaml", "mmtele/studies/specs/delay.yaml"}
    assert sweeps == {"mmtele/sweeps/specs/delay-methods.yaml"}
    assert "mmtele/scenarios/mujoco-short.yaml" in shipped
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = ("import mmtele.scenario as s; p = s.find_scenario('paper'); "
            "print(p); print(s.load_scenario('paper').name); "
            "import mmtele.sweeps.spec as w; print(w.load_spec(w.find_spec('delay-methods')).name)")
    r = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, capture_output=True,
                       text=True, env={"PYTHONPATH": str(tmp_path / "site"), "PATH": ""})
    assert r.returncode == 0, r.stderr
    found, name, sweep = r.stdout.split()
    assert Path(found).is_relative_to(tmp_path / "site") and name == "paper"
    assert sweep == "delay-methods"


def test_a_sweep_spec_is_a_file_or_a_shipped_name(tmp_path: Path) -> None:
    import pytest

    from mmtele.sweeps.spec import SweepError, find_spec, load_spec

    assert load_spec(find_spec("delay-methods")).name == "delay-methods"
    own = tmp_path / "mine.yaml"
    assert find_spec(str(own)) == own  # a path stays a path, even one not yet written
    with pytest.raises(SweepError, match=r"no sweep spec 'nosuch'.*delay-methods"):
        find_spec("nosuch")


def test_the_readmes_column_count_and_the_documented_topics_are_the_codes() -> None:
    from mmtele.bag.messages import TOPIC_BY_NAME
    from mmtele.record import COLUMNS

    claimed = re.search(r"\((\d+) columns", README.read_text(encoding="utf-8"))
    assert claimed is not None and int(claimed.group(1)) == len(COLUMNS)
    runtime = (README.parent / "docs" / "runtime.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `(/[A-Za-z_/]+)` \|", runtime, re.M))
    assert documented == set(TOPIC_BY_NAME)


def _readme_row(label: str) -> list[str]:
    """The cells of the README's table row that starts with ``label``."""
    for line in README.read_text(encoding="utf-8").splitlines():
        if line.startswith(f"| {label} |"):
            return [c.strip() for c in line.strip().strip("|").split("|")]
    raise AssertionError(f"the README has no row {label!r}")


def _num(text: str) -> float:
    return float(text.replace("−", "-").split()[0].rstrip("%"))


def test_the_readmes_paper_figures_are_a_paper_runs(tmp_path: Path) -> None:
    """The README's tables of ``make run``: each figure against a ``paper`` run of this code,
    to the digits printed; the size per simulated minute of its Parquet; the robust pair's final
    K and n (in front in ``paper``)."""
    from mmtele.analysis.summary import compute_metrics
    from mmtele.analysis.timeseries import TimeseriesWriter
    from mmtele.simulation import build

    # the thesis's set in front, as paper runs it beside (the same to the bit, test_beside.py)
    sc = load_scenario("paper", ["estimation.flexible={method: thesis}",
                                 "estimation.inertial={method: thesis, m0: 305 g}",
                                 "estimation.beside=null"])
    r = build(sc).run()
    m = compute_metrics(r.record, r.columns, sc, r.counters)
    ix, fl = m["inertial"]["x"], m["flexible"]
    for label, sec, w in (("inertial (x), fast band", ix, "fast"),
                          ("inertial (x), slow band", ix, "slow"),
                          ("flexible, fast band", fl, "fast"), ("flexible, slow band", fl, "slow")):
        cells = _readme_row(label)
        assert _num(cells[1]) == round(sec[w]["variation_explained_vs_measured_pct"], 1)
        assert _num(cells[2]) == round(sec[w]["variation_explained_vs_true_pct"], 1)
        assert _num(cells[4]) == round(sec[w]["mean_error_vs_measured_pct"], 2)
    assert _num(_readme_row("mass convergence (±5 %)")[4]) == round(ix["mass_convergence_s"], 2)
    robust = load_scenario("paper", ["estimation.beside=null"])  # mmtele's pair in front
    rb = build(robust).run()
    mb = compute_metrics(rb.record, rb.columns, robust, rb.counters)
    path = tmp_path / "timeseries.parquet"
    w = TimeseriesWriter(path, rb.columns)
    w.append(rb.record)
    w.close()
    per_min = path.stat().st_size / 1e6 / (sc.duration / 60.0)
    said = re.search(r"\(([\d.]+) MB per simulated minute for `paper`\)",
                     README.read_text(encoding="utf-8"))
    assert said and abs(float(said.group(1)) - per_min) <= 0.05 + 1e-9
    refused = m["counters"]["params_refused"]
    share = sum(refused.values()) / m["counters"]["link_backward"]["delivered"]
    said = re.search(r"refused (\d+) % of them and the operator\s+felt no finger force for "
                     r"(\d+) % of the run", README.read_text(encoding="utf-8"))
    assert said and int(said.group(1)) == round(100 * share)
    assert int(said.group(2)) == round(100 * m["felt"]["finger_zero_fraction"])
    felt = mb["felt"]["finger"]
    for label, key in (("finger force: variation followed, vs the sensor's reading",
                        "followed_at_lag_pct"),
                       ("the most the sensor's noise (0.01 N) lets a reading show",
                        "noise_ceiling_pct"),
                       ("finger force: vs the simulator's true force",
                        "followed_vs_true_at_lag_pct"),
                       ("the contact model alone, without the shift load",
                        "contact_only_followed_at_lag_pct")):
        cells = _readme_row(label)
        for cell, w in zip(cells[1:], ("fast", "slow"), strict=True):
            assert _num(cell) == round(felt[w][key], 1) + 0.0, (label, w)
    assert felt["fast"]["followed_at_lag_pct"] >= 90.0  # issue 27's target for the flagship
    assert mb["felt"]["finger_zero_last_s"] < 0.1  # only before the first packet
    k, n = _readme_row("final K, n")[2].split(",")
    assert _num(k) == float(f"{mb['flexible']['K_final']:.4g}")
    assert _num(n) == float(f"{mb['flexible']['n_final']:.4g}")


def test_the_security_pages_figures_are_the_codes() -> None:
    # each figure docs/security.md gives for a rule is the constant or default the code uses
    from mmtele.runtime.commands import STALL
    from mmtele.runtime.handshake import COOKIE_LIFE, RETRY, WELCOME_GAP
    from mmtele.scenario import load_scenario

    text = (README.parent / "docs" / "security.md").read_text(encoding="utf-8")
    m = load_scenario("live").operator_side
    dt = load_scenario("live").dt
    said = {
        f"`operator_side.grip_force_rate_max` ({m.grip_force_rate_max:g} N/s: "
        f"{m.grip_force_rate_max * dt:g} N per 1 ms tick)",
        f"`operator_side.hand_force_rate_max` ({m.hand_force_rate_max:g} N/s: "
        f"{m.hand_force_rate_max * dt:g} N per tick)",
        f"at most one every {WELCOME_GAP * 1e3:g} ms (`WELCOME_GAP`; an operator asks every "
        f"{RETRY * 1e3:g} ms)",
        f"within {COOKIE_LIFE:g} s (`COOKIE_LIFE`)",
        f"has not grown for {STALL:g} s",
        "checks the device moved 0.2 N per tick",
    }
    for phrase in said:
        assert phrase in " ".join(text.split()), phrase

"""Objects that relax: the Maxwell branch against its closed form, the plant's energy with it, the
relaxing estimator's bank on records with a known branch, and the choice of the contact class by
evidence."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mmtele.errors import ScenarioError
from mmtele.estimation.info_rls import HOLD_DATA_ARMED, IRConfig
from mmtele.estimation.relaxing import (
    BANK_EVERY,
    N_BANK,
    TAU_BANK,
    relax_bank,
    relax_confidence,
    relax_fit,
    relax_memory,
    relax_physical,
)
from mmtele.estimation.selection import (
    STREAK,
    STRETCH,
    WARMUP,
    select_add,
    select_chosen,
    select_state,
)
from mmtele.models.relaxing import N_GRID, TAU_GRID, branch_step, relaxing_force, strain_at
from mmtele.physics.plant import (
    N_TRUTH,
    PlantParams,
    Truth,
    X,
    plant_energy,
    plant_init,
    plant_step,
)
from mmtele.scenario import load_scenario, scenario_from_dict
from mmtele.seam import N_RCMD, RobotCommand

H = 1e-3
K, B, N = 8.0e4, 2.4e4, 1.5


def test_a_held_step_relaxes_as_its_closed_form() -> None:
    """A step of penetration held: q(t) = q0 exp(-t / tau), and q0 = k tau (1 - a) xdot for the
    tick that made the step (the exact update with the rate held)."""
    k, tau, dx = 3000.0, 2.0, 1e-3
    q = branch_step(0.0, 0.003, dx / H, k, tau, H)  # one tick of rate dx / h
    a = math.exp(-H / tau)
    assert q == pytest.approx(k * tau * (1.0 - a) * dx / H, rel=1e-14)
    assert q == pytest.approx(k * dx, rel=H / tau)  # k dx, less the step's own relaxation
    q0 = q
    for _ in range(2000):
        q = branch_step(q, 0.003, 0.0, k, tau, H)
    assert q == pytest.approx(q0 * math.exp(-2000 * H / tau), rel=1e-12)
    # out of contact the branch recovers, undriven, at the same rate
    assert branch_step(q, -1e-4, -0.1, k, tau, H) == pytest.approx(q * a, rel=1e-14)


def test_the_relaxing_contact_never_pulls() -> None:
    rng = np.random.default_rng(3)
    for _ in range(2000):
        x, xdot, q = rng.normal(0.002, 0.003), rng.normal(0.0, 0.05), rng.normal(0.0, 10.0)
        f = relaxing_force(0, x, xdot, K, B, N, q)
        assert f >= 0.0
        if x <= 0.0:
            assert f == 0.0


def _plant(k_r: float, tau: float, damping: float = 0.0, shift: float = 1.0) -> PlantParams:
    return PlantParams(ee_mass=2.0, obj_mass=0.305, w0=0.06, contact=0, K=K, B=damping, n=N,
                       shift_free=shift, mu=0.8, k_t=2e4, c_t=0.0, g_x=0.0, g_y=0.0, g_z=0.0,
                       k_r1=k_r, tau_r1=tau)


def test_the_plant_with_a_relaxing_branch_only_loses_energy() -> None:
    """The object knocked along the closing axis between held fingers, every damping off but the
    branch's dashpot: the plant's energy (with the branch's springs) falls and never rises by
    more than the integrator's O(h) ripple; without the branch it is kept. (Driven by the
    step's starting rates instead of the rates the positions moved with, the branch's spring ran
    ahead of the positions and this knock's energy grew a million times in two seconds.)"""
    cmd = np.zeros(N_RCMD)
    tr = np.zeros(N_TRUTH)
    drops = {}
    for k_r in (0.0, 3000.0):
        p = _plant(k_r, 0.5)
        x = plant_init(p, np.zeros(3), 0.054, 3000.0)
        x[X.V_O + 1] = 0.05  # a knock along the closing axis
        p_cmd = x[X.P_EE:X.P_EE + 3].copy()
        e = [plant_energy(x, p_cmd, 3000.0, p)]
        for _ in range(3000):
            f_ctrl = 3000.0 * (p_cmd - x[X.P_EE:X.P_EE + 3])
            cmd[RobotCommand.F_CTRL:RobotCommand.F_CTRL + 3] = f_ctrl
            plant_step(x, cmd, p, H, tr)
            e.append(plant_energy(x, p_cmd, 3000.0, p))
        e_arr = np.array(e)
        ripple = 0.02 * e_arr[0]
        assert np.all(np.diff(np.maximum.accumulate(e_arr)) <= ripple)
        assert e_arr.max() <= e_arr[0] + ripple
        drops[k_r] = e_arr[0] - e_arr[-200:].mean()
    assert drops[3000.0] > 0.3 * (drops[3000.0] + abs(drops[0.0]))  # the dashpot dissipated
    assert abs(drops[0.0]) < 0.02 * e_arr[0]


def _hold_and_release(tau: float, k_r: float, n: int = 70000,
                      seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The relax-hold protocol on the contact alone: 3 mm held, 1.5 mm more over 0.3 s at 10 s
    and at 40 s, each held 20 s; force noise 0.01 N."""
    t = np.arange(n) * H

    def env(tt: np.ndarray) -> np.ndarray:
        e = np.zeros_like(tt)
        inside = (tt >= 0.0) & (tt <= 20.0)
        e[inside] = 1.0
        for r in (tt, 20.0 - tt):
            m = inside & (r < 0.3)
            u = r[m] / 0.3
            e[m] = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
        return e

    x = 0.003 + 0.0015 * (env(t - 10.0) + env(t - 40.0))
    xd = np.gradient(x, H)
    q, F = 0.0, np.zeros(n)
    for i in range(n):
        F[i] = relaxing_force(0, x[i], xd[i], K, B, N, q)
        q = branch_step(q, x[i], xd[i], k_r, tau, H)
    return x, xd, F + 0.01 * np.random.default_rng(seed).standard_normal(n)


def _fit(x: np.ndarray, xd: np.ndarray, F: np.ndarray, lam: float = 0.99995):  # type: ignore[no-untyped-def]
    bank = relax_bank(50.0, 5.0, 1.3, 0.01)  # the thesis's guess, as the scenarios start
    br = relax_memory(50.0, 5.0, 1.3)
    cfg = IRConfig(lam=lam**BANK_EVERY, sigma2=1e-4, tol=0.05, dead_zone=0.0, step_max=0.25,
                   tol_step=0.5, reset_threshold=100.0, hold=HOLD_DATA_ARMED)
    relax_fit(bank, cfg, br, TAU_BANK, x, xd, F, H)
    return relax_physical(br), relax_confidence(bank, cfg, br, N_BANK)


@pytest.mark.parametrize("tau", [0.5, 2.0, 6.0])
def test_the_bank_finds_a_branch_from_the_thesis_guess(tau: float) -> None:
    """Branches of 0.5, 2 and 6 s, none on a member (the bank is 0.2 x 2^(m/2) s): K, n and k_r
    within 2 %, tau within 5 %, each flagged only inside its deviation's reach; B, which the
    ramps barely excite, is not claimed unless it is right."""
    est, conf = _fit(*_hold_and_release(tau, 3000.0))
    K_h, B_h, n_h, k_h, tau_h = est
    sK, sB, sn, sk, stau, flags = conf
    assert K_h == pytest.approx(K, rel=0.02)
    assert n_h == pytest.approx(N, rel=0.005)
    assert k_h == pytest.approx(3000.0, rel=0.02)
    assert tau_h == pytest.approx(tau, rel=0.05)
    for bit, est, truth, sd in ((0, K_h, K, sK), (1, B_h, B, sB), (2, n_h, N, sn),
                                (4, k_h, 3000.0, sk), (5, tau_h, tau, stau)):
        if flags >> bit & 1:
            assert abs(est - truth) <= 0.05 * truth, (bit, est, truth, sd)
    assert flags >> 4 & 1 and flags >> 5 & 1  # the branch itself is identified


def test_the_bank_claims_no_branch_on_an_object_that_does_not_relax() -> None:
    (K_h, _, n_h, k_h, _), (_, _, _, sk, _, flags) = _fit(*_hold_and_release(2.0, 0.0))
    assert K_h == pytest.approx(K, rel=0.01)
    assert n_h == pytest.approx(N, rel=0.005)
    assert abs(k_h) < 5.0  # N/m, against the 3000 of a relaxing block
    assert not flags >> 5 & 1  # no time constant claimed for a branch that is not there


def test_the_choice_follows_the_evidence_with_hysteresis() -> None:
    """Warm-up stretches do not count; a tie keeps the incumbent; one stretch in which the
    incumbent fails badly does not flip the choice; a challenger whose errors are half the
    incumbent's, stretch after stretch, wins after STREAK of them."""
    sel = select_state(3, 0)
    F = 10.0
    preds = np.array([F, F, F])

    def stretch(errors: tuple[float, float, float]) -> None:
        for _ in range(STRETCH):
            select_add(sel, F, preds + np.array(errors), 1e-4)

    for _ in range(WARMUP):  # the warm-up: class 1 far better, and it does not count
        stretch((1.0, 0.0, 1.0))
    assert select_chosen(sel) == 0
    for _ in range(20):  # a tie, everything predicting to the noise: the incumbent holds
        stretch((0.0, 0.0, 0.0))
    assert select_chosen(sel) == 0
    stretch((3.0, 0.0, 3.0))  # one stretch in which the incumbent is far off
    for _ in range(10):
        stretch((0.0, 0.0, 0.0))
    assert select_chosen(sel) == 0
    switched_after = None
    for k in range(1, 2 * STREAK + 2):  # class 2 predicts with half the error of the others
        stretch((0.1, 0.1, 0.05))
        if select_chosen(sel) == 2:
            switched_after = k
            break
    assert switched_after is not None and switched_after >= STREAK


def test_relaxing_keys_are_checked() -> None:
    base = {"name": "x", "duration": 10.0}
    for relax, what in (([{"k": -1.0, "tau": 1.0}], "relax.0.k"),
                        ([{"k": 1000.0, "tau": 0.01}], "relax.0.tau"),
                        ([{"k": 1.0, "tau": 1.0}] * 3, "relax"),
                        ([{"k": 1.0, "tau": 1.0, "c": 2.0}], "relax.0.c")):
        with pytest.raises(ScenarioError, match=what.replace(".", r"\.")):
            scenario_from_dict({**base, "object": {"contact": {"relax": relax}}})
    grip = {"start": 1.0, "duration": 4.0, "amplitude": 0.003}
    with pytest.raises(ScenarioError, match="needs a frequency"):
        scenario_from_dict({**base, "operator": {"grip": [grip]}})
    with pytest.raises(ScenarioError, match="has no frequency"):
        scenario_from_dict({**base, "operator": {"grip": [{**grip, "shape": "hold",
                                                           "frequency": 1.0}]}})


def test_the_shipped_relaxing_scenarios_load() -> None:
    for name in ("paper-relax", "relax-hold"):
        sc = load_scenario(name)
        assert [(b.k, b.tau) for b in sc.object.contact.relax] == [(3000.0, 2.0)]
        assert sc.estimation.flexible.method == "select"
    assert load_scenario("relax-hold").operator.grip[0].shape == "hold"


def test_the_plant_reports_the_branch_force() -> None:
    p = _plant(3000.0, 2.0, damping=B, shift=0.0)
    x = plant_init(p, np.zeros(3), 0.054, 3000.0)
    cmd = np.zeros(N_RCMD)
    tr = np.zeros(N_TRUTH)
    cmd[RobotCommand.WDOT] = -0.1  # close 1 mm in 10 ms
    for _ in range(10):
        plant_step(x, cmd, p, H, tr)
    cmd[RobotCommand.WDOT] = 0.0
    plant_step(x, cmd, p, H, tr)
    assert tr[Truth.F1_RELAX] == pytest.approx(x[X.Q1] / math.exp(-H / 2.0), rel=1e-9)
    assert tr[Truth.F1_RELAX] > 0.9 * 3000.0 * 0.5e-3


def _doc_row(command: str) -> list[str]:
    page = (Path(__file__).resolve().parents[1] / "docs" / "estimation.md").read_text()
    for line in page.splitlines():
        if line.startswith(f"| `{command}` |"):
            return [c.strip() for c in line.strip("|").split("|")]
    raise AssertionError(f"docs/estimation.md has no row for {command}")


def _pct(v: float, digits: int = 1) -> str:
    return f"{100.0 * v:.{digits}f} %".replace("-", "\u2212")


def check_doc_row(command: str, scenario: str, overrides: list[str], tmp: Path) -> None:
    """The row of docs/estimation.md's relaxing table for ``command`` is its run's."""
    from mmtele import api

    m = api.run(scenario, overrides, tmp / scenario).metrics
    cells = _doc_row(command)
    mc = m["model_choice"]
    final = mc["final"]
    name = {"relaxing": "relaxing", "hunt_crossley": "Hunt\u2013Crossley"}[final]
    said = f"{name} {_pct(mc['chosen_share'][final])}"
    if mc["switches"]:
        said += f", from {mc['switches'][-1]['t_s']:.1f} s"
    assert cells[1] == said
    ev = mc["evidence"]
    assert cells[2] == " / ".join(_pct(ev[c]["median"]) for c in
                                  (final, "hunt_crossley", "kelvin_voigt"))
    relax = m.get("relaxation")
    if relax and final == "relaxing":
        assert cells[3] == f"{relax['k_final']:.0f} N/m ({relax['k_error_pct']:+.2f} %)".replace(
            "-", "\u2212")
        assert cells[4] == f"{relax['tau_final_s']:.3f} s ({relax['tau_error_pct']:+.2f} %)"
        flagged = [f"`{p}`" for p, key in (("k_r", "k"), ("tau_r", "tau"))
                   if relax[f"{key}_identifiable_share"] >= 0.5]
        assert cells[5] == ", ".join(flagged)


def test_the_hold_and_release_row_is_its_runs(tmp_path: Path) -> None:
    """`mmtele run relax-hold`: the relaxing class chosen, predicting the next second to
    98 % and more, and the branch within 1 %."""
    check_doc_row("mmtele run relax-hold", "relax-hold", [], tmp_path)


@pytest.mark.long
@pytest.mark.parametrize("command,scenario,overrides", [
    ("mmtele run paper-relax", "paper-relax", []),
    ("mmtele run paper-squeeze --set estimation.flexible.method=select", "paper-squeeze",
     ["estimation.flexible.method=select"]),
])
def test_the_squeezed_rows_are_their_runs(command: str, scenario: str, overrides: list[str],
                                          tmp_path: Path) -> None:
    check_doc_row(command, scenario, overrides, tmp_path)


def test_select_on_a_hunt_crossley_object_is_gauss_newton_to_the_bit() -> None:
    """Where Hunt-Crossley stays in use, select sends what gauss_newton sends: the estimates,
    their deviations and flags, the predictions and what the operator rendered are the same to
    the bit."""
    from mmtele.simulation import build

    cols = ("K_hat", "B_hat", "n_hat", "F1_hat", "K_std_hat", "flex_flags_hat", "K_rx",
            "F_finger_render", "f_hand_x_render")
    out = {}
    for method in ("gauss_newton", "select"):
        sc = load_scenario("paper-squeeze", ["duration=25", f"estimation.flexible.method={method}"])
        r = build(sc).run()
        at = [r.columns.index(c) for c in cols + ("model_hat",)]
        out[method] = r.record[:, at]
    assert np.all(out["select"][:, -1] == 0.0)  # Hunt-Crossley throughout
    assert np.array_equal(out["select"][:, :-1], out["gauss_newton"][:, :-1], equal_nan=True)


def test_the_operator_side_renders_the_relaxation_from_its_own_penetration() -> None:
    """A relaxing packet, and the device's grip closed by 3 mm in 30 ms and held: the rendered
    finger force jumps by about k_r dx and relaxes toward the elastic branch's with tau_r,
    computed from the device's own penetration (no delayed measurement enters)."""
    from mmtele.channel.packets import ParamPacket
    from mmtele.models.contact import CONTACT_RELAXING
    from mmtele.operator.render import Render, RenderParams, render_step

    rp = RenderParams(grip_force_scale=1.0, hand_force_scale=1.0, grip_force_limit=1e3,
                      hand_force_limit=1e3, g_x=0.0, g_y=0.0, g_z=-9.81, h=H)
    p = np.zeros(int(ParamPacket.N_FIELDS))
    p[[ParamPacket.K, ParamPacket.B, ParamPacket.N_EXP, ParamPacket.W0]] = K, 0.0, N, 0.06
    p[ParamPacket.CONTACT] = CONTACT_RELAXING
    p[ParamPacket.K_R], p[ParamPacket.TAU_R] = 3000.0, 2.0
    out, u = np.zeros(int(Render.N_OUT)), np.zeros(N_GRID)
    F = []
    for k in range(6030):
        w = 0.054 - 0.003 * min(k, 30) / 30
        render_step(p, True, w, -0.1 if k < 30 else 0.0, np.zeros(3), rp, out, u)
        F.append(out[Render.F_FINGER_RAW])
    f_e = K * 0.0045**N  # the elastic branch at the held 4.5 mm
    excess = np.array(F[31:]) - f_e
    assert excess[0] == pytest.approx(3000.0 * 0.0015, rel=0.02)  # k_r dx, less 30 ms of decay
    # tau_r = 2 s lies between the grid's 1.6 and 2.26 s: the strain read there is the two
    # strains' interpolation, e^-1 to 0.1 % at one time constant, 0.4 % of the jump at three
    assert excess[2000] / excess[0] == pytest.approx(math.exp(-1.0), rel=1e-3)
    last = excess.size - 1
    assert abs(excess[last] / excess[0] - math.exp(-last * H / 2.0)) < 0.005
    # the same packet without its branch renders the elastic branch alone
    p[ParamPacket.K_R] = np.nan
    render_step(p, True, 0.051, 0.0, np.zeros(3), rp, out, u)
    assert out[Render.F_FINGER_RAW] == pytest.approx(f_e, rel=1e-12)


def test_a_hand_feels_the_branch_through_the_proxy_and_its_updates_are_counted() -> None:
    """The hand's renderer: the branch's force k_r u beside the elastic branch, u following the
    local penetration; a change of k_r in contact moves the rendered k_r at the bounded rate and
    its energy, k_r u^2 / 2, is counted in the update energy."""
    from mmtele.channel.packets import ParamPacket
    from mmtele.models.contact import CONTACT_RELAXING
    from mmtele.operator.coupling import (
        CouplingParams,
        Rendered,
        render_coupled,
        rendered_init,
    )
    from mmtele.operator.render import Render, RenderParams
    from mmtele.seam import DeviceState

    rp = RenderParams(grip_force_scale=1.0, hand_force_scale=1.0, grip_force_limit=1e3,
                      hand_force_limit=1e3, g_x=0.0, g_y=0.0, g_z=-9.81, h=H)
    cp = CouplingParams(k_c=300.0, b_c=19.0, rate=2.0, unsure=0.2)
    p = np.zeros(int(ParamPacket.N_FIELDS))
    p[[ParamPacket.K, ParamPacket.B, ParamPacket.N_EXP, ParamPacket.W0]] = K, 0.0, N, 0.06
    p[ParamPacket.M:ParamPacket.M + 3] = 0.3
    p[ParamPacket.FLAGS_FLEX] = p[ParamPacket.FLAGS_INERT] = -1.0
    p[ParamPacket.CONTACT] = CONTACT_RELAXING
    p[ParamPacket.K_R], p[ParamPacket.TAU_R] = 3000.0, 2.0
    ds = np.zeros(int(DeviceState.N))
    ds[DeviceState.W] = 0.07  # open: the first packet is taken out of contact
    rs = rendered_init(np.zeros(3))
    out = np.zeros(int(Render.N_OUT))
    render_coupled(rs, ds, p, True, cp, rp, H, out)
    assert rs[Rendered.CONTACT] == CONTACT_RELAXING and rs[Rendered.K_R] == 3000.0
    for k in range(60):  # close to 4.5 mm per finger in 60 ms, then hold
        ds[DeviceState.W] = 0.07 - 0.019 * (k + 1) / 60
        ds[DeviceState.WDOT] = -0.019 / 0.06
        render_coupled(rs, ds, p, True, cp, rp, H, out)
    ds[DeviceState.WDOT] = 0.0
    render_coupled(rs, ds, p, True, cp, rp, H, out)
    f_e = K * 0.0045**N
    grid = rs[Rendered.U:Rendered.U + N_GRID]
    before = grid / np.exp(-H / TAU_GRID)  # held this tick: each strain only decayed after
    u_rendered = strain_at(before, TAU_GRID, 2.0)
    assert out[Render.F_FINGER_RAW] - f_e == pytest.approx(3000.0 * u_rendered, rel=1e-9)
    assert u_rendered == pytest.approx(0.0045, rel=0.03)  # the strain the closing built
    e0 = rs[Rendered.E_UPDATE]
    p[ParamPacket.K_R] = 6000.0  # the robot side doubles its estimate, in contact
    render_coupled(rs, ds, p, True, cp, rp, H, out)
    u = strain_at(rs[Rendered.U:Rendered.U + N_GRID] / np.exp(-H / TAU_GRID), TAU_GRID, 2.0)
    dk = cp.rate * H * 6000.0  # the bounded step: rate h of the larger of the two
    assert rs[Rendered.K_R] == pytest.approx(3000.0 + dk, rel=1e-12)
    assert rs[Rendered.E_UPDATE] - e0 == pytest.approx(0.5 * dk * u * u, rel=1e-6)


def _felt_cells(column: int) -> dict[str, str]:
    """docs/estimation.md's "What the operator feels" table: each window's cell in ``column``
    (2: select, 3: gauss_newton)."""
    page = (Path(__file__).resolve().parents[1] / "docs" / "estimation.md").read_text()
    out = {}
    for label, window in (("second squeeze, 42–60 s", "squeezed_again"),
                          ("release, 32–40 s", "released"),
                          ("first squeeze, 12–30 s", "squeezed")):
        row = next(line for line in page.splitlines() if line.startswith(f"| {label}"))
        out[window] = row.split("|")[column].strip()
    return out


def test_the_operator_feels_the_relaxation_at_200_ms(tmp_path: Path) -> None:
    """docs/estimation.md's "What the operator feels", select's column: at 200 ms each way the
    rendered finger force follows the true force's variation once the relaxing class is in use,
    and the finger port's passivity observer never shows energy made."""
    from mmtele import api

    m = api.run("relax-hold", ["channel.forward.delay=0.2", "channel.backward.delay=0.2"],
                tmp_path / "r").metrics
    felt = m["felt"]["finger"]
    for window, said in _felt_cells(2).items():
        assert said == f"{felt[window]['followed_vs_true_at_lag_pct']:.2f} %", window
    assert felt["squeezed_again"]["followed_vs_true_at_lag_pct"] >= 95.0  # issue 29's target
    assert m["rendered"]["po_finger_J"]["max"] <= 0.0


@pytest.mark.long
def test_hunt_crossley_alone_feels_less_at_200_ms(tmp_path: Path) -> None:
    """The same page's gauss_newton column, and its passivity observer's most."""
    from mmtele import api

    m = api.run("relax-hold", ["channel.forward.delay=0.2", "channel.backward.delay=0.2",
                               "estimation.flexible.method=gauss_newton"], tmp_path / "r").metrics
    felt = m["felt"]["finger"]
    for window, said in _felt_cells(3).items():
        assert said == f"{felt[window]['followed_vs_true_at_lag_pct']:.2f} %", window
    page = (Path(__file__).resolve().parents[1] / "docs" / "estimation.md").read_text()
    assert f"reached {m['rendered']['po_finger_J']['max']:.4f} J" in " ".join(page.split())


def test_a_branch_slower_than_the_memory_warns() -> None:
    """tau_r above a third of the flexible estimator's memory warns, in one line, with the key
    to change; the shipped scenarios' 20 s memory holds a 2 s branch without one."""
    from mmtele.analysis.claims import _memory_warnings

    metrics = {"relaxation": {"tau_final_s": 2.0}}
    short = load_scenario("relax-hold", ["estimation.flexible.forgetting=0.9998"])  # 5 s
    (w,) = _memory_warnings(short, metrics)
    assert w["code"] == "memory_short" and "estimation.flexible.forgetting" in w["message"]
    assert "\n" not in w["message"]
    assert _memory_warnings(load_scenario("relax-hold"), metrics) == []


def test_a_branch_never_in_use_has_no_flagged_share() -> None:
    """Under select on an object that does not relax, the relaxing class is never chosen: its
    branch's flagged share is none at all ("never in use" in the report), not 0 %."""
    from mmtele.analysis.model_choice import relaxation_metrics
    from mmtele.analysis.model_report import model_section

    n = 50
    c = {"k_relax_hat": np.full(n, 3.0), "tau_relax_hat": np.full(n, 1.0),
         "k_relax_std_hat": np.ones(n), "tau_relax_std_hat": np.ones(n),
         "model_hat": np.zeros(n), "flex_flags_hat": np.full(n, float(0b110101))}
    sc = load_scenario("paper-squeeze")
    m = relaxation_metrics(c, sc)
    assert m["never_in_use"] and m["k_identifiable_share"] is None
    assert "never in use" in model_section({"relaxation": m})
    c["model_hat"][25:] = 2.0  # chosen halfway: the share is over the ticks it was in use
    m = relaxation_metrics(c, sc)
    assert not m["never_in_use"] and m["k_identifiable_share"] == 1.0


def test_the_model_figure_is_drawn_with_evidence_and_only_then(tmp_path: Path) -> None:
    """The class figure is drawn from a record with evidence, and none is drawn where every
    evidence column is NaN (a run without ``select``), which it finds a block at a time."""
    from mmtele.analysis.model_choice import EVIDENCE
    from mmtele.analysis.model_report import model_figure
    from mmtele.analysis.source import ArraySource

    names = ("t", "model_hat", *EVIDENCE.values(), "F1_filt", "x_filt")
    n = 25_000  # more than one of the source's blocks
    rec = np.full((n, len(names)), np.nan)
    rec[:, 0] = np.arange(n) * 1e-3
    rec[:, 1] = 0.0
    rec[:, 5] = 10.0 + np.sin(rec[:, 0])
    rec[:, 6] = 1e-3
    assert not model_figure(tmp_path / "none.png", ArraySource(rec, names), 0.01)
    assert not (tmp_path / "none.png").exists()
    step = np.floor(rec[:, 0])  # a new score each second, from the second block on
    for j in (2, 3, 4):
        rec[12_000:, j] = 0.5 + 0.1 * np.sin(step[12_000:] + j)
    assert model_figure(tmp_path / "some.png", ArraySource(rec, names), 0.01)
    assert (tmp_path / "some.png").stat().st_size > 10_000

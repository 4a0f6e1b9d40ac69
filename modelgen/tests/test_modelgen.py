"""Derivation, IR and determinism checks for dfl_modelgen."""

from __future__ import annotations

import dataclasses
import json
import math
import random
import subprocess
import sys
from pathlib import Path
from typing import Any

import casadi as ca
import pytest

from dfl_modelgen import __main__ as cli
from dfl_modelgen import (
    algebra,
    catalogue,
    ir,
    laws,
    models,
    network,
    nmachine,
    report,
    seedcheck,
    studycase,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def files() -> dict[str, str]:
    return cli.build()


def test_pair_kernels_sum_to_n_machine_currents() -> None:
    s = nmachine.build(3)
    pr = network.pair()
    f = ca.Function("p", [pr.src.sx, pr.angle.sx, pr.y.sx], [ca.vertcat(*pr.i)])
    fs = ca.Function("s", [s.x, s.params()], [ca.vertcat(*s.i_d, *s.i_q)])
    rng = random.Random(1)
    for _ in range(50):
        x = [rng.uniform(-3, 3) if k % 3 != 2 else rng.uniform(0.6, 1.4) for k in range(9)]
        p = [rng.uniform(0.5, 2.0) for _ in range(2 + 18 + 24)]
        ref = fs(x, p).full().ravel()
        v_inf = p[1]
        g = p[20:32]
        b = p[32:44]
        for i in range(3):
            tot = [0.0, 0.0]
            for j in range(4):
                e_q = v_inf if j == 3 else x[3 * j + 2]
                dj = 0.0 if j == 3 else x[3 * j]
                out = f([e_q, 0.0], [x[3 * i], dj], [g[4 * i + j], b[4 * i + j]]).full().ravel()
                tot = [tot[0] + out[0], tot[1] + out[1]]
            assert math.isclose(tot[0], ref[i], abs_tol=1e-12)
            assert math.isclose(tot[1], ref[3 + i], abs_tol=1e-12)


def test_laws_closed_loop_linear() -> None:
    lws, _ = laws.cached()
    for law in lws:
        chk = law.checks["n_machine_one_axis"]
        assert chk["points"] >= 1000
        assert chk["max_abs_diff"] < 1e-9
    alt = next(law for law in lws if law.name == "alternative")
    assert algebra.is_zero(alt.residual if alt.residual is not None else ca.SX(1))


def test_jacobians_vs_finite_differences() -> None:
    for g in catalogue.groups():
        by_name = {k.name: k for k in g.kernels}
        for k in g.kernels:
            if k.jacobian_of is None:
                continue
            base = ir.build_function(by_name[k.jacobian_of])
            jf = ir.build_function(k)
            rng = random.Random(3)
            pt = [[ir.sample(rng, n, k.ranges) for n in v.names] for v in k.inputs]
            jac = jf.call([ca.DM(x) for x in pt])
            for o, jv in zip(k.outputs, jac, strict=True):
                assert o.jacobian is not None
                of, wrt = o.jacobian
                oi = [p.name for p in by_name[k.jacobian_of].outputs].index(of)
                wi = [v.name for v in k.inputs].index(wrt)
                for c in range(len(pt[wi])):
                    h = 1e-6
                    up = [list(x) for x in pt]
                    dn = [list(x) for x in pt]
                    up[wi][c] += h
                    dn[wi][c] -= h
                    fd = (
                        base.call([ca.DM(x) for x in up])[oi]
                        - base.call([ca.DM(x) for x in dn])[oi]
                    ) / (2 * h)
                    err = float(ca.mmax(ca.fabs(fd - jv[:, c])))
                    assert err < 1e-5 * (1 + float(ca.mmax(ca.fabs(fd)))), (g.name, k.name, wrt, c)


def test_ir_round_trip(files: dict[str, str]) -> None:
    for rel, txt in files.items():
        if not rel.startswith("ir/"):
            continue
        doc: dict[str, Any] = json.loads(txt)
        for fn in doc["functions"]:
            assert len(fn["checks"]) >= 8
            for chk in fn["checks"]:
                got = ir.interpret(fn, chk["inputs"])
                assert got == chk["outputs"], (rel, fn["name"])


def test_catalogue_names(files: dict[str, str]) -> None:
    want = {
        "classical": ["rhs", "outputs", "rhs_jacobian", "outputs_jacobian", "steady_state"],
        "flux_decay": ["rhs", "outputs", "rhs_jacobian", "outputs_jacobian", "steady_state"],
        "two_axis": ["rhs", "outputs", "rhs_jacobian", "outputs_jacobian", "steady_state"],
        **{
            g: [
                "rhs",
                "outputs",
                "rhs_jacobian",
                "outputs_jacobian",
                "steady_state",
                "steady_state_residual",
                "steady_state_residual_jacobian",
                "steady_state_quantities",
            ]
            for g in ("genrou", "gensal")
        },
        "network": [
            "pair_currents",
            "pair_currents_jacobian",
            "pair_current_rates",
            "pair_current_rates_jacobian",
            "pair_currents_trig",
            "pair_currents_trig_jacobian",
            "pair_current_rates_trig",
            "pair_current_rates_trig_jacobian",
            "source_phasor",
            "machine_frame_currents",
        ],
        "law_existing": ["field_voltage", "field_voltage_jacobian"],
        "law_alternative": ["field_voltage", "field_voltage_jacobian"],
        "law_proposed": ["field_voltage", "field_voltage_jacobian"],
        "lq": ["compensated_model"],
    }
    for g, fns in want.items():
        doc = json.loads(files[f"ir/{g}.json"])
        assert [f["name"] for f in doc["functions"]] == fns


def test_errata_verdicts(files: dict[str, str]) -> None:
    rep = json.loads(files["report.json"])
    rows = {r["equation"]: r for r in rep["errata"]}
    # every computed row result matches the expectation stated in seedcheck
    bad = [k for k, r in rows.items() if r.get("matches_expectation") is False]
    assert not bad, bad
    assert rows["4.2"]["consistent"]["errata"] == [1]
    assert rows["4.4"]["erratum"] is None and rows["4.4"]["consistent"]["errata"] == [2]
    assert rows["4.16"]["consistent"]["errata"] == [2, 4]
    assert rows["before 4.16"]["consistent"]["errata"] == [2, 6]
    assert rows["4.14"]["consistent"]["errata"] == [3]
    assert rows["4.17"]["consistent"]["errata"] == [2]
    assert rows["prop_pe"]["kind"] == "implied" and not rows["prop_pe"]["consistent"]["agree"]
    assert rows["prop_two_axis"]["agree"] and not rows["prop_two_axis_pe"]["agree"]
    assert rows["4.7"]["negated"]["agree"]
    v = {x["erratum"]: x["verdict"] for x in rep["errata_verdicts"]}
    assert set(v) == {1, 2, 3, 4, 5, 6}
    assert all(v[k].startswith("Confirmed") for k in (1, 2, 3, 4, 6))


def _law_rows() -> (
    tuple[dict[str, laws.Law], nmachine.NSystem, list[seedcheck.Row], seedcheck.Sampler]
):
    lws, s = laws.cached()
    lw = {law.name: law for law in lws}
    sm = seedcheck.Sampler(lw, s)
    return lw, s, seedcheck.rows(lw, s, sm.v), sm


def test_mutated_seed_formula_changes_the_verdict() -> None:
    """Flip the sign of the (x_d - x'_d) I_d I_q term of the printed (4.17) held in
    seedcheck: its consistent-reading verdict, the erratum-2 verdict and the expectation
    check all change."""
    lw, s, rws, sm = _law_rows()
    row = next(r for r in rws if r.label == "4.17")
    good = seedcheck.evaluate(row, sm)
    assert good["consistent"]["agree"] and good["matches_expectation"]
    orig = row.printed

    def flipped(ns: seedcheck.NS) -> ca.SX:
        return orig(ns) + 2 * ns.xdd * ns.i_d * ns.i_q

    bad_row = dataclasses.replace(row, printed=flipped)
    bad = seedcheck.evaluate(bad_row, sm)
    # with the flipped sign (4.17) now agrees only with the printed (4.7) I_d
    assert bad["consistent"]["errata"] != good["consistent"]["errata"]
    assert bad["consistent"]["text"] != good["consistent"]["text"]
    assert not bad["matches_expectation"]
    # the erratum verdict built from the rows changes too
    ref = {
        r["equation"]: r for r in seedcheck.run(lw, s, [r for r in rws if r.label != "4.17"], sm)
    }
    ta = {"exact": True, "r_at_ops": [], "points": 0}
    case = studycase.load()
    brake = report.braking_term(lw, s)
    r1 = ca.SX(0)
    v_good = report.errata_verdicts({**ref, "4.17": good}, brake, ta, r1, case)
    v_bad = report.errata_verdicts({**ref, "4.17": bad}, brake, ta, r1, case)
    assert v_good[2] != v_bad[2]


def test_mutated_damping_changes_erratum_1() -> None:
    """Put the printed (4.2) damping on the deviation: the literal comparison agrees, and
    the erratum-1 verdict is no longer confirmed."""
    lw, s, rws, sm = _law_rows()
    row = next(r for r in rws if r.label == "4.2")
    fixed = dataclasses.replace(
        row,
        printed=lambda ns: -ns.d / (2 * ns.h) * ns.omega_dev
        + ns.omega_0 / (2 * ns.h) * (ns.p_m - ns.p_e),
    )
    res = seedcheck.evaluate(fixed, sm)
    assert res["agree"] and not res["matches_expectation"]
    ref = {r["equation"]: r for r in seedcheck.run(lw, s, [r for r in rws if r.label != "4.2"], sm)}
    ta = {"exact": True, "r_at_ops": [], "points": 0}
    v = report.errata_verdicts(
        {**ref, "4.2": res}, report.braking_term(lw, s), ta, ca.SX(0), studycase.load()
    )
    assert v[1].startswith("Not confirmed")


def test_operating_point_residual_and_gain_table(files: dict[str, str]) -> None:
    """r = P_e - E_q I_q at the study's operating points and the gain-table analysis, as
    computed for the reports (the figures docs/physics.md quotes)."""
    rep = json.loads(files["report.json"])
    sec = {x["id"]: x for x in rep["sections"]}
    ops = sec["law_proposed"]["checks"]["r_at_operating_points"]
    g1 = next(x for x in ops if x["op"] == "I" and x["machine"] == "G1")
    assert abs(g1["r_one_axis_pu"] + 1.1) < 0.01
    for x in ops:
        assert abs(x["p_e_pu"] - x["e_q_i_q_pu"] - x["r_one_axis_pu"]) < 1e-12
    tab = {r["machine"]: r for r in sec["lq"]["checks"]["gain_table"]}
    assert abs(tab["G1"]["return_difference_min"] - 0.88) < 0.01
    assert abs(tab["G1"]["return_difference_freq_rad_s"] - 7.6) < 0.1
    assert abs(tab["G2"]["implied_q11_over_r"] - 329.54) < 0.01
    assert tab["G2"]["return_difference_min"] >= 1.0 - 1e-6
    for r in tab.values():
        assert all(re < 0 for re, _ in r["eigenvalues_omega_rad_s"])
        assert any(re > 0 for re, _ in r["eigenvalues_omega_pu"])
        assert abs(abs(r["lq_q_500_10_1_r_1"]["k"][0]) - 500**0.5) < 1e-9


def test_deterministic(tmp_path: Path) -> None:
    outs = []
    for k in range(2):
        d = tmp_path / f"o{k}"
        subprocess.run(
            [sys.executable, "-m", "dfl_modelgen", "--out", str(d)], cwd=ROOT, check=True
        )
        outs.append(
            {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*.json"))}
        )
    assert outs[0] == outs[1]
    assert "report.json" in outs[0] and "ir/flux_decay.json" in outs[0]


def test_trig_pair_kernels_equal_the_angle_kernels() -> None:
    """The sin/cos-input pair kernels give the angle kernels' values and rates when
    fed sin and cos of delta_i - delta_j."""
    from dfl_modelgen import network

    pa, pt = network.pair(), network.pair_trig()
    fa = ca.Function(
        "fa",
        [pa.src.sx, pa.angle.sx, pa.y.sx, pa.src_rate.sx, pa.angle_rate.sx],
        [ca.vertcat(*pa.i), ca.vertcat(*pa.j)],
    )
    ft = ca.Function(
        "ft",
        [pt.src.sx, pt.trig.sx, pt.y.sx, pt.src_rate.sx, pt.angle_rate.sx],
        [ca.vertcat(*pt.i), ca.vertcat(*pt.j)],
    )
    rng = random.Random(7)
    for _ in range(200):
        src = [rng.uniform(0.6, 1.4), rng.uniform(-0.5, 0.5)]
        ang = [rng.uniform(-3.1, 3.1), rng.uniform(-3.1, 3.1)]
        y = [rng.uniform(-0.5, 0.5), rng.uniform(-5, 5)]
        sr = [rng.uniform(-1, 1), rng.uniform(-1, 1)]
        ar = [rng.uniform(-5, 5), rng.uniform(-5, 5)]
        d = ang[0] - ang[1]
        ia, ja = fa(src, ang, y, sr, ar)
        it, jt = ft(src, [math.sin(d), math.cos(d)], y, sr, ar)
        assert float(ca.norm_inf(ia - it)) < 1e-12
        assert float(ca.norm_inf(ja - jt)) < 1e-12


def test_phasor_kernels_sum_to_the_pair_kernels() -> None:
    """machine_frame_currents(sum_j Y_ij source_phasor(src_j, delta_j), delta_i) equals
    sum_j pair_currents(src_j, delta_i, delta_j, Y_ij) for random sources, angles and
    admittances of 4 nodes, at a node other than the report's (its diagonal term
    included)."""
    assert network.phasor_pair_max_diff(points=50, seed=11, node=1) < 1e-12


def test_study_case_bad_branch_field_is_named(tmp_path: Path) -> None:
    """The report's case reader names the file and the field it cannot handle."""
    txt = studycase.CASE_PATH.read_text(encoding="utf-8")
    bad = tmp_path / "bad.toml"
    bad.write_text(txt.replace("x_pu = 0.53\n", "x_pu = 0.53\nb_shunt_pu = 0.1\n", 1))
    with pytest.raises(studycase.CaseError, match=r"bad\.toml: lines\[1\]\.b_shunt_pu"):
        studycase.load(bad)
    # the load flow meets its set points on the real case
    case = studycase.load()
    for op in case.ops:
        for pt in studycase.load_flow(case, op):
            assert abs(pt.p_e - pt.p_m) < 1e-9


def test_stator_resistance_air_gap_power_and_steady_state() -> None:
    """P_e = P_t + r_a |I|^2 for the models with stator equations, and each steady state
    satisfies V_t = E - (r_a + j x') I_t with the EMF on its q axis, at r_a != 0."""
    for m in (models.flux_decay(), models.two_axis()):
        assert models.check_air_gap_power(m)
    assert not models.check_air_gap_power(models.classical())
    # A machine with a different p_e (the terminal power) fails the check.
    m = models.flux_decay()
    eqs = {e.name: e.rhs for e in m.eqs}
    p_t = eqs["v_d"] * m.net["i_d"] + eqs["v_q"] * m.net["i_q"]
    bad = dataclasses.replace(m, y=[p_t] + m.y[1:])
    with pytest.raises(ArithmeticError):
        models.check_air_gap_power(bad)
    rng = random.Random(11)
    for make in (models.classical, models.flux_decay, models.two_axis):
        st = make().init
        assert st is not None
        f = ca.Function(
            "s",
            [st.v_t.sx, st.i_t.sx, st.p.sx],
            [ca.vertcat(st.x0["delta"], *st.aux.values())],
        )
        names = list(st.aux)
        for _ in range(20):
            v = complex(rng.uniform(0.9, 1.1), rng.uniform(-0.5, 0.5))
            i = complex(rng.uniform(-2, 2), rng.uniform(-2, 2))
            p = {"x_d": 1.8, "x_d_prime": 0.3, "x_q": 1.7, "x_q_prime": 0.55}
            p["r_a"] = rng.uniform(0.005, 0.08)
            pv = [p[n] for n in st.p.names]
            out = [float(x) for x in f([v.real, v.imag], [i.real, i.imag], pv).full().ravel()]
            delta, aux = out[0], dict(zip(names, out[1:], strict=True))
            # Machine frame: X_d + j X_q = j X e^{-j delta}.
            rot = 1j * complex(math.cos(-delta), math.sin(-delta))
            vdq, idq = v * rot, i * rot
            assert abs(vdq.real - aux["v_d"]) < 1e-12 and abs(idq.imag - aux["i_q"]) < 1e-12
            xqp = p["x_q_prime"] if make is models.two_axis else p["x_d_prime"]
            r = p["r_a"]
            i_d, i_q = aux["i_d"], aux["i_q"]
            assert abs(aux["v_d"] - (aux["e_d_prime"] + xqp * i_q - r * i_d)) < 1e-12
            assert abs(aux["v_q"] - (aux["e_q_prime"] - p["x_d_prime"] * i_d - r * i_q)) < 1e-12
            p_t = (v * i.conjugate()).real
            assert abs(aux["p_e"] - (p_t + r * abs(i) ** 2)) < 1e-12


def test_quadratic_saturation_passes_through_its_two_points() -> None:
    """S(1.0) and S(1.2) are reproduced; S(1.0) = 0 (and S(1.2) = 0) mean no saturation."""
    for s10, s12 in [(0.1, 0.4), (0.09, 0.38), (0.02, 0.2)]:
        a, b = models.quadratic_saturation(ca.DM(s10), ca.DM(s12))
        assert abs(float(models.saturation(ca.DM(1.0), a, b)) - s10) < 1e-14
        assert abs(float(models.saturation(ca.DM(1.2), a, b)) - s12) < 1e-14
    for s10, s12 in [(0.0, 0.0), (0.0, 0.3)]:
        a, b = models.quadratic_saturation(ca.DM(s10), ca.DM(s12))
        assert float(models.saturation(ca.DM(1.5), a, b)) == 0.0


def test_subtransient_closed_form_steady_state_is_exact() -> None:
    """The closed-form GENROU/GENSAL steady state zeroes the Newton residual (saturation
    active), so the generated Newton refinement starts at the root."""
    rng = random.Random(5)
    for make in (models.genrou, models.gensal):
        m = make()
        st, nw = m.init, m.newton
        assert st is not None and nw is not None
        g = ca.Function(
            "g",
            [st.v_t.sx, st.i_t.sx, st.p.sx],
            [ca.vertcat(*[st.x0[n] for n in m.x.names], st.aux["e_f"])],
        )
        r = ca.Function("r", [nw.z.sx, nw.v_t.sx, nw.i_t.sx, nw.p.sx], [ca.vertcat(*nw.r)])
        for _ in range(20):
            vals = {
                "x_d": 1.8, "x_q": 1.75, "x_d_prime": 0.6, "x_q_prime": 0.8,
                "x_d_dprime": 0.23, "x_l": 0.15, "r_a": rng.uniform(0, 0.02),
                "s_1_0": 0.1, "s_1_2": 0.4, "t_do_prime": 6.5, "t_qo_prime": 0.2,
                "t_do_dprime": 0.06, "t_qo_dprime": 0.05,
            }  # fmt: skip
            v = [rng.uniform(0.95, 1.1), rng.uniform(-0.4, 0.4)]
            i = [rng.uniform(0.2, 1.2), rng.uniform(-0.6, 0.3)]
            z = g(v, i, [vals[n] for n in st.p.names])
            res = r(z, v, i, [vals[n] for n in nw.p.names])
            assert float(ca.mmax(ca.fabs(res))) < 1e-12, (m.kind, res)

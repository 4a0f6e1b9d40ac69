//! General networks (docs/case.md): slack machine, constant-power loads, shunts,
//! taps and phase shifters, branch status, machine bases, several machines per bus,
//! timed events, islanding and the reduction without an infinite bus.

use approx::assert_relative_eq;
use dfl_runtime::case::{Case, CaseError, Event, LoadModel};
use dfl_runtime::loadflow::{Options, solve_case, transient_case};
use dfl_runtime::network::{
    CircuitRef, Network, Stage, event_schedule, fault_schedule, first_islanding,
};
use num_complex::Complex64;

const WSCC9: &str = include_str!("fixtures/wscc9_hand.toml");

/// Bus `VM`, `VA` (deg) of `runtime/cases/wscc9/wscc9_gencls.m`, buses 1..9.
const WSCC9_SOLUTION: [(f64, f64); 9] = [
    (1.04, 1.92536096e-16),
    (1.025, 9.35067113),
    (1.025, 5.141978756),
    (1.025307234, -2.217409028),
    (0.9997231181, -3.680151468),
    (1.012254952, -3.566556147),
    (1.026831697, 3.796136533),
    (1.017266095, 1.337265144),
    (1.032689357, 2.444822534),
];

fn wscc9() -> Case {
    Case::from_toml_str_checked(WSCC9).expect("fixture is a valid case")
}

fn lf(case: &Case, stage: &Stage) -> dfl_runtime::loadflow::CaseLoadFlow {
    let op = case.operating_point_or_only(None).unwrap();
    solve_case(case, op, stage, &Options::default()).unwrap()
}

#[test]
fn wscc9_load_flow_matches_matpower_solution() {
    let case = wscc9();
    let sol = lf(&case, &Stage::Intact);
    let buses = sol.bus_voltages();
    assert_eq!(buses.len(), 9);
    let (mut dv, mut da) = (0.0_f64, 0.0_f64);
    for (b, &(vm, va)) in buses.iter().zip(&WSCC9_SOLUTION) {
        dv = dv.max((b.v_pu - vm).abs());
        da = da.max((b.angle_deg - va).abs());
    }
    println!("WSCC 9: largest |V| difference {dv:.2e} p.u., angle {da:.2e} deg");
    for (b, &(vm, va)) in buses.iter().zip(&WSCC9_SOLUTION) {
        assert!(
            (b.v_pu - vm).abs() < 1e-6,
            "bus {}: |V| {} vs {vm}",
            b.name,
            b.v_pu
        );
        assert!(
            (b.angle_deg - va).abs() < 1e-4,
            "bus {}: angle {} vs {va}",
            b.name,
            b.angle_deg
        );
    }
    // Generator outputs of the file's gen table (Pg, Qg in MW, Mvar).
    let gen_table = [
        (71.62746686, 27.91479142),
        (163.0, 4.903196473),
        (85.0, -11.4488009),
    ];
    for (m, &(p, q)) in sol.machines.iter().zip(&gen_table) {
        assert!(
            (m.s.re * 100.0 - p).abs() < 1e-4,
            "{}: P {}",
            m.name,
            m.s.re
        );
        assert!(
            (m.s.im * 100.0 - q).abs() < 1e-4,
            "{}: Q {}",
            m.name,
            m.s.im
        );
    }
    assert_relative_eq!(sol.slack_power.re, sol.machines[0].s.re, epsilon = 1e-12);
}

/// Slack machine at bus A (`V_1 = 1.02∠5°`), lossless line `x`, constant-power load
/// `P + jQ` at bus B: `v = |V_2|²` solves `v² + (2Qx - V_1²) v + x²(P² + Q²) = 0`
/// (high root), `sin(θ_1 - θ_2) = P x / (V_1 V_2)`, and the slack delivers
/// `P_1 = P`, `Q_1 = (V_1² - V_1 V_2 cos(θ_1 - θ_2)) / x`.
#[test]
fn two_bus_slack_machine_and_power_load_closed_form() {
    let (v1, a1_deg, x, p, q) = (1.02_f64, 5.0_f64, 0.3_f64, 0.9_f64, 0.25_f64);
    let text = format!(
        r#"
name = "two-bus-slack"
frequency_hz = 50.0
buses = [ {{ name = "A", kind = "terminal" }}, {{ name = "B", kind = "ht" }} ]
lines = [ {{ name = "A-B", from = "A", to = "B", x_pu = {x} }} ]
loads = [ {{ bus = "B", p_pu = {p}, q_pu = {q}, model = "power" }} ]
slack = {{ machine = "G", angle_deg = {a1_deg} }}
[[machines]]
name = "G"
bus = "A"
model = "classical"
x_d_pu = 0.3
x_d_prime_pu = 0.3
t_do_prime_s = 5.0
h_s = 4.0
d_pu = 0.0
[[operating_points]]
name = "only"
machines = [ {{ machine = "G", p_m_pu = 0.0, v_t_pu = {v1} }} ]
"#
    );
    let case = Case::from_toml_str_checked(&text).unwrap();
    let sol = lf(&case, &Stage::Intact);
    let b = 2.0 * q * x - v1 * v1;
    let v = (-b + (b * b - 4.0 * x * x * (p * p + q * q)).sqrt()) / 2.0;
    let v2 = v.sqrt();
    let d = (p * x / (v1 * v2)).asin();
    let buses = sol.bus_voltages();
    assert_relative_eq!(buses[0].v_pu, v1, epsilon = 1e-13);
    assert_relative_eq!(buses[0].angle_deg, a1_deg, epsilon = 1e-12);
    assert_relative_eq!(buses[1].v_pu, v2, epsilon = 1e-12);
    assert_relative_eq!(buses[1].angle_deg, a1_deg - d.to_degrees(), epsilon = 1e-10);
    let s = sol.machines[0].s;
    assert_relative_eq!(s.re, p, epsilon = 1e-12);
    assert_relative_eq!(s.im, (v1 * v1 - v1 * v2 * d.cos()) / x, epsilon = 1e-12);

    // The transient case: the load becomes the admittance drawing P + jQ at V_2, the
    // slack machine's P_m its solved power; its own load flow is the same solution.
    let tc = transient_case(&case, "only").unwrap();
    assert_eq!(tc.loads[0].model, LoadModel::Impedance);
    assert_relative_eq!(tc.loads[0].p_pu, p / v, epsilon = 1e-12);
    assert_relative_eq!(tc.loads[0].q_pu, q / v, epsilon = 1e-12);
    assert_relative_eq!(
        tc.operating_points[0].machines[0].p_m_pu,
        p,
        epsilon = 1e-12
    );
    let again = lf(&tc, &Stage::Intact);
    for (x, y) in again.solution.voltages.iter().zip(&sol.solution.voltages) {
        assert!((x - y).norm() < 1e-12);
    }
}

#[test]
fn transient_case_of_wscc9_reproduces_its_load_flow() {
    let case = wscc9();
    let tc = transient_case(&case, "base").unwrap();
    assert!(tc.loads.iter().all(|l| l.model == LoadModel::Impedance));
    let a = lf(&case, &Stage::Intact);
    let b = lf(&tc, &Stage::Intact);
    for (x, y) in a.solution.voltages.iter().zip(&b.solution.voltages) {
        assert!((x - y).norm() < 1e-10, "{x} vs {y}");
    }
    assert_relative_eq!(
        tc.operating_points[0].machines[0].p_m_pu,
        0.7162746686,
        epsilon = 1e-6
    );
    // The study case has neither power loads nor a slack machine: unchanged.
    let study = Case::default_study();
    assert_eq!(transient_case(&study, "I").unwrap(), study);
}

/// A transformer with real tap `t` is the pi model with series `y/t`, shunts
/// `y(1-t)/t²` at the tap side and `y(t-1)/t` at the other (the textbook equivalent),
/// and a phase shifter's Y-bus is MATPOWER's `Y_ft = -y/conj(t)`, `Y_tf = -y/t`.
#[test]
fn tap_and_phase_shift_match_the_pi_equivalent() {
    let mut case = wscc9();
    let (t, y) = (1.05_f64, Complex64::new(0.0, -1.0 / 0.0576));
    case.transformers[0].tap_ratio = t;
    let net = Network::new(&case, &Stage::Intact).unwrap();
    let ybus = net.ybus();
    let (f, k) = (net.node_index("4").unwrap(), net.node_index("1").unwrap());
    let base = Network::new(&wscc9(), &Stage::Intact).unwrap().ybus();
    let pi_from = y / t + y * (1.0 - t) / (t * t);
    let pi_to = y / t + y * (t - 1.0) / t;
    assert!((ybus[(f, k)] - (-y / t)).norm() < 1e-12);
    assert!((ybus[(f, f)] - (base[(f, f)] - y + pi_from)).norm() < 1e-10);
    assert!((ybus[(k, k)] - (base[(k, k)] - y + pi_to)).norm() < 1e-10);

    case.transformers[0].tap_ratio = 1.0;
    case.transformers[0].phase_shift_deg = 10.0;
    let ybus = Network::new(&case, &Stage::Intact).unwrap().ybus();
    let tc = Complex64::from_polar(1.0, 10f64.to_radians());
    assert!((ybus[(f, k)] - (-y / tc.conj())).norm() < 1e-12);
    assert!((ybus[(k, f)] - (-y / tc)).norm() < 1e-12);
    // A phase shifter moves the angle across it by its shift when it carries no power
    // change elsewhere: the load flow still converges and balances.
    let op = case.operating_point("base").unwrap();
    let sol = solve_case(&case, op, &Stage::Intact, &Options::default()).unwrap();
    assert!(sol.solution.max_mismatch < 1e-10);
}

#[test]
fn bus_shunt_and_out_of_service_branch() {
    let mut case = wscc9();
    case.buses[4].b_shunt_pu = 0.3; // capacitor at bus 5
    let a = Network::new(&case, &Stage::Intact).unwrap().ybus();
    let b = Network::new(&wscc9(), &Stage::Intact).unwrap().ybus();
    assert!((a[(4, 4)] - b[(4, 4)] - Complex64::new(0.0, 0.3)).norm() < 1e-12);
    let v_with = lf(&case, &Stage::Intact).bus_voltages()[4].v_pu;
    let v_without = lf(&wscc9(), &Stage::Intact).bus_voltages()[4].v_pu;
    assert!(v_with > v_without, "a capacitor raises the voltage");

    let mut case = wscc9();
    case.lines[2].in_service = false; // 7-5
    let net = Network::new(&case, &Stage::Intact).unwrap();
    assert!(net.branches().iter().all(|b| b.name != "7-5"));
    let y = net.ybus();
    assert_eq!(y[(6, 4)], Complex64::new(0.0, 0.0));
}

#[test]
fn machine_base_is_converted_and_machines_share_a_bus() {
    // Machine 2 split into two identical halves on its own 50 MVA bases: per-unit data
    // on 50 MVA are the same numbers as the 100 MVA machine's scaled by 1/2 (x) and 2 (H).
    let full = wscc9();
    let mut case = full.clone();
    let mut half = case.machines[1].clone();
    half.mva_base = Some(50.0);
    half.x_d_pu /= 2.0;
    half.x_d_prime_pu /= 2.0;
    half.h_s *= 2.0;
    let sys = half.on_system_base(100.0);
    assert_relative_eq!(sys.x_d_prime_pu, 2.0 * half.x_d_prime_pu, epsilon = 1e-15);
    assert_relative_eq!(sys.h_s, half.h_s / 2.0, epsilon = 1e-15);
    let mut a = half.clone();
    a.name = "2a".into();
    let mut b = half;
    b.name = "2b".into();
    case.machines[1] = a;
    case.machines.insert(2, b);
    let sp = &mut case.operating_points[0].machines;
    sp[1].machine = "2a".into();
    sp[1].p_m_pu = 0.8;
    let mut sb = sp[1].clone();
    sb.machine = "2b".into();
    sb.p_m_pu = 0.83;
    sp.insert(2, sb);
    let case = Case::from_toml_str_checked(&toml::to_string(&case).unwrap()).unwrap();
    let one = lf(&full, &Stage::Intact);
    let two = lf(&case, &Stage::Intact);
    for (x, y) in one.bus_voltages().iter().zip(two.bus_voltages()) {
        assert!((x.v_pu - y.v_pu).abs() < 1e-12 && (x.angle_deg - y.angle_deg).abs() < 1e-10);
    }
    let (ma, mb) = (&two.machines[1], &two.machines[2]);
    assert_relative_eq!(ma.s.re, 0.8, epsilon = 1e-12);
    assert_relative_eq!(mb.s.re, 0.83, epsilon = 1e-12);
    assert_relative_eq!(ma.s.im, mb.s.im, epsilon = 1e-14); // equal bases: equal Q
    assert_relative_eq!(ma.s.im + mb.s.im, one.machines[1].s.im, epsilon = 1e-12);
    // The reduction sees two internal nodes behind twice the reactance each: the same
    // as one machine in parallel.
    let net = Network::new(&case, &Stage::Intact).unwrap();
    assert_eq!(net.machine_nodes()[1], net.machine_nodes()[2]);
}

#[test]
fn machines_on_one_bus_need_one_voltage() {
    let mut case = wscc9();
    let mut m = case.machines[1].clone();
    m.name = "2b".into();
    case.machines.push(m);
    let mut s = case.operating_points[0].machines[1].clone();
    s.machine = "2b".into();
    s.v_t_pu = 1.03;
    case.operating_points[0].machines.push(s);
    let text = toml::to_string(&case).unwrap();
    let e = Case::from_toml_str_checked(&text).unwrap_err().to_string();
    assert!(
        e.contains("operating_points[0].machines[3].v_t_pu = 1.03") && e.contains("shares bus `2`"),
        "{e}"
    );
}

#[test]
fn reduction_without_infinite_bus_has_a_zero_last_row() {
    let case = transient_case(&wscc9(), "base").unwrap();
    let net = Network::new(&case, &Stage::Intact).unwrap();
    assert!(net.infinite_node().is_none());
    let red = net.reduce().unwrap();
    assert_eq!(red.g.nrows(), 4);
    assert_eq!(red.names[3], "");
    for k in 0..4 {
        assert_eq!(red.g[(3, k)], 0.0);
        assert_eq!(red.b[(k, 3)], 0.0);
    }
    // The reduced currents with the load flow's internal EMFs are the machines' currents.
    let sol = lf(&case, &Stage::Intact);
    let mut e: Vec<Complex64> = sol
        .machines
        .iter()
        .zip(&case.machines)
        .map(|(m, c)| m.v + Complex64::new(0.0, c.x_d_prime_pu) * m.i)
        .collect();
    e.push(net.infinite_voltage());
    let cur = red.currents(&e);
    for (m, i) in sol.machines.iter().zip(&cur) {
        assert!((m.i - i).norm() < 1e-10, "{}: {} vs {}", m.name, m.i, i);
    }
    let vt = red.terminal_voltages(&e);
    for (m, v) in sol.machines.iter().zip(&vt) {
        assert!((m.v - v).norm() < 1e-10);
    }
}

#[test]
fn events_build_configurations_and_report_islanding() {
    let case = transient_case(&wscc9(), "base").unwrap();
    let d = case.disturbance("bus7-fault-open-7-5").unwrap();
    let sched = event_schedule(&case, &d.events).unwrap();
    assert_eq!(sched.len(), 3);
    assert_eq!(sched[1].t_start_s, 1.0);
    assert_eq!(sched[2].t_start_s, 1.083);
    let fault_on = Network::new(&case, &sched[1].stage).unwrap();
    assert!(fault_on.nodes()[6].grounded);
    let post = Network::new(&case, &sched[2].stage).unwrap();
    assert!(post.nodes().iter().all(|n| !n.grounded));
    assert!(post.branches().iter().all(|b| b.name != "7-5"));
    assert_eq!(first_islanding(&case, &sched).unwrap(), None);

    // Opening both branches at bus 9's machine side islands machine 3 with bus 9:
    // 9-6 and 8-9 open leaves {9, 3} alone.
    let ev = vec![Event::Open {
        t_s: 1.0,
        branches: vec!["9-6".into(), "8-9".into()],
    }];
    let sched = event_schedule(&case, &ev).unwrap();
    let isl = first_islanding(&case, &sched).unwrap().expect("islanded");
    let (t, islands) = (isl.t_s, isl.islands);
    assert_eq!(t, 1.0);
    assert_eq!(islands.len(), 2);
    assert!(
        islands
            .iter()
            .any(|i| i == &vec!["3".to_string(), "9".to_string()])
    );

    // A fault impedance is a shunt admittance at the bus.
    let ev = vec![Event::BusFault {
        t_s: 0.5,
        bus: "5".into(),
        r_f_pu: 0.01,
        x_f_pu: 0.05,
    }];
    let sched = event_schedule(&case, &ev).unwrap();
    let yf = Network::new(&case, &sched[1].stage).unwrap().ybus();
    let y0 = Network::new(&case, &Stage::Intact).unwrap().ybus();
    let expect = Complex64::new(1.0, 0.0) / Complex64::new(0.01, 0.05);
    assert!((yf[(4, 4)] - y0[(4, 4)] - expect).norm() < 1e-10);

    // A tripped machine's row and column of the reduced matrix are zero.
    let ev = vec![Event::TripMachine {
        t_s: 2.0,
        machine: "3".into(),
    }];
    let sched = event_schedule(&case, &ev).unwrap();
    let red = Network::new(&case, &sched[1].stage)
        .unwrap()
        .reduce()
        .unwrap();
    for k in 0..4 {
        assert_eq!(red.b[(2, k)], 0.0);
        assert_eq!(red.g[(k, 2)], 0.0);
    }
}

/// The legacy fault scenarios as event lists give the same networks as the legacy
/// stages.
#[test]
fn legacy_faults_are_a_special_case_of_events() {
    let case = Case::default_study();
    for f in &case.faults {
        let legacy = fault_schedule(f);
        let events = event_schedule(&case, &f.events()).unwrap();
        assert_eq!(legacy.len(), events.len(), "{}", f.name);
        for (a, b) in legacy.iter().zip(&events) {
            assert_eq!(a.t_start_s, b.t_start_s);
            let ra = Network::new(&case, &a.stage).unwrap().reduce().unwrap();
            let rb = Network::new(&case, &b.stage).unwrap().reduce().unwrap();
            let d = (&ra.b - &rb.b).abs().max() + (&ra.g - &rb.g).abs().max();
            assert!(d < 1e-12, "{} at {}: {d}", f.name, a.t_start_s);
        }
    }
    // Opening one circuit by `LINE#k` is the legacy circuit-open stage.
    let ev = vec![Event::Open {
        t_s: 1.0,
        branches: vec!["H1-H2#2".into()],
    }];
    let s = event_schedule(&case, &ev).unwrap();
    let a = Network::new(&case, &s[1].stage).unwrap().ybus();
    let b = Network::new(
        &case,
        &Stage::CircuitOpen(CircuitRef {
            line: "H1-H2".into(),
            circuit: 2,
        }),
    )
    .unwrap()
    .ybus();
    assert_eq!(a, b);
}

#[test]
fn schema_errors_name_field_and_value() {
    let bad = WSCC9
        .replace(
            r#"{ kind = "open", t_s = 1.083, branches = ["7-5"] }"#,
            r#"{ kind = "open", t_s = 1.083, branches = ["7-55"] }"#,
        )
        .replace(
            r#"{ name = "4-1", from = "4", to = "1", x_pu = 0.0576, tap_ratio = 1.0 }"#,
            r#"{ name = "4-1", from = "4", to = "1", x_pu = 0.0576, tap_ratio = -1.0 }"#,
        )
        .replace(
            r#"machine = "1"
angle_deg"#,
            r#"machine = "G9"
angle_deg"#,
        );
    let e = Case::from_toml_str_checked(&bad).unwrap_err();
    let CaseError::Invalid { issues, .. } = &e else {
        panic!("{e}")
    };
    let text = e.to_string();
    assert!(
        text.contains("disturbances[0].events[2].branches[0] = 7-55: no such line"),
        "{text}"
    );
    assert!(text.contains("transformers[0].tap_ratio = -1"), "{text}");
    assert!(
        text.contains("slack.machine = G9: no such machine"),
        "{text}"
    );
    assert!(issues.iter().all(|i| i.line.is_some()), "{text}");

    // Both an infinite bus and a slack machine; an unknown event kind.
    let both = WSCC9.replace(
        "[slack]",
        "[infinite_bus]\nbus = \"1\"\nv_pu = 1.0\n\n[slack]",
    );
    let e = Case::from_toml_str_checked(&both).unwrap_err().to_string();
    assert!(e.contains("not both"), "{e}");
    let kind = WSCC9.replace("kind = \"clear-fault\"", "kind = \"clear\"");
    let e = Case::from_toml_str_checked(&kind).unwrap_err().to_string();
    assert!(e.contains("clear") && e.contains("line "), "{e}");

    // Several operating points and none named.
    let study = Case::default_study();
    let e = study.operating_point_or_only(None).unwrap_err().to_string();
    assert!(e.contains("I, II"), "{e}");
}

/// Bus `VM`, `VA` columns of a MATPOWER v2 file's `mpc.bus` table, in file order.
fn matpower_bus_solution(text: &str) -> Vec<(String, f64, f64)> {
    let body = text
        .split("mpc.bus = [")
        .nth(1)
        .and_then(|s| s.split("];").next())
        .expect("mpc.bus table");
    body.lines()
        .map(|l| l.trim().trim_end_matches(';'))
        .filter(|l| !l.is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split_whitespace().collect();
            (
                c[0].to_string(),
                c[7].parse().unwrap(),
                c[8].parse().unwrap(),
            )
        })
        .collect()
}

/// IEEE 39 (taps, shunts, loads at generator buses, machines on their own bases) against
/// the solution printed in the MATPOWER file it was transcribed from.
#[test]
fn ieee39_load_flow_matches_matpower_solution() {
    let case = Case::from_toml_str_checked(include_str!("fixtures/ieee39_hand.toml")).unwrap();
    let want = matpower_bus_solution(include_str!("../cases/ieee39/ieee39_gencls.m"));
    let sol = lf(&case, &Stage::Intact);
    let got = sol.bus_voltages();
    assert_eq!(got.len(), 39);
    let (mut dv, mut da) = (0.0_f64, 0.0_f64);
    for (b, (name, vm, va)) in got.iter().zip(&want) {
        assert_eq!(&b.name, name);
        dv = dv.max((b.v_pu - vm).abs());
        da = da.max((b.angle_deg - va).abs());
    }
    println!("IEEE 39: largest |V| difference {dv:.2e} p.u., angle {da:.2e} deg");
    assert!(dv < 1e-6, "|V| differs by {dv}");
    assert!(da < 1e-4, "angle differs by {da} deg");
}

/// The machines' initial state on WSCC 9 (slack machine, power loads) is an equilibrium
/// of the reduced network the transient uses: reduced currents equal the machines'
/// currents and `P_e` equals the `P_m` the plant gets (the slack's solved power).
#[test]
fn wscc9_initial_state_is_an_equilibrium_of_the_transient_network() {
    let case = wscc9();
    let eq = dfl_runtime::init::initialize(&case, "base").unwrap();
    let tc = transient_case(&case, "base").unwrap();
    let cur = eq.reduced.as_ref().unwrap().currents(&eq.sources());
    for (k, m) in eq.machines.iter().enumerate() {
        let i = eq.load_flow.machines[k].i;
        assert!(
            (cur[k] - i).norm() < 1e-10,
            "machine {k}: {} vs {i}",
            cur[k]
        );
        let p_m = tc.operating_points[0].machines[k].p_m_pu;
        assert_relative_eq!(m.p_e, p_m, epsilon = 1e-10);
    }
    assert_eq!(eq.infinite_voltage, Complex64::new(0.0, 0.0));
}

/// Load flow of a shipped imported case against the source file's printed solution,
/// buses in file order.
fn check_shipped(case_toml: &str, want: &[(String, f64, f64)], tol_v: f64, tol_deg: f64) {
    let case = Case::from_toml_str_checked(case_toml).unwrap();
    let sol = lf(&case, &Stage::Intact);
    let got = sol.bus_voltages();
    assert_eq!(got.len(), want.len());
    let (mut dv, mut da) = (0.0_f64, 0.0_f64);
    for (b, (name, vm, va)) in got.iter().zip(want) {
        assert_eq!(&b.name, name);
        dv = dv.max((b.v_pu - vm).abs());
        da = da.max((b.angle_deg - va).abs());
    }
    println!(
        "{}: largest |V| difference {dv:.2e} p.u., angle {da:.2e} deg",
        case.name
    );
    assert!(dv < tol_v, "{}: |V| differs by {dv}", case.name);
    assert!(da < tol_deg, "{}: angle differs by {da} deg", case.name);
}

/// The importer's shipped WSCC 9 and IEEE 39 (from the RAW files) load-flow to the
/// MATPOWER files' VM/VA columns to 1e-6 p.u. and 1e-4 deg.
#[test]
fn shipped_wscc9_and_ieee39_match_matpower_solution() {
    check_shipped(
        include_str!("../cases/wscc9/wscc9.toml"),
        &matpower_bus_solution(include_str!("../cases/wscc9/wscc9_gencls.m")),
        1e-6,
        1e-4,
    );
    check_shipped(
        include_str!("../cases/ieee39/ieee39.toml"),
        &matpower_bus_solution(include_str!("../cases/ieee39/ieee39_gencls.m")),
        1e-6,
        1e-4,
    );
}

/// Kundur's two-area system has only its RAW file, whose bus records print `VM` to 5
/// decimals and `VA` to 4, and that printed solution is itself loose: on this network
/// it leaves a power mismatch of about 7e-4 p.u. at the PQ buses (asserted below
/// 2e-3), and its generator `PG`, `QG` are not the solved values. So the agreement
/// asked for is only that of the printed solution: 2e-5 p.u. and 5e-3 deg (measured:
/// 8.3e-6 p.u., 2.4e-3 deg).
#[test]
fn shipped_kundur_matches_its_raw_solution() {
    let raw = include_str!("../cases/kundur/kundur.raw");
    let want: Vec<(String, f64, f64)> = raw
        .lines()
        .skip(3)
        .take_while(|l| !l.trim_start().starts_with("0 /"))
        .map(|l| {
            let c: Vec<&str> = l.split(',').map(str::trim).collect();
            (
                c[0].to_string(),
                c[7].parse().unwrap(),
                c[8].parse().unwrap(),
            )
        })
        .collect();
    let case = Case::from_toml_str_checked(include_str!("../cases/kundur/kundur.toml")).unwrap();
    let sol = lf(&case, &Stage::Intact);
    // Power mismatch of the printed solution on this Y-bus at the PQ buses (zero
    // injection or constant-power load): how well the source's own solution converged.
    let net = &sol.network;
    let y = net.ybus();
    let v: Vec<Complex64> = want
        .iter()
        .map(|(_, vm, va)| Complex64::from_polar(*vm, va.to_radians()))
        .collect();
    let mut worst = 0.0_f64;
    for (k, node) in net.nodes().iter().enumerate() {
        if net.machine_nodes().contains(&k) {
            continue;
        }
        let s: Complex64 = v[k]
            * (0..v.len())
                .map(|j| y[(k, j)] * v[j])
                .sum::<Complex64>()
                .conj();
        let load: Complex64 = case
            .loads
            .iter()
            .filter(|l| l.bus == node.name)
            .map(|l| Complex64::new(l.p_pu, l.q_pu))
            .sum();
        worst = worst.max((s + load).norm());
    }
    println!("kundur: printed solution's mismatch {worst:.2e} p.u.");
    assert!(worst > 1e-4 && worst < 2e-3, "{worst}");
    check_shipped(
        include_str!("../cases/kundur/kundur.toml"),
        &want,
        2e-5,
        5e-3,
    );
}

/// `dfl loadflow --case F --json` on a case with one operating point: no `--op`, and
/// `buses: [{name, v_pu, angle_deg}]` with the slack's given angle kept.
#[test]
fn loadflow_json_lists_buses_without_op() {
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/wscc9_hand.toml"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args([
            "loadflow",
            "--case",
            fixture,
            "--plant",
            "classical",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let buses = v["buses"].as_array().unwrap();
    assert_eq!(buses.len(), 9);
    for (b, (vm, va)) in buses.iter().zip(WSCC9_SOLUTION) {
        assert!((b["v_pu"].as_f64().unwrap() - vm).abs() < 1e-6, "{b}");
        assert!((b["angle_deg"].as_f64().unwrap() - va).abs() < 1e-4, "{b}");
    }
    assert_eq!(buses[0]["name"], "1");
    assert!((buses[0]["angle_deg"].as_f64().unwrap() - 1.92536096e-16).abs() < 1e-15);
    // The study case has two operating points: --op is needed and the error names them.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(["loadflow", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("I, II") && err.contains("--op"), "{err}");
}

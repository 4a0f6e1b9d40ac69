//! Control components on the dense plant: IEEE 14 (GENROU machines) with the exciters,
//! governors and stabilizers of its DYR file (ESST3A, EXST1, TGOV1, IEEEG1, IEEEST,
//! ST2CUT). The assembled Jacobian against central finite differences, the rest point
//! from the load flow (residual and a 10 s run without disturbance), a voltage-reference
//! step through the components' limit events, and the refusals (a signal the machine
//! model lacks, a law with an exciter).

use std::path::PathBuf;

use dfl_model_api::{ComponentModel, Role};
use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::control;
use dfl_runtime::disturbance::Disturbance;
use dfl_runtime::plant::{ComponentData, Law, MachineControls};
use dfl_runtime::scenario::{
    Prepared, SimSpec, build_plant_with_components, initial_vector, prepare, simulate_plant,
};

mod common;
use common::check_jacobian;

fn case_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/ieee14")
}

fn ieee14() -> Case {
    Case::load(case_dir().join("ieee14.toml")).unwrap()
}

/// Every machine's components as `ieee14.toml` lists them (imported from its DYR file by
/// `dfl case import`), on machine bases `mva_ratio` times the system's.
fn dyr_controls(case: &Case, mva_ratio: &[f64]) -> Vec<MachineControls> {
    MachineControls::of_case(case)
        .into_iter()
        .zip(mva_ratio)
        .map(|(mut c, r)| {
            c.mva_ratio = *r;
            c
        })
        .collect()
}

/// No disturbance: an empty event list.
fn no_fault() -> Disturbance {
    Disturbance::Events {
        name: "rest".into(),
        events: Vec::new(),
    }
}

fn spec(case: &Case, law: Law, t_end: f64) -> SimSpec {
    let mut s = SimSpec::new(case, "base", no_fault(), law, None);
    s.t_end = t_end;
    s.out_step = 0.5;
    s
}

fn prepared(case: &Case, t_end: f64) -> (Prepared, SimSpec) {
    let sp = spec(case, Law::None, t_end);
    (prepare(case, &sp).unwrap(), sp)
}

#[test]
fn jacobian_with_components_matches_finite_differences() {
    let case = ieee14();
    let (prep, sp) = prepared(&case, 1.0);
    // Machines 1 (ESST3A reads the currents, ST2CUT the powers) and 2 on machine bases
    // unlike the system's: the base conversions of the currents, powers and P_m enter
    // the rows.
    let mut ratio = vec![1.0; case.machines.len()];
    ratio[0] = 0.8;
    ratio[1] = 1.25;
    let controls = dyr_controls(&case, &ratio);
    let roles: usize = controls
        .iter()
        .map(|c| {
            [
                c.exciter.is_some(),
                c.governor.is_some(),
                c.stabilizer.is_some(),
            ]
            .iter()
            .filter(|b| **b)
            .count()
        })
        .sum();
    assert_eq!(
        roles, 13,
        "IEEE 14's DYR: 5 exciters, 5 governors, 3 stabilizers"
    );
    let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
    assert!(plant.has_components());
    assert!(plant.n_diff() > plant.layout.n_machine_states);
    let mut y = initial_vector(&prep, &plant);
    for (k, v) in y.iter_mut().enumerate() {
        *v += 0.01 * ((k as f64 * 1.7).sin() + 0.3);
    }
    check_jacobian(&mut plant, &y, "all limits free");
    // Every component limit onto its upper side (clip and cutoff rows become bounds and
    // zeros, anti-windup states are held, rate-limited states follow the rate bound).
    use dfl_numerics::radau5::DaeSystem;
    let ne = plant.n_events();
    assert!(ne > 0);
    for e in (0..ne).step_by(2) {
        plant.switch_limiter(e);
    }
    check_jacobian(&mut plant, &y, "limits on their upper side");
    // Component unknowns are named after their variable and machine.
    let names: Vec<String> = (0..plant.n()).map(|k| plant.layout.name(k)).collect();
    assert!(names.iter().any(|s| s == "p_mech_1"), "{names:?}");
    assert!(
        names.iter().all(|s| !s.starts_with("unknown_")),
        "{names:?}"
    );
}

#[test]
fn components_rest_at_the_load_flow_point_for_10_s() {
    rest_for_10_s(&ieee14(), "IEEE 14");
}

/// The variants of IEEE 14 whose components have states that their own equations do not
/// fix at rest (rest equations): ESST4B with KIR = 0 and KIM = 0 on machine 6, ST2CUT with
/// its cutoff relative to the rest voltage (VCU = 0.05, VCL = -0.1) on machine 2. Exact
/// rest point, at rest for 10 s, Jacobian against finite differences.
#[test]
fn components_with_rest_equations_rest_and_match_finite_differences() {
    for (file, what) in [
        ("ieee14_esst4b.toml", "ESST4B with KIR = KIM = 0"),
        ("ieee14_st2cut_vc.toml", "ST2CUT with VCU, VCL"),
    ] {
        let case = Case::load(case_dir().join(file)).unwrap();
        let models: Vec<&str> = MachineControls::of_case(&case)
            .iter()
            .flat_map(|c| [&c.exciter, &c.stabilizer])
            .flatten()
            .map(|d| d.model.name)
            .collect();
        assert!(
            models.contains(&"esst4b") || file != "ieee14_esst4b.toml",
            "{models:?}"
        );
        rest_for_10_s(&case, what);
        let (prep, sp) = prepared(&case, 1.0);
        let controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
        let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
        let mut y = initial_vector(&prep, &plant);
        for (k, v) in y.iter_mut().enumerate() {
            *v += 0.01 * ((k as f64 * 1.7).sin() + 0.3);
        }
        check_jacobian(&mut plant, &y, what);
    }
}

/// The input codes 2 (bus frequency, ANDES's BusFreq filter of the terminal bus angle) and
/// 6 (dV/dt through a washout) of the IEEE 14 variants: machine 3's IEEEST on each, machine
/// 2's ST2CUT on both (ICS1 = 2, ICS2 = 6, sharing the filters): exact rest point, at rest
/// for 10 s, Jacobian (the terminal-angle rows included) against finite differences.
#[test]
fn bus_frequency_and_dvdt_inputs_rest_and_match_finite_differences() {
    for (file, machine, model, codes) in [
        ("ieee14_ieeest_freq.toml", 2, "ieeest", &[("ics", 2.0)][..]),
        ("ieee14_ieeest_dvdt.toml", 2, "ieeest", &[("ics", 6.0)][..]),
        (
            "ieee14_st2cut_freq_dvdt.toml",
            1,
            "st2cut",
            &[("ics_1", 2.0), ("ics_2", 6.0)][..],
        ),
    ] {
        let case = Case::load(case_dir().join(file)).unwrap();
        let c = &MachineControls::of_case(&case)[machine];
        let st = c.stabilizer.as_ref().expect("the variant's stabilizer");
        assert_eq!(st.model.name, model);
        for (name, ics) in codes {
            let k = st
                .model
                .params
                .iter()
                .position(|p| p.name == *name)
                .unwrap();
            assert_eq!(st.params[k], *ics, "{file}: {name}");
        }
        let what = format!("{model} with {codes:?}");
        rest_for_10_s(&case, &what);
        let (prep, sp) = prepared(&case, 1.0);
        let controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
        let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
        let mut y = initial_vector(&prep, &plant);
        for (k, v) in y.iter_mut().enumerate() {
            *v += 0.01 * ((k as f64 * 1.7).sin() + 0.3);
        }
        check_jacobian(&mut plant, &y, &what);
    }
}

/// A bolted fault on the terminal bus of the machine whose IEEEST reads the bus frequency
/// (machine 3, bus 3): the terminal voltage is zero in the fault, its angle undefined; the
/// machine's angle output is its rotor angle there (modelgen `terminal_angle`), with finite
/// derivatives, and the run rides through.
#[test]
fn a_bolted_fault_on_the_bus_of_a_bus_frequency_stabilizer_rides_through() {
    use dfl_runtime::case::Event;
    let case = Case::load(case_dir().join("ieee14_ieeest_freq.toml")).unwrap();
    let mut sp = spec(&case, Law::None, 3.0);
    sp.disturbance = Disturbance::Events {
        name: "bus 3 fault".into(),
        events: vec![
            Event::BusFault {
                t_s: 0.5,
                bus: "3".into(),
                r_f_pu: 0.0,
                x_f_pu: 0.0,
            },
            Event::ClearFault { t_s: 0.58 },
        ],
    };
    let prep = prepare(&case, &sp).unwrap();
    let controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
    let plant = build_plant_with_components(&prep, &sp, controls.clone()).unwrap();
    let y0 = initial_vector(&prep, &plant);
    let (r, y_end) = simulate_plant(&prep, &sp, plant, y0).unwrap();
    assert!(r.stable);
    assert!((r.t_final - 3.0).abs() < 1e-9);
    assert!(y_end.iter().all(|v| v.is_finite()));
    // In the fault stage the Jacobian is finite and matches differences.
    let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
    dfl_runtime::plant::StudyPlant::set_stage(&mut plant, &prep.stages, 1);
    let mut y = initial_vector(&prep, &plant);
    for (k, v) in y.iter_mut().enumerate() {
        *v += 0.01 * ((k as f64 * 1.7).sin() + 0.3);
    }
    check_jacobian(&mut plant, &y, "IEEEST ICS = 2, bolted fault on its bus");
}

/// An IEEEST with ICS = 2 and the IEEE 14 record's data otherwise (KS = 20).
fn ieeest_bus_frequency() -> ComponentData {
    let model = control::model("ieeest").unwrap();
    let values = [
        ("ics", 2.0),
        ("t_4", 0.75),
        ("t_5", 1.0),
        ("t_6", 4.2),
        ("k_s", 20.0),
        ("ls_max", 0.1),
        ("ls_min", -0.1),
    ];
    let params = model
        .params
        .iter()
        .map(|p| {
            values
                .iter()
                .find(|(n, _)| *n == p.name)
                .map(|(_, v)| *v)
                .or(p.default)
                .unwrap_or(0.0)
        })
        .collect();
    ComponentData { model, params }
}

/// At rest the lag of ANDES's BusFreq (IEEEST code 2) holds the terminal voltage angle
/// `theta_t`: it equals the load-flow angle of the machine's terminal bus, on GENROU
/// (IEEE 14, every machine) and on the two-axis and one-axis models (the default study);
/// the plants' Jacobians with the angle rows match finite differences.
#[test]
fn the_terminal_angle_is_the_load_flow_bus_angle_at_rest() {
    let check = |prep: &Prepared, plant: &dfl_runtime::plant::Plant, what: &str| {
        let y0 = initial_vector(prep, plant);
        let names: Vec<String> = (0..plant.n()).map(|k| plant.layout.name(k)).collect();
        let mut seen = 0;
        for (i, t) in prep.pre.load_flow.machines.iter().enumerate() {
            let Some(k) = names.iter().position(|n| *n == format!("bf_l_{}", i + 1)) else {
                continue;
            };
            let (theta, lf) = (y0[k], t.v.arg());
            assert!(
                (theta - lf).abs() < 1e-12,
                "{what}, machine {}: theta_t {theta} vs load-flow angle {lf}",
                i + 1
            );
            seen += 1;
        }
        assert!(seen > 0, "{what}: no IEEEST: {names:?}");
        seen
    };
    let case = ieee14();
    let (prep, sp) = prepared(&case, 1.0);
    let mut controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
    for c in &mut controls {
        c.stabilizer = Some(ieeest_bus_frequency());
    }
    let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
    assert_eq!(check(&prep, &plant, "IEEE 14"), 5);
    let mut y = initial_vector(&prep, &plant);
    for (k, v) in y.iter_mut().enumerate() {
        *v += 0.01 * ((k as f64 * 1.7).sin() + 0.3);
    }
    check_jacobian(&mut plant, &y, "IEEE 14, IEEEST code 2 on every machine");
    for kind in [ModelKind::TwoAxis, ModelKind::OneAxis] {
        let case = Case::default_study();
        let mut sp = spec(&case, Law::None, 1.0);
        sp.plant = Some(kind);
        sp.op = "II".into();
        let prep = prepare(&case, &sp).unwrap();
        let controls: Vec<MachineControls> = [1.0, 0.5]
            .iter()
            .map(|&r| {
                let mut c = sexs_tgov1(r);
                c.stabilizer = Some(ieeest_bus_frequency());
                c
            })
            .collect();
        let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
        assert_eq!(check(&prep, &plant, &format!("{kind:?}")), 2);
        let mut y = initial_vector(&prep, &plant);
        for (k, v) in y.iter_mut().enumerate() {
            *v += 0.01 * ((k as f64 * 1.3).cos() + 0.2);
        }
        check_jacobian(&mut plant, &y, &format!("{kind:?}, IEEEST code 2"));
    }
}

fn rest_for_10_s(case: &Case, what: &str) {
    let (prep, sp) = prepared(case, 10.0);
    let controls = dyr_controls(case, &vec![1.0; case.machines.len()]);
    let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
    let y0 = initial_vector(&prep, &plant);
    let mut f = vec![0.0; plant.n()];
    plant.eval(&y0, &mut f, None);
    let (k, worst) =
        f.iter().enumerate().fold(
            (0, 0.0_f64),
            |a, (k, v)| if v.abs() > a.1 { (k, v.abs()) } else { a },
        );
    assert!(
        worst < 1e-10,
        "{what}: residual {worst:e} at {}",
        plant.layout.name(k)
    );
    // Each exciter's output is its machine's E_f, each governor's its P_m.
    for (i, mi) in prep.pre.machines.iter().enumerate() {
        let e = plant.component_output(i, Role::Exciter).unwrap();
        assert!(
            (y0[e] - mi.e_f).abs() < 1e-11,
            "machine {}: E_fd {} vs {}",
            i + 1,
            y0[e],
            mi.e_f
        );
        let g = plant.component_output(i, Role::Governor).unwrap();
        assert!((y0[g] - plant.machines[i].p_m).abs() < 1e-11);
        assert!(
            plant
                .setpoint(i, Role::Exciter)
                .is_some_and(|v| v.is_finite())
        );
    }
    let n = plant.n();
    let names: Vec<String> = (0..n).map(|k| plant.layout.name(k)).collect();
    let n_diff = plant.n_diff();
    let (r, y_end) = simulate_plant(&prep, &sp, plant, y0.clone()).unwrap();
    assert!(r.stable);
    assert!((r.t_final - 10.0).abs() < 1e-9);
    // G6's TGOV1 valve rests exactly on its lower limit (P_m = V_MIN = 0.3 in the
    // data): its mode may switch at a rounding-level crossing, nothing else may.
    assert!(
        r.limiter_switches <= 2,
        "{} limit events at rest",
        r.limiter_switches
    );
    let first = &r.rows[0];
    let mut drift = 0.0_f64;
    for row in &r.rows {
        for (c, name) in r.header.iter().enumerate() {
            let scale = if name.ends_with("_deg") {
                1f64.to_radians()
            } else {
                1.0
            };
            if name != "t" {
                drift = drift.max(((row[c] - first[c]) * scale).abs());
            }
        }
    }
    // Every unknown at the end (machine and component states, algebraic variables).
    let (k, end_drift) = y_end
        .iter()
        .zip(&y0)
        .enumerate()
        .fold((0, 0.0_f64), |a, (k, (e, s))| {
            if (e - s).abs() > a.1 {
                (k, (e - s).abs())
            } else {
                a
            }
        });
    eprintln!(
        "{what} GENROU with components ({n} unknowns, {n_diff} differential): residual at rest {worst:e}; largest drift over 10 s {drift:e} (recorded columns), {end_drift:e} (unknowns at 10 s, at {})",
        names[k]
    );
    assert!(drift < 1e-8, "{what}: largest drift {drift:e}");
    assert!(
        end_drift < 1e-8,
        "{what}: largest drift {end_drift:e} at {}",
        names[k]
    );
}

#[test]
fn voltage_reference_step_raises_the_field_through_limit_events() {
    let case = ieee14();
    let (prep, sp) = prepared(&case, 5.0);
    let controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
    let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
    let y0 = initial_vector(&prep, &plant);
    // Machine 1 (ESST3A, input limits +-0.2): a reference step of 0.3 drives its
    // voltage error past the limit.
    let v_ref = plant.setpoint(0, Role::Exciter).unwrap();
    assert!(plant.set_setpoint(0, Role::Exciter, v_ref + 0.3));
    let e_q0 = y0[plant.layout.state(0, "e_q_prime").unwrap()];
    let (r, y_end) = simulate_plant(&prep, &sp, plant, y0.clone()).unwrap();
    assert!((r.t_final - 5.0).abs() < 1e-9);
    assert!(r.limiter_switches > 0, "no component limit event fired");
    let col = |name: &str| r.header.iter().position(|h| h == name).unwrap();
    let last = r.rows.last().unwrap();
    let (e_f0, e_f1) = (r.rows[0][col("e_f_1")], last[col("e_f_1")]);
    eprintln!(
        "v_ref step: {} limit events, E_fd {e_f0} -> {e_f1}, E'_q {e_q0} -> {}",
        r.limiter_switches,
        last[col("e_q_prime_1")]
    );
    // A higher voltage reference raises the field voltage and the field flux.
    assert!(e_f1 > e_f0 + 0.05, "E_fd {e_f0} -> {e_f1}");
    assert!(last[col("e_q_prime_1")] > e_q0 + 1e-3);
    // The terminal voltage rises towards the new reference (a plant of the same build
    // evaluates it at the start and at the end).
    let controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
    let mut probe = build_plant_with_components(&prep, &sp, controls).unwrap();
    let mut f = vec![0.0; probe.n()];
    probe.eval(&y0, &mut f, None);
    let v_t0 = probe.signals[0].v_t;
    probe.eval(&y_end, &mut f, None);
    let v_t1 = probe.signals[0].v_t;
    eprintln!(
        "V_t of G1: {v_t0} -> {v_t1} (reference {v_ref} -> {})",
        v_ref + 0.3
    );
    assert!(v_t1 > v_t0 + 0.01, "V_t {v_t0} -> {v_t1}");
    assert!((v_ref + 0.3 - v_t1).abs() < (v_ref + 0.3 - v_t0).abs());
}

#[test]
fn components_needing_signals_the_machine_lacks_are_refused() {
    let mut case = ieee14();
    for m in &mut case.machines {
        m.model = ModelKind::TwoAxis;
    }
    let (prep, sp) = prepared(&case, 1.0);
    // ESST3A reads v_d, v_q and xad_ifd: the two-axis model has none of them.
    let controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
    let e = build_plant_with_components(&prep, &sp, controls)
        .err()
        .expect("ESST3A on a two-axis machine is refused")
        .to_string();
    assert!(e.contains("machine G1 (two-axis model)"), "{e}");
    assert!(e.contains("exciter esst3a"), "{e}");
    assert!(e.contains("reads v_d"), "{e}");
}

#[test]
fn a_law_with_an_exciter_is_refused() {
    let case = Case::default_study();
    let fault = case.fault("near-h1-0.66").unwrap().clone();
    let sp = SimSpec::new(&case, "II", fault, Law::Proposed, Some(ModelKind::OneAxis));
    let prep = prepare(&case, &sp).unwrap();
    let sexs = control::model("sexs").unwrap();
    let params: Vec<f64> = sexs
        .params
        .iter()
        .map(|p| p.default.unwrap_or(1.0))
        .collect();
    let mut controls: Vec<MachineControls> = (0..case.machines.len())
        .map(|_| MachineControls::none(1.0))
        .collect();
    controls[0].exciter = Some(ComponentData {
        model: sexs,
        params,
    });
    let e = build_plant_with_components(&prep, &sp, controls)
        .err()
        .expect("a law with an exciter is refused")
        .to_string();
    assert!(e.contains("law proposed") && e.contains("machine 1"), "{e}");
    // Without components the same constructor builds the plant of build_plant.
    let none: Vec<MachineControls> = (0..case.machines.len())
        .map(|_| MachineControls::none(1.0))
        .collect();
    let p = build_plant_with_components(&prep, &sp, none).unwrap();
    assert!(!p.has_components());
}

#[test]
fn misplaced_or_unrestable_components_are_refused_naming_the_machine() {
    let case = ieee14();
    let (prep, sp) = prepared(&case, 1.0);
    let ones = vec![1.0; case.machines.len()];
    let build = |controls: Vec<MachineControls>| {
        build_plant_with_components(&prep, &sp, controls)
            .err()
            .expect("refused")
            .to_string()
    };
    // A governor attached as the exciter.
    let mut c = dyr_controls(&case, &ones);
    c[1].exciter = c[1].governor.clone();
    let e = build(c);
    assert!(
        e.contains("machine G2 (genrou model): exciter ieeeg1 is a governor model"),
        "{e}"
    );
    // A stabilizer without an exciter.
    let mut c = dyr_controls(&case, &ones);
    c[0].exciter = None;
    let e = build(c);
    assert!(
        e.contains("machine G1 (genrou model): stabilizer st2cut") && e.contains("no exciter"),
        "{e}"
    );
    // Too few parameters.
    let mut c = dyr_controls(&case, &ones);
    c[2].governor.as_mut().unwrap().params.pop();
    let e = build(c);
    assert!(
        e.contains("machine G3 (genrou model): governor ieeeg1 takes 22 parameters, 21 given"),
        "{e}"
    );
    // A valve limit below the operating point's P_m (G1's P_m exceeds 0.8): no rest point.
    let mut c = dyr_controls(&case, &ones);
    let tgov1 = c[0].governor.as_mut().unwrap();
    let v_max = tgov1
        .model
        .params
        .iter()
        .position(|p| p.name == "v_max")
        .unwrap();
    tgov1.params[v_max] = 0.5;
    let e = build(c);
    assert!(
        e.contains("machine G1 (genrou model): governor tgov1 cannot rest at the operating point"),
        "{e}"
    );
    assert!(e.contains("above its limit"), "{e}");
}

#[test]
fn short_bus_fault_rides_through_with_the_components() {
    use dfl_runtime::case::Event;
    let case = ieee14();
    let mut sp = spec(&case, Law::None, 8.0);
    // A bolted fault at bus 4 for 80 ms, cleared without a topology change.
    sp.disturbance = Disturbance::Events {
        name: "bus 4 fault".into(),
        events: vec![
            Event::BusFault {
                t_s: 0.5,
                bus: "4".into(),
                r_f_pu: 0.0,
                x_f_pu: 0.0,
            },
            Event::ClearFault { t_s: 0.58 },
        ],
    };
    let prep = prepare(&case, &sp).unwrap();
    let controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
    let plant = build_plant_with_components(&prep, &sp, controls).unwrap();
    let y0 = initial_vector(&prep, &plant);
    let (r, y_end) = simulate_plant(&prep, &sp, plant, y0.clone()).unwrap();
    assert!(r.stable);
    assert!((r.t_final - 8.0).abs() < 1e-9);
    // The voltage dip drives the exciters onto their limits (and off again).
    assert!(
        r.limiter_switches >= 2,
        "{} limit events",
        r.limiter_switches
    );
    // After clearing, the machines return towards the pre-fault point: terminal
    // voltages within 1 % of the operating point's.
    let controls = dyr_controls(&case, &vec![1.0; case.machines.len()]);
    let mut probe = build_plant_with_components(&prep, &sp, controls).unwrap();
    let mut f = vec![0.0; probe.n()];
    probe.eval(&y0, &mut f, None);
    let v0: Vec<f64> = probe.signals.iter().map(|s| s.v_t).collect();
    probe.eval(&y_end, &mut f, None);
    for (i, s) in probe.signals.iter().enumerate() {
        eprintln!("G{}: V_t {} -> {}", i + 1, v0[i], s.v_t);
        assert!(
            (s.v_t - v0[i]).abs() < 0.01 * v0[i],
            "machine {}: V_t {} -> {}",
            i + 1,
            v0[i],
            s.v_t
        );
    }
    eprintln!(
        "bus fault: {} limit events, {:?}",
        r.limiter_switches, r.stats
    );
}

/// SEXS exciter (reads `v_t` only) and TGOV1 governor with typical data.
fn sexs_tgov1(mva_ratio: f64) -> MachineControls {
    let named = |model: &'static ComponentModel, values: &[(&str, f64)]| ComponentData {
        model,
        params: model
            .params
            .iter()
            .map(|p| {
                values
                    .iter()
                    .find(|(n, _)| *n == p.name)
                    .map(|(_, v)| *v)
                    .or(p.default)
                    .unwrap_or_else(|| panic!("{}: no value for {}", model.name, p.name))
            })
            .collect(),
    };
    let mut c = MachineControls::none(mva_ratio);
    c.exciter = Some(named(
        control::model("sexs").unwrap(),
        &[
            ("t_a_t_b", 0.1),
            ("t_b", 10.0),
            ("k", 100.0),
            ("t_e", 0.05),
            ("e_min", -3.0),
            ("e_max", 6.0),
        ],
    ));
    c.governor = Some(named(
        control::model("tgov1").unwrap(),
        &[
            ("r", 0.05),
            ("t_1", 0.5),
            ("v_max", 10.0),
            ("v_min", 0.0),
            ("t_2", 1.0),
            ("t_3", 3.0),
            ("d_t", 0.0),
        ],
    ));
    c
}

#[test]
fn components_on_two_axis_and_one_axis_machines() {
    // The default study (two machines and an infinite bus) on the two-axis model (its
    // algebraic source psi couples with the components' rows) and on the one-axis model.
    for kind in [ModelKind::TwoAxis, ModelKind::OneAxis] {
        let case = Case::default_study();
        let mut sp = spec(&case, Law::None, 5.0);
        sp.plant = Some(kind);
        sp.op = "II".into();
        let prep = prepare(&case, &sp).unwrap();
        let controls = vec![sexs_tgov1(1.0), sexs_tgov1(0.5)];
        let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
        let y0 = initial_vector(&prep, &plant);
        let mut f = vec![0.0; plant.n()];
        plant.eval(&y0, &mut f, None);
        let worst = f.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        assert!(worst < 1e-10, "{kind:?}: residual at rest {worst:e}");
        let mut y = y0.clone();
        for (k, v) in y.iter_mut().enumerate() {
            *v += 0.01 * ((k as f64 * 1.3).cos() + 0.2);
        }
        check_jacobian(&mut plant, &y, &format!("{kind:?}"));
        let (r, y_end) = simulate_plant(&prep, &sp, plant, y0.clone()).unwrap();
        assert!(r.stable);
        let drift = y_end
            .iter()
            .zip(&y0)
            .fold(0.0_f64, |a, (e, s)| a.max((e - s).abs()));
        assert!(drift < 1e-8, "{kind:?}: drift {drift:e} over 5 s at rest");
    }
}

/// The TGOV1 governor of [`sexs_tgov1`] alone (under a law the exciter is the law's).
fn tgov1_only(mva_ratio: f64) -> MachineControls {
    let mut c = sexs_tgov1(mva_ratio);
    c.exciter = None;
    c
}

#[test]
fn laws_with_governors_rest_and_match_finite_differences() {
    // Every law on the one-axis and two-axis default study with a TGOV1 governor on each
    // machine (machine 2 on a base half the system's): the plant's Jacobian against
    // central differences, with the law free and on a limit, and the operating point
    // rests for 5 s.
    for kind in [ModelKind::OneAxis, ModelKind::TwoAxis] {
        for law in [Law::Existing, Law::Alternative, Law::Proposed] {
            let what = format!("{kind:?}, law {}", law.name());
            let case = Case::default_study();
            let mut sp = spec(&case, law, 5.0);
            sp.plant = Some(kind);
            sp.op = "II".into();
            let prep = prepare(&case, &sp).unwrap();
            let controls = vec![tgov1_only(1.0), tgov1_only(0.5)];
            let mut plant = build_plant_with_components(&prep, &sp, controls).unwrap();
            assert!(plant.has_components(), "{what}");
            let y0 = initial_vector(&prep, &plant);
            // The laws' outputs equal P_e only on the one-axis model and for the
            // existing and alternative laws: otherwise with the infinite bus the closed
            // loop rests at other angles than the load flow's (Plant::anchor_laws),
            // governors or not.
            let rests = kind == ModelKind::OneAxis && law != Law::Proposed;
            let mut f = vec![0.0; plant.n()];
            plant.eval(&y0, &mut f, None);
            let worst = f.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            assert!(
                !rests || worst < 1e-10,
                "{what}: residual at rest {worst:e}"
            );
            let g = plant.component_output(1, Role::Governor).unwrap();
            let mut y = y0.clone();
            for (k, v) in y.iter_mut().enumerate() {
                *v += 0.01 * ((k as f64 * 1.3).cos() + 0.2);
            }
            // The governor's output away from its rest value, so that P_m differs from
            // the operating point's.
            y[g] += 0.05;
            check_jacobian(&mut plant, &y, &format!("{what}, law free"));
            plant.switch_limiter(0);
            check_jacobian(&mut plant, &y, &format!("{what}, machine 1 on E_f,max"));
            plant.switch_limiter(0);
            if !rests {
                continue;
            }
            let (r, y_end) = simulate_plant(&prep, &sp, plant, y0.clone()).unwrap();
            assert!(r.stable, "{what}");
            assert_eq!(r.limiter_switches, 0, "{what}");
            let drift = y_end
                .iter()
                .zip(&y0)
                .fold(0.0_f64, |a, (e, s)| a.max((e - s).abs()));
            assert!(drift < 1e-8, "{what}: drift {drift:e} over 5 s at rest");
        }
    }
}

#[test]
fn a_law_with_governors_returns_to_rest() {
    // The default study's fault under the proposed law with TGOV1 governors (one-axis
    // machines): the governors move P_m in the swings, and the closed loop comes back to
    // rest at the post-fault operating point, the speed at zero and P_m at its reference
    // (a constant reference and no load change: the droop ends where it began).
    let case = Case::default_study();
    let fault = case.fault("near-h1-0.66").unwrap().clone();
    let mut sp = SimSpec::new(&case, "II", fault, Law::Proposed, Some(ModelKind::OneAxis));
    sp.t_end = 20.0;
    sp.out_step = 0.01;
    let prep = prepare(&case, &sp).unwrap();
    let plant =
        build_plant_with_components(&prep, &sp, vec![tgov1_only(1.0), tgov1_only(1.0)]).unwrap();
    let p_m0: Vec<f64> = plant.machines.iter().map(|m| m.p_m).collect();
    let y0 = initial_vector(&prep, &plant);
    let (r, _) = simulate_plant(&prep, &sp, plant, y0).unwrap();
    assert!(r.stable);
    let col = |name: &str| {
        r.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", r.header))
    };
    for (i, p0) in p_m0.iter().enumerate() {
        let (pc, wc) = (
            col(&format!("p_m_{}", i + 1)),
            col(&format!("omega_{}", i + 1)),
        );
        let swing = r
            .rows
            .iter()
            .map(|row| (row[pc] - p0).abs())
            .fold(0.0, f64::max);
        assert!(swing > 1e-3, "machine {}: P_m moved by {swing}", i + 1);
        let last = r.rows.last().unwrap();
        let speed = last[wc] - case.omega_0();
        assert!(
            speed.abs() < 1e-3,
            "machine {}: speed deviation {speed} rad/s at the end",
            i + 1
        );
        assert!(
            (last[pc] - p0).abs() < 1e-4,
            "machine {}: P_m {} at the end, reference {p0}",
            i + 1,
            last[pc]
        );
    }
}

#[test]
fn laws_with_kundurs_governors_rest_at_the_load_flow_point() {
    // The full Kundur case (no infinite bus: centre-of-inertia laws, anchored at the
    // operating point) on two-axis machines under each law: its EXDC2 exciters give way
    // to the law, its TGOV1 governors stay. The operating point is the closed loop's
    // rest: residual, Jacobian and 10 s without disturbance.
    let case =
        Case::load(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/kundur/kundur_full.toml"))
            .unwrap();
    for law in [Law::Existing, Law::Alternative, Law::Proposed] {
        let what = format!("law {}", law.name());
        let mut sp = spec(&case, law, 10.0);
        sp.plant = Some(ModelKind::TwoAxis);
        let prep = prepare(&case, &sp).unwrap();
        assert_eq!(prep.controls.len(), case.machines.len(), "{what}");
        assert!(
            prep.controls
                .iter()
                .all(|c| c.governor.is_some() && c.exciter.is_none() && c.stabilizer.is_none()),
            "{what}: governors only"
        );
        let mut plant = dfl_runtime::scenario::build_plant(&prep, &sp).unwrap();
        let y0 = initial_vector(&prep, &plant);
        let mut f = vec![0.0; plant.n()];
        plant.eval(&y0, &mut f, None);
        let (k, worst) =
            f.iter().enumerate().fold(
                (0, 0.0_f64),
                |a, (k, v)| if v.abs() > a.1 { (k, v.abs()) } else { a },
            );
        assert!(
            worst < 1e-10,
            "{what}: residual {worst:e} at {}",
            plant.layout.name(k)
        );
        let mut y = y0.clone();
        for (k, v) in y.iter_mut().enumerate() {
            *v += 0.005 * ((k as f64 * 0.7).sin() + 0.1);
        }
        check_jacobian(&mut plant, &y, &what);
        let (r, y_end) = simulate_plant(&prep, &sp, plant, y0.clone()).unwrap();
        assert!(r.stable, "{what}");
        let drift = y_end
            .iter()
            .zip(&y0)
            .fold(0.0_f64, |a, (e, s)| a.max((e - s).abs()));
        assert!(drift < 1e-8, "{what}: drift {drift:e} over 10 s at rest");
    }
}

/// The full Kundur case with the controller's entry for G1 removed: each law drives
/// G2-G4 only, and G1 keeps its own EXDC2 exciter (all four keep their TGOV1
/// governors). The operating point is the closed loop's rest (residual, Jacobian with
/// G1's `E_f` following its exciter, 10 s without disturbance), a bus fault rides
/// through with G1's `E_f` equal to its exciter's output at every output point, and the
/// run says per machine what drives its field.
#[test]
fn a_law_on_some_machines_keeps_the_others_exciters() {
    let mut case =
        Case::load(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/kundur/kundur_full.toml"))
            .unwrap();
    case.controller.machines.retain(|m| m.machine != "G1");
    for law in [Law::Existing, Law::Exact] {
        let what = format!("law {}", law.name());
        let mut sp = spec(&case, law, 10.0);
        sp.plant = Some(ModelKind::TwoAxis);
        let prep = prepare(&case, &sp).unwrap();
        assert!(
            prep.controls[0].exciter.is_some(),
            "{what}: G1 keeps its exciter"
        );
        assert!(
            prep.controls[1..]
                .iter()
                .all(|c| c.exciter.is_none() && c.governor.is_some()),
            "{what}: the law replaces the exciters of G2-G4"
        );
        assert_eq!(
            dfl_runtime::scenario::field_drives(&case, law),
            vec![
                "exciter exdc2".to_string(),
                format!("law {}", law.name()),
                format!("law {}", law.name()),
                format!("law {}", law.name()),
            ]
        );
        let mut plant = dfl_runtime::scenario::build_plant(&prep, &sp).unwrap();
        let exciter_name = plant
            .layout
            .name(plant.component_output(0, Role::Exciter).unwrap());
        let y0 = initial_vector(&prep, &plant);
        let mut f = vec![0.0; plant.n()];
        plant.eval(&y0, &mut f, None);
        let worst = f.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        assert!(worst < 1e-10, "{what}: residual {worst:e} at rest");
        let mut y = y0.clone();
        for (k, v) in y.iter_mut().enumerate() {
            *v += 0.005 * ((k as f64 * 0.7).sin() + 0.1);
        }
        check_jacobian(&mut plant, &y, &what);
        let (r, y_end) = simulate_plant(&prep, &sp, plant, y0.clone()).unwrap();
        assert!(r.stable, "{what}");
        let drift = y_end
            .iter()
            .zip(&y0)
            .fold(0.0_f64, |a, (e, s)| a.max((e - s).abs()));
        assert!(drift < 1e-8, "{what}: drift {drift:e} over 10 s at rest");

        // A bus fault: G1's field follows its exciter, the others' the law.
        let o = dfl_runtime::study::RunOptions {
            t_end: Some(5.0),
            bus_fault: Some(dfl_runtime::study::BusFaultOptions {
                bus: "7".into(),
                r_f: 0.0,
                x_f: 0.0,
                open: Vec::new(),
            }),
            law,
            plant: Some(ModelKind::TwoAxis),
            ..Default::default()
        };
        let mut sp =
            dfl_runtime::study::spec_from(&case, "base", &o, None, 0.2, &|_| "field").unwrap();
        sp.component_columns = true;
        let prep = prepare(&case, &sp).unwrap();
        let r = dfl_runtime::scenario::simulate_prepared(&prep, &sp).unwrap();
        assert!(r.stable, "{what}: the fault rides through");
        let col = |name: &str| {
            r.header
                .iter()
                .position(|h| h == name)
                .unwrap_or_else(|| panic!("no column {name} in {:?}", r.header))
        };
        let (e_f1, v_r1) = (col("e_f_1"), col(&exciter_name));
        let (mut moved, mut gap) = (0.0_f64, 0.0_f64);
        for row in &r.rows {
            moved = moved.max((row[e_f1] - r.rows[0][e_f1]).abs());
            gap = gap.max((row[e_f1] - row[v_r1]).abs());
        }
        assert!(moved > 0.1, "{what}: G1's exciter acts ({moved} p.u.)");
        assert!(
            gap < 1e-9,
            "{what}: G1's E_f is its exciter's output (gap {gap:e})"
        );
    }
}

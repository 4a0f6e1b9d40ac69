//! The generated model descriptors (`impl MachineModel`, `impl ControlLaw`): parameters
//! filled by name, the trait methods equal to the kernels they wrap, and the generated
//! steady state an equilibrium of the model's own equations, at CasADi's check points
//! (`generated/ir/*.json`, no Python needed).

use dfl_generated::{
    classical, flux_decay, genrou, gensal, law_alternative, law_existing, law_proposed, two_axis,
};
use dfl_model_api::{
    Buf, ControlLaw, LAW_GAIN_FIELDS, LawGains, MACHINE_DATA_FIELDS, MEASUREMENT_FIELDS,
    MachineData, MachineModel, MeasurementSource, Measurements, STEADY_STATE_FIELDS, Source,
};
use dfl_tests::{Function, Group, groups};

fn group(name: &str) -> Group {
    groups()
        .into_iter()
        .find(|g| g.group == name)
        .unwrap_or_else(|| panic!("no IR group {name}"))
}

fn function<'a>(g: &'a Group, name: &str) -> &'a Function {
    g.functions
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("{}: no function {name}", g.group))
}

fn components(f: &Function, port: &str) -> Vec<String> {
    f.inputs
        .iter()
        .chain(&f.outputs)
        .find(|p| p.name == port)
        .and_then(|p| p.components.clone())
        .unwrap_or_else(|| panic!("{}: no port {port} with components", f.name))
}

/// Machine data with a distinct value per field (the field's position + 1, over 8).
fn distinct_data() -> MachineData {
    let v = |name: &str| {
        (MACHINE_DATA_FIELDS.iter().position(|f| *f == name).unwrap() + 1) as f64 / 8.0
    };
    MachineData {
        omega_0: v("omega_0"),
        h: v("h"),
        d: v("d"),
        x_d: v("x_d"),
        x_d_prime: v("x_d_prime"),
        x_q: v("x_q"),
        x_q_prime: v("x_q_prime"),
        r_a: v("r_a"),
        t_do_prime: v("t_do_prime"),
        t_qo_prime: v("t_qo_prime"),
        k_e: v("k_e"),
        p_m: v("p_m"),
        e_q_prime: v("e_q_prime"),
        x_d_dprime: v("x_d_dprime"),
        x_l: v("x_l"),
        t_do_dprime: v("t_do_dprime"),
        t_qo_dprime: v("t_qo_dprime"),
        s_1_0: v("s_1_0"),
        s_1_2: v("s_1_2"),
    }
}

fn field_value(d: &MachineData, name: &str) -> f64 {
    let i = MACHINE_DATA_FIELDS
        .iter()
        .position(|f| *f == name)
        .unwrap_or_else(|| panic!("{name} is not a MachineData field"));
    let _ = d;
    (i + 1) as f64 / 8.0
}

/// Machine data that gives the kernel parameter vector `p` (components `names`).
fn data_from(names: &[String], p: &[f64], base: MachineData) -> MachineData {
    let mut d = base;
    for (n, v) in names.iter().zip(p) {
        let slot = match n.as_str() {
            "omega_0" => &mut d.omega_0,
            "h" => &mut d.h,
            "d" => &mut d.d,
            "x_d" => &mut d.x_d,
            "x_d_prime" => &mut d.x_d_prime,
            "x_q" => &mut d.x_q,
            "x_q_prime" => &mut d.x_q_prime,
            "r_a" => &mut d.r_a,
            "t_do_prime" => &mut d.t_do_prime,
            "t_qo_prime" => &mut d.t_qo_prime,
            "k_e" => &mut d.k_e,
            "p_m" => &mut d.p_m,
            "e_q_prime" => &mut d.e_q_prime,
            "x_d_dprime" => &mut d.x_d_dprime,
            "x_l" => &mut d.x_l,
            "t_do_dprime" => &mut d.t_do_dprime,
            "t_qo_dprime" => &mut d.t_qo_dprime,
            "s_1_0" => &mut d.s_1_0,
            "s_1_2" => &mut d.s_1_2,
            other => panic!("{other} is not a MachineData field"),
        };
        *slot = *v;
    }
    d
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
}

fn check_machine<M: MachineModel>(group_name: &str) {
    let g = group(group_name);
    assert_eq!(M::GROUP, group_name);
    let rhs = function(&g, "rhs");
    let outputs = function(&g, "outputs");
    let steady = function(&g, "steady_state");
    assert_eq!(M::STATE_NAMES, components(rhs, "x").as_slice());
    assert_eq!(M::OUTPUT_NAMES, components(outputs, "y").as_slice());
    assert_eq!(M::N_STATES, M::STATE_NAMES.len());
    assert_eq!(M::HAS_FIELD, rhs.inputs.iter().any(|p| p.name == "u"));
    let aux_names = components(steady, "aux");
    let mut sorted = aux_names.clone();
    sorted.sort();
    let mut fields: Vec<String> = STEADY_STATE_FIELDS.iter().map(|s| s.to_string()).collect();
    fields.sort();
    assert_eq!(sorted, fields);
    // Parameters by name: each entry of M::params is the field the IR names.
    let data = distinct_data();
    let p_names = components(rhs, "p");
    let p = M::params(&data);
    for (n, v) in p_names.iter().zip(p.as_ref()) {
        assert_eq!(*v, field_value(&data, n), "{group_name}: parameter {n}");
    }
    for s in M::SOURCE {
        match s {
            Source::State(i) => assert!(i < M::N_STATES),
            Source::Output(i) => assert!(i < M::N_OUTPUTS),
            Source::Data(n) => assert!(p_names.iter().any(|c| c == n)),
            Source::StateAffine(i) => assert!(i < M::N_OUTPUTS),
            Source::Zero => {}
        }
    }
    // The trait methods at the IR check points of rhs equal CasADi's values.
    let has_u = M::HAS_FIELD;
    for c in &rhs.checks {
        let (x_in, net_in, p_in) = if has_u {
            (&c.inputs[0], &c.inputs[2], &c.inputs[3])
        } else {
            (&c.inputs[0], &c.inputs[1], &c.inputs[2])
        };
        let e_f = if has_u { c.inputs[1][0] } else { f64::NAN };
        let d = data_from(&p_names, p_in, data);
        let p = M::params(&d);
        assert_eq!(p.as_ref(), p_in.as_slice());
        let mut x = M::X::zeros();
        x.as_mut().copy_from_slice(x_in);
        let net = [net_in[0], net_in[1]];
        let mut dx = M::X::zeros();
        M::rhs(&x, e_f, &net, &p, &mut dx);
        for (a, b) in dx.as_ref().iter().zip(&c.outputs[0]) {
            assert!(close(*a, *b, 1e-12), "{group_name}::rhs {a} vs CasADi {b}");
        }
    }
    // The steady state is an equilibrium of rhs with P_m = P_e and E_f from aux, and
    // its outputs agree with aux.
    let sp_names = components(steady, "p");
    let x0_names = components(steady, "x0");
    assert_eq!(x0_names, M::STATE_NAMES);
    for (ci, c) in steady.checks.iter().enumerate() {
        let v_t = [c.inputs[0][0], c.inputs[0][1]];
        let i_t = [c.inputs[1][0], c.inputs[1][1]];
        let mut d = data_from(&sp_names, &c.inputs[2], distinct_data());
        let (x0, ss) = M::steady_state(&d, &v_t, &i_t);
        for (a, b) in x0.as_ref().iter().zip(&c.outputs[0]) {
            assert!(
                close(*a, *b, 1e-12),
                "{group_name}::steady_state x0 {a} vs CasADi {b}"
            );
        }
        // A Newton refinement (GENROU, GENSAL) converged; a closed form took none.
        assert!(
            ss.solve.converged,
            "{group_name}: check {ci}: {:?}",
            ss.solve
        );
        let newton = g
            .functions
            .iter()
            .any(|f| f.name == "steady_state_residual");
        if newton {
            assert!(
                ss.solve.residual < dfl_model_api::STEADY_STATE_TOL,
                "{:?}",
                ss.solve
            );
        } else {
            assert_eq!((ss.solve.iterations, ss.solve.residual), (0, 0.0));
        }
        let aux = [
            ss.e_q_prime,
            ss.e_d_prime,
            ss.e_q_source,
            ss.e_d_source,
            ss.e_q,
            ss.e_f,
            ss.i_d,
            ss.i_q,
            ss.v_d,
            ss.v_q,
            ss.p_e,
            ss.q_e,
        ];
        for (k, a) in aux.iter().enumerate() {
            let name = STEADY_STATE_FIELDS[k];
            let b = c.outputs[1][aux_names.iter().position(|n| n == name).unwrap()];
            assert!(
                close(*a, b, 1e-12),
                "{group_name}::steady_state {name} {a} vs CasADi {b}"
            );
        }
        d.p_m = ss.p_e;
        d.e_q_prime = ss.e_q_prime;
        d.omega_0 = 2.0 * std::f64::consts::PI * 50.0;
        d.h = 4.0;
        d.d = 1.0;
        d.t_do_prime = 6.0;
        d.t_qo_prime = 0.5;
        d.t_do_dprime = 0.05;
        d.t_qo_dprime = 0.04;
        let p = M::params(&d);
        let net = [ss.i_d, ss.i_q];
        let mut dx = M::X::zeros();
        M::rhs(&x0, ss.e_f, &net, &p, &mut dx);
        for (k, v) in dx.as_ref().iter().enumerate() {
            assert!(
                v.abs() < 1e-12,
                "{group_name}: check {ci}: d{}/dt = {v:e} at the steady state",
                M::STATE_NAMES[k]
            );
        }
        let mut y = M::Y::zeros();
        M::outputs(&x0, &net, &p, &mut y);
        for (name, want) in [
            ("p_e", ss.p_e),
            ("q_e", ss.q_e),
            ("e_q", ss.e_q),
            ("e_d_source", ss.e_d_source),
        ] {
            if let Some(k) = M::OUTPUT_NAMES.iter().position(|n| *n == name) {
                assert!(
                    close(y.as_ref()[k], want, 1e-12),
                    "{group_name}: {name} {} vs steady {want}",
                    y.as_ref()[k]
                );
            }
        }
    }
}

#[test]
fn machine_descriptors_match_their_kernels() {
    check_machine::<classical::Classical>("classical");
    check_machine::<flux_decay::FluxDecay>("flux_decay");
    check_machine::<two_axis::TwoAxis>("two_axis");
    check_machine::<genrou::Genrou>("genrou");
    check_machine::<gensal::Gensal>("gensal");
}

fn check_law<L: ControlLaw>(group_name: &str) {
    let g = group(group_name);
    assert_eq!(L::GROUP, group_name);
    let f = function(&g, "field_voltage");
    assert_eq!(L::STATE_NAMES, components(f, "x").as_slice());
    assert_eq!(L::MEASUREMENT_NAMES, components(f, "meas").as_slice());
    for m in L::MEASUREMENT_NAMES {
        assert!(MEASUREMENT_FIELDS.contains(m));
        assert!(
            MeasurementSource::of(m).is_some(),
            "{m} has no source in the plant"
        );
    }
    let k_names = components(f, "k");
    let p_names = components(f, "p");
    for c in &f.checks {
        let mut gains = LawGains::default();
        for (n, v) in k_names.iter().zip(&c.inputs[2]) {
            *match n.as_str() {
                "k_delta" => &mut gains.k_delta,
                "k_omega" => &mut gains.k_omega,
                "k_p" => &mut gains.k_p,
                "delta_0" => &mut gains.delta_0,
                other => panic!("{other} is not in {LAW_GAIN_FIELDS:?}"),
            } = *v;
        }
        let mut meas = Measurements::default();
        for (n, v) in components(f, "meas").iter().zip(&c.inputs[1]) {
            *match n.as_str() {
                "i_d" => &mut meas.i_d,
                "i_q" => &mut meas.i_q,
                "j_d" => &mut meas.j_d,
                "j_q" => &mut meas.j_q,
                "p_e" => &mut meas.p_e,
                "q_e" => &mut meas.q_e,
                other => panic!("{other} is not a measurement"),
            } = *v;
        }
        let d = data_from(&p_names, &c.inputs[3], distinct_data());
        let (p, k, m) = (L::params(&d), L::gains(&gains), L::measurements(&meas));
        assert_eq!(p.as_ref(), c.inputs[3].as_slice());
        assert_eq!(k.as_ref(), c.inputs[2].as_slice());
        assert_eq!(m.as_ref(), c.inputs[1].as_slice());
        let mut x = L::X::zeros();
        x.as_mut().copy_from_slice(&c.inputs[0]);
        let mut e_f = [0.0; 2];
        L::field_voltage(&x, &m, &k, &p, &mut e_f);
        for (a, b) in e_f.iter().zip(&c.outputs[0]) {
            assert!(close(*a, *b, 1e-12), "{group_name}: {a} vs CasADi {b}");
        }
        // measures_rates: E_f moves with j_d, j_q exactly when the law says it does.
        let mut bumped = meas;
        bumped.j_d += 0.5;
        bumped.j_q -= 0.25;
        let mut e_f2 = [0.0; 2];
        L::field_voltage(&x, &L::measurements(&bumped), &k, &p, &mut e_f2);
        assert_eq!(
            e_f2 != e_f,
            L::MEASURES_RATES,
            "{group_name}: MEASURES_RATES"
        );
    }
}

#[test]
fn law_descriptors_match_their_kernels() {
    check_law::<law_existing::Existing>("law_existing");
    check_law::<law_alternative::Alternative>("law_alternative");
    check_law::<law_proposed::Proposed>("law_proposed");
}

/// The generated GENROU and GENSAL steady states with saturation active (S(1.0) = 0.1,
/// S(1.2) = 0.4, |psi''| and E'_q above the saturation threshold A) make every state
/// derivative zero to 1e-10 at a load-flow point, with E_f = X_ad I_fd; and the same
/// from a perturbed start would not (the residual is not trivially zero).
#[test]
fn subtransient_steady_states_with_saturation_are_equilibria() {
    fn check<M: MachineModel>(name: &str) {
        let d = MachineData {
            omega_0: 2.0 * std::f64::consts::PI * 60.0,
            h: 4.0,
            d: 0.0,
            x_d: 1.8,
            x_q: 1.75,
            x_d_prime: 0.6,
            x_q_prime: 0.8,
            x_d_dprime: 0.23,
            x_l: 0.15,
            r_a: 0.005,
            t_do_prime: 6.5,
            t_qo_prime: 0.2,
            t_do_dprime: 0.06,
            t_qo_dprime: 0.05,
            s_1_0: 0.1,
            s_1_2: 0.4,
            k_e: 1.0,
            ..MachineData::default()
        };
        // V_t = 1.03 at 12 degrees delivering P = 0.9, Q = 0.35 (over-excited).
        let v = (1.03_f64, 12f64.to_radians());
        let v_t = [v.0 * v.1.cos(), v.0 * v.1.sin()];
        let (p, q) = (0.9, 0.35);
        // I = conj(S / V).
        let vv = v_t[0] * v_t[0] + v_t[1] * v_t[1];
        let i_t = [
            (p * v_t[0] + q * v_t[1]) / vv,
            (p * v_t[1] - q * v_t[0]) / vv,
        ];
        let (x0, ss) = M::steady_state(&d, &v_t, &i_t);
        assert!(ss.solve.converged, "{name}: {:?}", ss.solve);
        let mut dm = d;
        dm.p_m = ss.p_e;
        let pp = M::params(&dm);
        let net = [ss.i_d, ss.i_q];
        let mut dx = M::X::zeros();
        M::rhs(&x0, ss.e_f, &net, &pp, &mut dx);
        let worst = dx.as_ref().iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(worst < 1e-10, "{name}: largest state derivative {worst:e}");
        let mut y = M::Y::zeros();
        M::outputs(&x0, &net, &pp, &mut y);
        let out = |n: &str| y.as_ref()[M::OUTPUT_NAMES.iter().position(|o| *o == n).unwrap()];
        assert!(
            out("s_e") > 0.01,
            "{name}: saturation inactive ({})",
            out("s_e")
        );
        assert!((out("xad_ifd") - ss.e_f).abs() < 1e-12);
        assert!(
            (out("v_t") - v.0).abs() < 1e-12,
            "{name}: V_t {}",
            out("v_t")
        );
        // Terminal power: P = V_d I_d + V_q I_q.
        let p_t = out("v_d") * ss.i_d + out("v_q") * ss.i_q;
        assert!((p_t - p).abs() < 1e-12, "{name}: P_t {p_t}");
        // The residual is not trivially zero: a perturbed E'_q breaks it.
        let mut xb = x0;
        xb.as_mut()[2] += 1e-3;
        M::rhs(&xb, ss.e_f, &net, &pp, &mut dx);
        assert!(dx.as_ref().iter().any(|v| v.abs() > 1e-5), "{name}");
    }
    check::<genrou::Genrou>("genrou");
    check::<gensal::Gensal>("gensal");
}

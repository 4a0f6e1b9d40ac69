//! A PSS/E two-winding transformer in kV windings (CW = 2), impedance on its winding base
//! (CZ = 2), off-nominal taps on both windings, a phase shift and magnetizing admittance:
//! the converted branch, by hand.

const RAW: &str = "\
0, 100.0, 33, 0, 1, 50.0 / test case
two buses
one transformer
1,'A', 230.0, 3, 1, 1, 1, 1.0, 0.0
2,'B', 115.0, 1, 1, 1, 1, 1.0, 0.0
0 / END OF BUS DATA
0 / END OF LOAD DATA
0 / END OF FIXED SHUNT DATA
1,'1', 50, 0, 99, -99, 1.0, 0, 200, 0, 0.3
0 / END OF GENERATOR DATA
0 / END OF BRANCH DATA
1, 2, 0, '7', 2, 2, 1, 0.001, -0.02, 2, 'T', 1
0.002, 0.1, 50.0
253.0, 0, 5.0
120.75, 0
0 / END OF TRANSFORMER DATA
Q
";

#[test]
fn two_winding_transformer_in_kv_on_its_winding_base() {
    let net = dfl_import::parse_raw(RAW, "t.raw").unwrap();
    assert_eq!(net.base_frequency_hz, Some(50.0));
    let t = &net.branches[0];
    assert!(t.transformer);
    assert_eq!((t.from, t.to, t.circuit.as_str()), (1, 2, "7"));
    // t1 = 253/230 = 1.1, t2 = 120.75/115 = 1.05; z = (0.002 + j0.1) 100/50 on the
    // system base, referred through t2: z t2^2; ratio t1/t2.
    let t2 = 1.05f64;
    assert!((t.ratio - 1.1 / t2).abs() < 1e-12, "{}", t.ratio);
    assert!((t.r - 0.004 * t2 * t2).abs() < 1e-12, "{}", t.r);
    assert!((t.x - 0.2 * t2 * t2).abs() < 1e-12, "{}", t.x);
    assert_eq!(t.angle_deg, 5.0);
    // Magnetizing admittance (CM = 1, system base) at bus I, as MW / Mvar at 1 p.u.
    let a = net.bus(1).unwrap();
    assert!((a.gs_mw - 0.1).abs() < 1e-12 && (a.bs_mvar + 2.0).abs() < 1e-12);
    assert_eq!(net.generators[0].zsource, Some((0.0, 0.3)));
    assert_eq!(net.generators[0].mbase_mva, 200.0);
}

#[test]
fn three_winding_transformers_are_refused_by_name() {
    let raw = RAW.replace("1, 2, 0, '7'", "1, 2, 3, '7'");
    let e = dfl_import::parse_raw(&raw, "t.raw")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("t.raw:12: transformer record, field K: three-winding transformer 1-2-3"),
        "{e}"
    );
}

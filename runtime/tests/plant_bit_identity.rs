//! A plant without control components is bit-identical to the plant before components
//! existed: fingerprints (FNV-1a over the bits of every value) of the default study's
//! runs and of the assembled residual and Jacobian away from equilibrium, recorded from
//! the plant before the components were added. A change of any bit of any output changes
//! the fingerprint. The controlled runs' fingerprints also pin the scenario loop's
//! limiter restarts (their first step, `scenario::limiter_restart`), so a change there
//! records them anew; the residual and Jacobian fingerprints pin the plant alone.

use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::plant::Law;
use dfl_runtime::scenario::{SimSpec, build_plant, initial_vector, prepare, simulate_prepared};
use nalgebra::DMatrix;

/// FNV-1a over the bits of `values`.
fn fingerprint<'a>(values: impl IntoIterator<Item = &'a f64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Fingerprints of the run and of `F`, `dF/dy` at a perturbed point, for the default
/// study on `plant` under `law`.
fn fingerprints(plant_kind: ModelKind, law: Law) -> [u64; 2] {
    let case = Case::default_study();
    let fault = case.fault("near-h1-0.66").unwrap().clone();
    let mut sp = SimSpec::new(&case, "II", fault, law, plant_kind);
    sp.t_end = 3.0;
    let prep = prepare(&case, &sp).unwrap();
    let r = simulate_prepared(&prep, &sp).unwrap();
    // The columns the plant wrote before components (the mechanical power columns
    // `p_m_<k>` came with the governors).
    let keep: Vec<bool> = r.header.iter().map(|h| !h.starts_with("p_m_")).collect();
    assert!(keep.iter().any(|k| !k), "the run writes p_m columns");
    let run = fingerprint(
        r.rows
            .iter()
            .flat_map(|row| row.iter().zip(&keep).filter(|(_, k)| **k).map(|(v, _)| v)),
    );
    let mut plant = build_plant(&prep, &sp).unwrap();
    let mut y = initial_vector(&prep, &plant);
    for (k, v) in y.iter_mut().enumerate() {
        *v += 0.05 * ((k as f64 * 1.7).sin() + 0.3);
    }
    let n = plant.n();
    let mut f = vec![0.0; n];
    let mut jac = DMatrix::zeros(n, n);
    plant.eval(&y, &mut f, Some(&mut jac));
    let eval = fingerprint(f.iter().chain(jac.iter()));
    [run, eval]
}

#[test]
fn plant_without_components_is_bit_identical() {
    let got = [
        fingerprints(ModelKind::TwoAxis, Law::None),
        fingerprints(ModelKind::TwoAxis, Law::Proposed),
        fingerprints(ModelKind::OneAxis, Law::Existing),
    ];
    let want: [[u64; 2]; 3] = [
        [12130933021862757016, 17221153983833945056],
        [18232110316101636922, 11590195416497263260],
        [15196298401069927208, 11132736311333049250],
    ];
    assert_eq!(got, want);
}

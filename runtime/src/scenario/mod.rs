//! One fault study, by stage: the spec and the result ([`spec`]), the case prepared for
//! it ([`prepare`]: load flow, equilibria, stage networks, the plant), the stage loop
//! ([`stage_loop`]: implicit integration from consistent restarts), the restarts
//! ([`restart`], [`limiter_restart`]), the output table ([`record`]) and a failed run in
//! words ([`failure`]).

mod failure;
pub mod limiter_restart;
mod prepare;
mod record;
mod restart;
mod spec;
mod stage_loop;

pub use prepare::{
    LawAngleReference, PreFault, PreFaultKey, Prepared, build_plant, build_plant_with_components,
    build_unreduced_plant, coi_weights, initial_unreduced_vector, initial_vector,
    law_angle_reference, prepare, prepare_on, prepare_pre_fault,
};
pub use record::header;
pub use restart::{
    RESTART_HISTORY_STEPS, RESTART_LOOSE_RESIDUAL, RESTART_STEP_FRACTION, RESTART_TRANSIT_FACTOR,
};
pub use spec::{
    DEFAULT_ATOL, DEFAULT_RTOL, LawHold, SimResult, SimSpec, field_drives, law_machines,
    mechanical_drives, network_form, overridden_models, plant_name, run_controls, schedule,
    with_plant,
};
pub use stage_loop::{
    EVENT_SUBSTEPS, H_MAX, JACOBIAN_REUSE_THETA, MAX_LIMITER_SWITCHES, simulate, simulate_plant,
    simulate_prepared,
};

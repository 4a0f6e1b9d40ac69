//! Model descriptors: `impl MachineModel` / `impl ControlLaw` (crate `dfl-model-api`) for
//! the IR groups that carry a `"descriptor"` (docs/ir.md). Every kernel parameter is taken
//! from the runtime's data structs by name; a name that is not a field of them fails
//! generation here, naming the group, kernel, port and component.

use anyhow::{Context, Result, bail, ensure};
use dfl_model_api::{
    LAW_GAIN_FIELDS, MACHINE_DATA_FIELDS, MEASUREMENT_FIELDS, STEADY_STATE_FIELDS,
};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use crate::ir::{Descriptor, Function, Group, Port};

fn lit(n: usize) -> Literal {
    Literal::usize_unsuffixed(n)
}

fn const_ident(name: &str) -> Ident {
    Ident::new(&name.to_ascii_uppercase(), Span::call_site())
}

fn function<'a>(g: &'a Group, name: &str) -> Result<&'a Function> {
    g.functions
        .iter()
        .find(|f| f.name == name)
        .with_context(|| {
            format!(
                "descriptor of group `{}` needs a function `{name}`",
                g.group
            )
        })
}

fn port<'a>(f: &'a Function, name: &str, input: bool) -> Result<&'a Port> {
    let ports = if input { &f.inputs } else { &f.outputs };
    ports.iter().find(|p| p.name == name).with_context(|| {
        format!(
            "function `{}` has no {} `{name}`",
            f.name,
            if input { "input" } else { "output" }
        )
    })
}

fn components<'a>(f: &Function, p: &'a Port) -> Result<&'a [String]> {
    p.components
        .as_deref()
        .with_context(|| format!("`{}` of `{}` needs components", p.name, f.name))
}

/// Components of `p` checked against the field list `fields` of `what`.
fn named<'a>(
    g: &Group,
    f: &Function,
    p: &'a Port,
    fields: &[&str],
    what: &str,
) -> Result<&'a [String]> {
    let comps = components(f, p)?;
    for c in comps {
        ensure!(
            fields.contains(&c.as_str()),
            "{}::{}: `{}` component `{c}` is not a field of {what} (fields: {}); \
             rename it in modelgen or add the field to dfl-model-api",
            g.group,
            f.name,
            p.name,
            fields.join(", ")
        );
    }
    Ok(comps)
}

/// `[data.a, data.b, ...]` for components `comps` of a struct `var`.
fn by_name(var: &Ident, comps: &[String]) -> TokenStream {
    let fields = comps.iter().map(|c| format_ident!("{}", c));
    quote! { [#(#var.#fields),*] }
}

fn str_list(items: &[String]) -> TokenStream {
    quote! { &[#(#items),*] }
}

fn arr(n: usize) -> TokenStream {
    let n = lit(n);
    quote! { [f64; #n] }
}

fn len_of(f: &Function, name: &str, input: bool) -> Result<usize> {
    Ok(port(f, name, input)?.len())
}

/// The items of a descriptor group (appended to its module).
pub fn emit(g: &Group) -> Result<Option<TokenStream>> {
    let Some(d) = &g.descriptor else {
        return Ok(None);
    };
    let ts = match d {
        Descriptor::MachineModel {
            type_name,
            source,
            source_reactance,
        } => machine(g, type_name, source, source_reactance),
        Descriptor::ControlLaw {
            type_name,
            measures_rates,
        } => law(g, type_name, *measures_rates),
        Descriptor::Component {
            type_name,
            role,
            records,
            output,
            setpoint,
            params,
            limiters,
            notes,
        } => check_type_name(type_name).and_then(|_| {
            crate::emit_component::emit(
                g,
                role,
                records,
                output,
                setpoint.as_deref(),
                params,
                limiters,
                notes,
            )
        }),
    }
    .with_context(|| format!("descriptor of group `{}`", g.group))?;
    Ok(Some(ts))
}

fn check_type_name(t: &str) -> Result<Ident> {
    ensure!(
        t.chars().next().is_some_and(|c| c.is_ascii_uppercase())
            && t.chars().all(|c| c.is_ascii_alphanumeric()),
        "type name `{t}` is not UpperCamelCase"
    );
    Ok(format_ident!("{}", t))
}

fn machine(
    g: &Group,
    type_name: &str,
    source: &[String; 2],
    source_reactance: &str,
) -> Result<TokenStream> {
    ensure!(
        MACHINE_DATA_FIELDS.contains(&source_reactance),
        "source_reactance `{source_reactance}` is not a field of MachineData (fields: {})",
        MACHINE_DATA_FIELDS.join(", ")
    );
    let ty = check_type_name(type_name)?;
    let rhs = function(g, "rhs")?;
    let rhs_j = function(g, "rhs_jacobian")?;
    let outs = function(g, "outputs")?;
    let outs_j = function(g, "outputs_jacobian")?;
    let steady = function(g, "steady_state")?;
    let states = components(rhs, port(rhs, "x", true)?)?;
    let nx = states.len();
    for s in ["delta", "omega_dev"] {
        ensure!(
            states.iter().any(|c| c == s),
            "`rhs` state `x` must have a component `{s}` (the network and the rates need it)"
        );
    }
    ensure!(
        len_of(rhs, "net", true)? == 2,
        "`rhs` input `net` must have 2 entries"
    );
    let has_field = match rhs.inputs.iter().find(|p| p.name == "u") {
        Some(u) => {
            ensure!(u.len() == 1, "`rhs` input `u` must have 1 entry (e_f)");
            true
        }
        None => false,
    };
    let p_names = named(
        g,
        rhs,
        port(rhs, "p", true)?,
        MACHINE_DATA_FIELDS,
        "MachineData",
    )?;
    let po = port(outs, "p", true)?;
    ensure!(
        components(outs, po)? == p_names,
        "`outputs` and `rhs` must take the same parameters `p`"
    );
    let y_names = components(outs, port(outs, "y", false)?)?;
    let ny = y_names.len();
    for s in ["p_e", "q_e"] {
        ensure!(
            y_names.iter().any(|c| c == s),
            "`outputs` must have a component `{s}` (the laws measure it)"
        );
    }
    ensure!(
        len_of(rhs, "x", true)? == nx && len_of(rhs, "dx", false)? == nx,
        "state sizes"
    );
    // Steady state.
    let sp = port(steady, "p", true)?;
    let sp_names = named(g, steady, sp, MACHINE_DATA_FIELDS, "MachineData")?;
    ensure!(
        len_of(steady, "v_t", true)? == 2 && len_of(steady, "i_t", true)? == 2,
        "`steady_state` takes v_t[2], i_t[2]"
    );
    ensure!(
        components(steady, port(steady, "x0", false)?)? == states,
        "`steady_state` output `x0` must name the states of `rhs` in order"
    );
    let aux = components(steady, port(steady, "aux", false)?)?;
    // By name, in any order: each field of SteadyState exactly once.
    let mut sorted: Vec<&str> = aux.iter().map(String::as_str).collect();
    sorted.sort_unstable();
    let mut want: Vec<&str> = STEADY_STATE_FIELDS.to_vec();
    want.sort_unstable();
    ensure!(
        sorted == want,
        "`steady_state` output `aux` has components {aux:?}; it must name each field of \
         dfl-model-api SteadyState once: {STEADY_STATE_FIELDS:?}"
    );
    let src = source
        .iter()
        .map(|s| -> Result<TokenStream> {
            if s == "0" {
                return Ok(quote! { dfl_model_api::Source::Zero });
            }
            let Some((kind, name)) = s.split_once('.') else {
                bail!("source `{s}` is not `x.<state>`, `p.<param>`, `y.<output>` or `0`");
            };
            Ok(match kind {
                "x" => {
                    ensure!(
                        states.iter().any(|c| c == name),
                        "source `{s}`: no state `{name}`"
                    );
                    let c = const_ident(name);
                    quote! { dfl_model_api::Source::State(rhs_x::#c) }
                }
                "p" => {
                    ensure!(
                        p_names.iter().any(|c| c == name),
                        "source `{s}`: no parameter `{name}`"
                    );
                    quote! { dfl_model_api::Source::Data(#name) }
                }
                "y" => {
                    ensure!(
                        y_names.iter().any(|c| c == name),
                        "source `{s}`: no output `{name}`"
                    );
                    let c = const_ident(name);
                    quote! { dfl_model_api::Source::Output(outputs_y::#c) }
                }
                "s" => {
                    ensure!(
                        y_names.iter().any(|c| c == name),
                        "source `{s}`: no output `{name}`"
                    );
                    let c = const_ident(name);
                    quote! { dfl_model_api::Source::StateAffine(outputs_y::#c) }
                }
                _ => bail!("source `{s}`: kind `{kind}` is not x, p, y or s"),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let (tx, tp, ty_out) = (arr(nx), arr(p_names.len()), arr(ny));
    let (t_dxdx, t_dxdn) = (
        arr(len_of(rhs_j, "d_dx_d_x", false)?),
        arr(len_of(rhs_j, "d_dx_d_net", false)?),
    );
    let (t_dydx, t_dydn) = (
        arr(len_of(outs_j, "d_y_d_x", false)?),
        arr(len_of(outs_j, "d_y_d_net", false)?),
    );
    let data = format_ident!("data");
    let params = by_name(&data, p_names);
    let steady_params = by_name(&data, sp_names);
    let (state_list, out_list) = (str_list(states), str_list(y_names));
    let group = &g.group;
    let (call_rhs, call_rhs_j) = if has_field {
        (
            quote! { self::rhs(x, &[e_f], net, p, dx) },
            quote! { self::rhs_jacobian(x, &[e_f], net, p, d_dx_d_x, d_dx_d_u, d_dx_d_net) },
        )
    } else {
        (
            quote! { let _ = e_f; self::rhs(x, net, p, dx) },
            quote! {
                let _ = e_f;
                *d_dx_d_u = [0.0; #nx];
                self::rhs_jacobian(x, net, p, d_dx_d_x, d_dx_d_net)
            },
        )
    };
    let n_aux = lit(STEADY_STATE_FIELDS.len());

    let doc = format!(
        " The `{group}` machine model as a [`dfl_model_api::MachineModel`]: states {}.",
        states
            .iter()
            .map(|s| format!("`{s}`"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let nx_l = lit(nx);
    let steady_body = steady_body(g, states, &aux_fields_ts(), &steady_params, &nx_l, &n_aux)?;
    Ok(quote! {
        #[doc = #doc]
        #[derive(Debug, Clone, Copy, Default)]
        pub struct #ty;

        impl dfl_model_api::MachineModel for #ty {
            const GROUP: &'static str = #group;
            const STATE_NAMES: &'static [&'static str] = #state_list;
            const OUTPUT_NAMES: &'static [&'static str] = #out_list;
            const HAS_FIELD: bool = #has_field;
            const SOURCE: [dfl_model_api::Source; 2] = [#(#src),*];
            const SOURCE_REACTANCE: &'static str = #source_reactance;
            const DELTA: usize = rhs_x::DELTA;
            const OMEGA_DEV: usize = rhs_x::OMEGA_DEV;
            const P_E: usize = outputs_y::P_E;
            const Q_E: usize = outputs_y::Q_E;
            type X = #tx;
            type P = #tp;
            type Y = #ty_out;
            type DxDx = #t_dxdx;
            type DxDnet = #t_dxdn;
            type DyDx = #t_dydx;
            type DyDnet = #t_dydn;

            #[inline]
            fn params(data: &dfl_model_api::MachineData) -> #tp {
                #params
            }

            #[inline]
            fn rhs(x: &#tx, e_f: f64, net: &[f64; 2], p: &#tp, dx: &mut #tx) {
                #call_rhs
            }

            #[inline]
            fn rhs_jacobian(
                x: &#tx,
                e_f: f64,
                net: &[f64; 2],
                p: &#tp,
                d_dx_d_x: &mut #t_dxdx,
                d_dx_d_u: &mut #tx,
                d_dx_d_net: &mut #t_dxdn,
            ) {
                #call_rhs_j
            }

            #[inline]
            fn outputs(x: &#tx, net: &[f64; 2], p: &#tp, y: &mut #ty_out) {
                self::outputs(x, net, p, y)
            }

            #[inline]
            fn outputs_jacobian(
                x: &#tx,
                net: &[f64; 2],
                p: &#tp,
                d_y_d_x: &mut #t_dydx,
                d_y_d_net: &mut #t_dydn,
            ) {
                self::outputs_jacobian(x, net, p, d_y_d_x, d_y_d_net)
            }

            fn steady_state(
                data: &dfl_model_api::MachineData,
                v_t: &[f64; 2],
                i_t: &[f64; 2],
            ) -> (#tx, dfl_model_api::SteadyState) {
                #steady_body
            }
        }
    })
}

fn aux_fields_ts() -> Vec<TokenStream> {
    STEADY_STATE_FIELDS
        .iter()
        .map(|f| {
            let id = format_ident!("{}", f);
            let c = const_ident(f);
            quote! { #id: aux[steady_state_aux::#c] }
        })
        .collect()
}

/// The body of `MachineModel::steady_state`: the closed form `steady_state`, refined by
/// Newton's method on `steady_state_residual` in z = (states, e_f) when the group has
/// that kernel (with its Jacobian and `steady_state_quantities`).
fn steady_body(
    g: &Group,
    states: &[String],
    aux_fields: &[TokenStream],
    steady_params: &TokenStream,
    nx_l: &Literal,
    n_aux: &Literal,
) -> Result<TokenStream> {
    let closed = quote! {
        let p = #steady_params;
        let mut x0 = [0.0; #nx_l];
        let mut aux = [0.0; #n_aux];
        self::steady_state(v_t, i_t, &p, &mut x0, &mut aux);
    };
    let Some(res) = g
        .functions
        .iter()
        .find(|f| f.name == "steady_state_residual")
    else {
        return Ok(quote! {
            #closed
            let solve = dfl_model_api::SteadySolve { iterations: 0, residual: 0.0, converged: true };
            (x0, dfl_model_api::SteadyState { #(#aux_fields,)* solve })
        });
    };
    let res_j = function(g, "steady_state_residual_jacobian")?;
    let aux_k = function(g, "steady_state_quantities")?;
    let z = components(res, port(res, "z", true)?)?;
    let nx = states.len();
    ensure!(
        z.len() == nx + 1 && z[..nx] == *states && z[nx] == "e_f",
        "`steady_state_residual` input `z` must be the states of `rhs` then `e_f`"
    );
    ensure!(
        len_of(res, "r", false)? == nx + 1,
        "`steady_state_residual` output `r` must have {} entries",
        nx + 1
    );
    ensure!(
        len_of(res_j, "d_r_d_z", false)? == (nx + 1) * (nx + 1),
        "`steady_state_residual_jacobian` output `d_r_d_z` must be square"
    );
    let rp = named(
        g,
        res,
        port(res, "p", true)?,
        MACHINE_DATA_FIELDS,
        "MachineData",
    )?;
    ensure!(
        components(aux_k, port(aux_k, "p", true)?)? == rp,
        "`steady_state_quantities` and `steady_state_residual` must take the same parameters `p`"
    );
    let aux_names = components(aux_k, port(aux_k, "aux", false)?)?;
    let closed_aux = components(
        function(g, "steady_state")?,
        port(function(g, "steady_state")?, "aux", false)?,
    )?;
    ensure!(
        aux_names == closed_aux,
        "`steady_state_quantities` must name the aux of `steady_state` in the same order"
    );
    let data = format_ident!("data");
    let res_params = by_name(&data, rp);
    let nz = lit(nx + 1);
    let nzz = lit((nx + 1) * (nx + 1));
    let ef = lit(nx);
    Ok(quote! {
        #closed
        // Newton refinement of the closed form in z = (states, e_f).
        let pr = #res_params;
        let mut z = [0.0; #nz];
        z[..#nx_l].copy_from_slice(&x0);
        z[#ef] = aux[steady_state_aux::E_F];
        let (mut r, mut jac, mut step, mut best) = ([0.0; #nz], [0.0; #nzz], [0.0; #nz], [0.0; #nz]);
        let solve = dfl_model_api::newton(
            &mut z,
            &mut r,
            &mut jac,
            &mut step,
            &mut best,
            dfl_model_api::STEADY_STATE_TOL,
            dfl_model_api::STEADY_STATE_MAX_ITER,
            |z, r, jac| {
                let zz: &[f64; #nz] = z.try_into().unwrap_or(&[f64::NAN; #nz]);
                let mut rr = [0.0; #nz];
                let mut jj = [0.0; #nzz];
                self::steady_state_residual(zz, v_t, i_t, &pr, &mut rr);
                self::steady_state_residual_jacobian(zz, v_t, i_t, &pr, &mut jj);
                r.copy_from_slice(&rr);
                jac.copy_from_slice(&jj);
            },
        );
        x0.copy_from_slice(&z[..#nx_l]);
        self::steady_state_quantities(&z, v_t, i_t, &pr, &mut aux);
        (x0, dfl_model_api::SteadyState { #(#aux_fields,)* solve })
    })
}

fn law(g: &Group, type_name: &str, measures_rates: bool) -> Result<TokenStream> {
    let ty = check_type_name(type_name)?;
    let f = function(g, "field_voltage")?;
    let fj = function(g, "field_voltage_jacobian")?;
    let states = components(f, port(f, "x", true)?)?;
    let meas = named(
        g,
        f,
        port(f, "meas", true)?,
        MEASUREMENT_FIELDS,
        "Measurements",
    )?;
    let k = named(g, f, port(f, "k", true)?, LAW_GAIN_FIELDS, "LawGains")?;
    let p = named(
        g,
        f,
        port(f, "p", true)?,
        MACHINE_DATA_FIELDS,
        "MachineData",
    )?;
    ensure!(
        len_of(f, "e_f", false)? == 2,
        "`field_voltage` output `e_f` is [num, den]"
    );
    let rates_named = meas.iter().any(|m| m == "j_d" || m == "j_q");
    ensure!(
        !measures_rates || rates_named,
        "measures_rates is true but `meas` has no j_d, j_q"
    );
    let (tx, tm, tk, tp) = (
        arr(states.len()),
        arr(meas.len()),
        arr(k.len()),
        arr(p.len()),
    );
    let (t_dx, t_dm) = (
        arr(len_of(fj, "d_e_f_d_x", false)?),
        arr(len_of(fj, "d_e_f_d_meas", false)?),
    );
    let (data, gains, m) = (
        format_ident!("data"),
        format_ident!("g"),
        format_ident!("m"),
    );
    let (p_of, k_of, m_of) = (by_name(&data, p), by_name(&gains, k), by_name(&m, meas));
    let (state_list, meas_list) = (str_list(states), str_list(meas));
    let group = &g.group;
    let doc = format!(" The `{group}` law as a [`dfl_model_api::ControlLaw`].");
    Ok(quote! {
        #[doc = #doc]
        #[derive(Debug, Clone, Copy, Default)]
        pub struct #ty;

        impl dfl_model_api::ControlLaw for #ty {
            const GROUP: &'static str = #group;
            const STATE_NAMES: &'static [&'static str] = #state_list;
            const MEASUREMENT_NAMES: &'static [&'static str] = #meas_list;
            const MEASURES_RATES: bool = #measures_rates;
            type X = #tx;
            type M = #tm;
            type P = #tp;
            type K = #tk;
            type DfDx = #t_dx;
            type DfDm = #t_dm;

            #[inline]
            fn params(data: &dfl_model_api::MachineData) -> #tp {
                #p_of
            }

            #[inline]
            fn gains(g: &dfl_model_api::LawGains) -> #tk {
                #k_of
            }

            #[inline]
            fn measurements(m: &dfl_model_api::Measurements) -> #tm {
                #m_of
            }

            #[inline]
            fn field_voltage(x: &#tx, meas: &#tm, k: &#tk, p: &#tp, e_f: &mut [f64; 2]) {
                self::field_voltage(x, meas, k, p, e_f)
            }

            #[inline]
            fn field_voltage_jacobian(
                x: &#tx,
                meas: &#tm,
                k: &#tk,
                p: &#tp,
                d_e_f_d_x: &mut #t_dx,
                d_e_f_d_meas: &mut #t_dm,
            ) {
                self::field_voltage_jacobian(x, meas, k, p, d_e_f_d_x, d_e_f_d_meas)
            }
        }
    })
}

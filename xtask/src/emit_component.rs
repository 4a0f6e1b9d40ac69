//! Component descriptors (`"trait": "component"`, docs/ir.md "Components"): a
//! `pub static MODEL: dfl_model_api::ComponentModel` per exciter, governor or stabilizer
//! group, with slice wrappers around its generated kernels. The wrappers map the
//! descriptor's fixed argument lists onto the kernels' ports by name (a component
//! without algebraic variables has no `z` port and no `g` output, one without limits
//! no `limits` kernel); a slice shorter than its port leaves the outputs untouched.

use anyhow::{Context, Result, bail, ensure};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::ir::{ComponentLimiter, ComponentParam, Function, Group};

fn lit(n: usize) -> Literal {
    Literal::usize_unsuffixed(n)
}

fn function<'a>(g: &'a Group, name: &str) -> Option<&'a Function> {
    g.functions.iter().find(|f| f.name == name)
}

fn need<'a>(g: &'a Group, name: &str) -> Result<&'a Function> {
    function(g, name).with_context(|| format!("component `{}` needs a function `{name}`", g.group))
}

fn names_of(f: &Function, port: &str, input: bool) -> Result<Vec<String>> {
    let ports = if input { &f.inputs } else { &f.outputs };
    Ok(ports
        .iter()
        .find(|p| p.name == port)
        .map(|p| p.components.clone().unwrap_or_default())
        .unwrap_or_default())
}

/// A wrapper `fn #wrapper(<slice args>)` calling kernel `f`; `args` maps each wrapper
/// argument name to its Rust expression (a slice) and whether it is an output.
fn wrapper(
    f: &Function,
    wrapper: &str,
    sig: TokenStream,
    prelude: TokenStream,
    args: &[(&str, TokenStream, bool)],
) -> Result<TokenStream> {
    let kernel = format_ident!("{}", f.name);
    let mut binds = Vec::new();
    let mut call = Vec::new();
    for (i, p) in f.inputs.iter().chain(&f.outputs).enumerate() {
        let is_out = i >= f.inputs.len();
        let Some((_, expr, out)) = args.iter().find(|(n, _, _)| *n == p.name) else {
            bail!(
                "kernel `{}` port `{}` has no wrapper argument",
                f.name,
                p.name
            );
        };
        ensure!(
            *out == is_out,
            "kernel `{}` port `{}`: direction",
            f.name,
            p.name
        );
        let v = format_ident!("a_{}", p.name);
        let n = lit(p.len());
        if is_out {
            binds.push(quote! { let Some(#v) = #expr.first_chunk_mut::<#n>() else { return; }; });
        } else {
            binds.push(quote! { let Some(#v) = #expr.first_chunk::<#n>() else { return; }; });
        }
        call.push(quote! { #v });
    }
    let w = format_ident!("{}", wrapper);
    Ok(quote! {
        #[allow(clippy::too_many_arguments)]
        fn #w #sig {
            #prelude
            #(#binds)*
            #kernel(#(#call),*);
        }
    })
}

fn check_lit(p: &ComponentParam) -> Result<TokenStream> {
    let c = p.check.as_str();
    ensure!(
        (c == "one_of") == p.allowed.is_some() && p.allowed.is_some() == p.reason.is_some(),
        "parameter `{}`: `allowed` and `reason` go with check one_of",
        p.name
    );
    Ok(match c {
        "any" => quote! { dfl_model_api::ParamCheck::Any },
        "positive" => quote! { dfl_model_api::ParamCheck::Positive },
        "nonneg" => quote! { dfl_model_api::ParamCheck::Nonneg },
        "nonzero" => quote! { dfl_model_api::ParamCheck::Nonzero },
        "remote_bus" => quote! { dfl_model_api::ParamCheck::RemoteBus },
        "one_of" => {
            let allowed = p.allowed.as_deref().unwrap_or_default();
            ensure!(
                !allowed.is_empty() && allowed.iter().all(|a| a.is_finite()),
                "parameter `{}`: one_of needs finite allowed values",
                p.name
            );
            let vals = allowed.iter().map(|a| Literal::f64_unsuffixed(*a));
            let reason = p.reason.as_deref().unwrap_or_default();
            quote! { dfl_model_api::ParamCheck::OneOf(&[#(#vals),*], #reason) }
        }
        _ => bail!(
            "parameter check `{c}` is not any, positive, nonneg, nonzero, one_of or remote_bus"
        ),
    })
}

fn var_ref(v: &str, states: &[String], algs: &[String]) -> Result<TokenStream> {
    if let Some(i) = states.iter().position(|s| s == v) {
        let i = lit(i);
        return Ok(quote! { dfl_model_api::VarRef::State(#i) });
    }
    if let Some(j) = algs.iter().position(|s| s == v) {
        let j = lit(j);
        return Ok(quote! { dfl_model_api::VarRef::Alg(#j) });
    }
    bail!("`{v}` is not a state or algebraic variable")
}

/// The items of a component group.
#[allow(clippy::too_many_arguments)]
pub fn emit(
    g: &Group,
    role: &str,
    records: &[String],
    output: &str,
    setpoint: Option<&str>,
    params: &[ComponentParam],
    limiters: &[ComponentLimiter],
    notes: &[String],
) -> Result<TokenStream> {
    let eqs = need(g, "equations")?;
    let eqs_j = need(g, "equations_jacobian")?;
    let tc = need(g, "time_constants")?;
    let guess = need(g, "init_guess")?;
    let states = names_of(eqs, "x", true)?;
    ensure!(!states.is_empty(), "a component needs a state");
    let algs = names_of(eqs, "z", true)?;
    let signals = names_of(eqs, "s", true)?;
    let p_names = names_of(eqs, "p", true)?;
    let want: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
    ensure!(
        p_names == want,
        "descriptor parameters {want:?} differ from kernel `p` {p_names:?}"
    );
    ensure!(
        names_of(eqs, "f", false)? == states,
        "`f` must name the states"
    );
    ensure!(
        names_of(eqs, "g", false)? == algs,
        "`g` must name the algebraic variables"
    );
    ensure!(
        names_of(tc, "t", false)? == states,
        "`time_constants` must name the states"
    );
    let mut v0 = states.clone();
    v0.extend(algs.iter().cloned());
    let role_t = match role {
        "exciter" => quote! { dfl_model_api::Role::Exciter },
        "governor" => quote! { dfl_model_api::Role::Governor },
        "stabilizer" => quote! { dfl_model_api::Role::Stabilizer },
        _ => bail!("role `{role}` is not exciter, governor or stabilizer"),
    };
    let setpoint_t = match setpoint {
        None => quote! { None },
        Some(sp) => {
            let i = signals
                .iter()
                .position(|s| s == sp)
                .with_context(|| format!("setpoint `{sp}` is not a signal of the model"))?;
            v0.push(sp.to_string());
            let i = lit(i);
            quote! { Some(#i) }
        }
    };
    let guess_names = names_of(guess, "v0", false)?;
    ensure!(
        guess_names == v0,
        "`init_guess` output {guess_names:?} must be {v0:?}"
    );
    let Some((okind, oname)) = output.split_once('.') else {
        bail!("output `{output}` is not `x.<state>` or `z.<algebraic>`");
    };
    ensure!(
        (okind == "x" && states.iter().any(|s| s == oname))
            || (okind == "z" && algs.iter().any(|s| s == oname)),
        "output `{output}` is not a variable of the model"
    );
    let output_t = var_ref(oname, &states, &algs)?;
    let params_t = params
        .iter()
        .map(|p| -> Result<TokenStream> {
            let (name, doc, unit) = (&p.name, &p.doc, &p.unit);
            let check = check_lit(p)?;
            let dyr = match p.dyr {
                Some(k) => {
                    let k = lit(k);
                    quote! { Some(#k) }
                }
                None => quote! { None },
            };
            let default = match p.default {
                Some(v) => {
                    ensure!(v.is_finite(), "parameter `{name}`: default must be finite");
                    let v = Literal::f64_unsuffixed(v);
                    quote! { Some(#v) }
                }
                None => quote! { None },
            };
            Ok(quote! {
                dfl_model_api::ComponentParam {
                    name: #name, doc: #doc, dyr: #dyr, check: #check, unit: #unit, default: #default,
                }
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let lim_names: Vec<String> = match function(g, "limits") {
        Some(l) => names_of(l, "u", false)?,
        None => Vec::new(),
    };
    ensure!(
        lim_names == limiters.iter().map(|l| l.name.clone()).collect::<Vec<_>>(),
        "`limits` outputs {lim_names:?} must be the descriptor's limiters in order"
    );
    let limiters_t = limiters
        .iter()
        .map(|l| -> Result<TokenStream> {
            let kind = match l.kind.as_str() {
                "clip" => quote! { dfl_model_api::LimitKind::Clip },
                "anti_windup" => quote! { dfl_model_api::LimitKind::AntiWindup },
                "anti_windup_moving" => quote! { dfl_model_api::LimitKind::AntiWindupMoving },
                "rate" => quote! { dfl_model_api::LimitKind::Rate },
                "cutoff" => quote! { dfl_model_api::LimitKind::Cutoff },
                k => bail!(
                    "limit kind `{k}` is not clip, anti_windup, anti_windup_moving, rate or cutoff"
                ),
            };
            let var = var_ref(&l.var, &states, &algs)?;
            ensure!(
                matches!(
                    (l.kind.as_str(), l.var.as_str()),
                    ("clip" | "cutoff" | "anti_windup_moving", v) if algs.iter().any(|a| a == v)
                ) || (matches!(l.kind.as_str(), "anti_windup" | "rate")
                    && states.iter().any(|s| s == &l.var)),
                "limit `{}` ({}) acts on `{}` of the wrong kind",
                l.name,
                l.kind,
                l.var
            );
            let held = match (l.kind.as_str(), &l.held) {
                ("anti_windup_moving", Some(h)) => {
                    ensure!(
                        states.iter().any(|s| s == h),
                        "limit `{}` holds `{h}`, which is not a state",
                        l.name
                    );
                    let r = var_ref(h, &states, &algs)?;
                    quote! { Some(#r) }
                }
                ("anti_windup_moving", None) => {
                    bail!(
                        "limit `{}` (anti_windup_moving) names no held state",
                        l.name
                    )
                }
                (_, Some(_)) => bail!("limit `{}` ({}) cannot hold a state", l.name, l.kind),
                (_, None) => quote! { None },
            };
            let (name, lo, hi) = (&l.name, &l.lo, &l.hi);
            Ok(quote! {
                dfl_model_api::Limiter {
                    name: #name, kind: #kind, var: #var, lo: #lo, hi: #hi, held: #held,
                }
            })
        })
        .collect::<Result<Vec<_>>>()?;

    let sig_eq =
        quote! { (x: &[f64], z: &[f64], s: &[f64], p: &[f64], f: &mut [f64], g: &mut [f64]) };
    let w_eq = wrapper(
        eqs,
        "model_equations",
        sig_eq,
        quote! {},
        &[
            ("x", quote! { x }, false),
            ("z", quote! { z }, false),
            ("s", quote! { s }, false),
            ("p", quote! { p }, false),
            ("f", quote! { f }, true),
            ("g", quote! { g }, true),
        ],
    )?;
    let sig_j = quote! { (x: &[f64], z: &[f64], s: &[f64], p: &[f64], j: &mut [&mut [f64]; 6]) };
    let jac_args = jacobian_args(&[
        "d_f_d_x", "d_f_d_z", "d_f_d_s", "d_g_d_x", "d_g_d_z", "d_g_d_s",
    ]);
    let w_eqj = wrapper(
        eqs_j,
        "model_equations_jacobian",
        sig_j,
        quote! { let [j0, j1, j2, j3, j4, j5] = j; },
        &jac_args,
    )?;
    let w_tc = wrapper(
        tc,
        "model_time_constants",
        quote! { (p: &[f64], t: &mut [f64]) },
        quote! {},
        &[("p", quote! { p }, false), ("t", quote! { t }, true)],
    )?;
    let sig_l = quote! { (x: &[f64], z: &[f64], s: &[f64], p: &[f64], u: &mut [f64], lo: &mut [f64], hi: &mut [f64]) };
    let sig_lj = quote! { (x: &[f64], z: &[f64], s: &[f64], p: &[f64], j: &mut [&mut [f64]; 9]) };
    let (w_l, w_lj) = match (function(g, "limits"), function(g, "limits_jacobian")) {
        (Some(l), Some(lj)) => {
            let w_l = wrapper(
                l,
                "model_limits",
                sig_l,
                quote! {},
                &[
                    ("x", quote! { x }, false),
                    ("z", quote! { z }, false),
                    ("s", quote! { s }, false),
                    ("p", quote! { p }, false),
                    ("u", quote! { u }, true),
                    ("lo", quote! { lo }, true),
                    ("hi", quote! { hi }, true),
                ],
            )?;
            let names = [
                "d_u_d_x", "d_u_d_z", "d_u_d_s", "d_lo_d_x", "d_lo_d_z", "d_lo_d_s", "d_hi_d_x",
                "d_hi_d_z", "d_hi_d_s",
            ];
            let args = jacobian_args(&names);
            let prelude = quote! { let [j0, j1, j2, j3, j4, j5, j6, j7, j8] = j; };
            (
                w_l,
                wrapper(lj, "model_limits_jacobian", sig_lj, prelude, &args)?,
            )
        }
        (None, None) => (
            quote! { fn model_limits #sig_l { let _ = (x, z, s, p, u, lo, hi); } },
            quote! { fn model_limits_jacobian #sig_lj { let _ = (x, z, s, p, j); } },
        ),
        _ => bail!("`limits` and `limits_jacobian` come together"),
    };
    let sig_r = quote! { (x: &[f64], z: &[f64], s: &[f64], p: &[f64], f0: &mut [f64]) };
    let sig_rj = quote! { (x: &[f64], z: &[f64], s: &[f64], p: &[f64], j: &mut [&mut [f64]; 3]) };
    let (w_r, w_rj, rest_t, rest_j_t) = match (
        function(g, "rest_equations"),
        function(g, "rest_equations_jacobian"),
    ) {
        (Some(r), Some(rj)) => {
            ensure!(
                names_of(r, "f0", false)? == states,
                "`rest_equations` output `f0` must name the states"
            );
            let w_r = wrapper(
                r,
                "model_rest_equations",
                sig_r,
                quote! {},
                &[
                    ("x", quote! { x }, false),
                    ("z", quote! { z }, false),
                    ("s", quote! { s }, false),
                    ("p", quote! { p }, false),
                    ("f0", quote! { f0 }, true),
                ],
            )?;
            let args = jacobian_args(&["d_f0_d_x", "d_f0_d_z", "d_f0_d_s"]);
            let prelude = quote! { let [j0, j1, j2] = j; };
            (
                w_r,
                wrapper(rj, "model_rest_equations_jacobian", sig_rj, prelude, &args)?,
                quote! { Some(model_rest_equations) },
                quote! { Some(model_rest_equations_jacobian) },
            )
        }
        (None, None) => (quote! {}, quote! {}, quote! { None }, quote! { None }),
        _ => bail!("`rest_equations` and `rest_equations_jacobian` come together"),
    };
    let w_guess = wrapper(
        guess,
        "model_init_guess",
        quote! { (s: &[f64], p: &[f64], out0: &[f64], v0: &mut [f64]) },
        quote! {},
        &[
            ("s", quote! { s }, false),
            ("p", quote! { p }, false),
            ("out0", quote! { out0 }, false),
            ("v0", quote! { v0 }, true),
        ],
    )?;
    let name = &g.group;
    let doc = g.doc.lines().next().unwrap_or_default().trim().to_string();
    let states_t = &states;
    let algs_t = &algs;
    let signals_t = &signals;
    Ok(quote! {
        /// The component's descriptor (see `dfl_model_api::ComponentModel`).
        pub static MODEL: dfl_model_api::ComponentModel = dfl_model_api::ComponentModel {
            name: #name,
            role: #role_t,
            records: &[#(#records),*],
            doc: #doc,
            params: &[#(#params_t),*],
            states: &[#(#states_t),*],
            algebraics: &[#(#algs_t),*],
            signals: &[#(#signals_t),*],
            setpoint: #setpoint_t,
            output: #output_t,
            limiters: &[#(#limiters_t),*],
            notes: &[#(#notes),*],
            equations: model_equations,
            equations_jacobian: model_equations_jacobian,
            time_constants: model_time_constants,
            limits: model_limits,
            limits_jacobian: model_limits_jacobian,
            init_guess: model_init_guess,
            rest_equations: #rest_t,
            rest_equations_jacobian: #rest_j_t,
        };
        #w_eq
        #w_eqj
        #w_tc
        #w_l
        #w_lj
        #w_guess
        #w_r
        #w_rj
    })
}

/// The wrapper arguments of a kernel Jacobian: its outputs `names`, the blocks `j0`, `j1`,
/// ... of the wrapper's `j` array in that order, then the inputs `x`, `z`, `s`, `p`.
fn jacobian_args(names: &[&'static str]) -> Vec<(&'static str, TokenStream, bool)> {
    names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let jk = format_ident!("j{}", k);
            (*n, quote! { #jk }, true)
        })
        .chain([
            ("x", quote! { x }, false),
            ("z", quote! { z }, false),
            ("s", quote! { s }, false),
            ("p", quote! { p }, false),
        ])
        .collect()
}

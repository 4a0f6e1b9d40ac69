//! IR -> Rust source (proc-macro2/quote, formatted with prettyplease).

use anyhow::{Context, Result, bail, ensure};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use crate::ir::{Function, GENERATED, Group, IrSet, Port};

/// Lints the straight-line code may trip; the generated crate allows them.
fn module_allows() -> TokenStream {
    quote! {
        #![allow(unused_variables, unused_parens, non_snake_case, clippy::all, clippy::pedantic, clippy::nursery)]
    }
}

/// `// @generated ...` + `// ir-sha256: ...` header followed by the formatted file.
fn render(hash: &str, tokens: TokenStream, what: &str) -> Result<String> {
    let file: syn::File = syn::parse2(tokens)
        .with_context(|| format!("internal error: emitted {what} does not parse"))?;
    Ok(format!(
        "// {GENERATED}\n// ir-sha256: {hash}\n{}",
        space_items(&prettyplease::unparse(&file))
    ))
}

/// prettyplease packs items together; put a blank line between top-level items (only
/// whitespace changes, so the output still parses to the same tokens).
fn space_items(src: &str) -> String {
    let mut out = String::with_capacity(src.len() + src.len() / 16);
    let mut prev = "";
    for line in src.lines() {
        let starts_item = [
            "///", "#[", "pub ", "fn ", "impl ", "const ", "static ", "mod ",
        ]
        .iter()
        .any(|p| line.starts_with(p));
        let prev_ends_item = prev == "}"
            || prev == "};"
            || (!prev.starts_with([' ', '/', '#']) && prev.ends_with(';'))
            || prev.starts_with("#![")
            || prev == ")]";
        if starts_item && prev_ends_item {
            out.push('\n');
        }
        out.push_str(line);
        out.push('\n');
        prev = line;
    }
    out
}

fn doc_lines(text: &str) -> Vec<TokenStream> {
    text.trim_end()
        .lines()
        .map(|l| {
            let l = if l.is_empty() {
                String::new()
            } else {
                format!(" {l}")
            };
            quote! { #[doc = #l] }
        })
        .collect()
}

fn inner_doc_lines(text: &str) -> Vec<TokenStream> {
    text.trim_end()
        .lines()
        .map(|l| {
            let l = if l.is_empty() {
                String::new()
            } else {
                format!(" {l}")
            };
            quote! { #![doc = #l] }
        })
        .collect()
}

/// `(4.1), (4.2)`.
pub fn equation_list(eqs: &[String]) -> String {
    eqs.iter()
        .map(|e| format!("({e})"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A float literal that parses back to exactly `v` (Rust's `{:?}` is the shortest
/// round-trip form and uses an exponent for very large/small magnitudes).
pub fn float_literal(v: f64) -> Result<TokenStream> {
    ensure!(v.is_finite(), "non-finite constant {v}");
    let text = format!("{:?}_f64", v.abs());
    let lit = syn::LitFloat::new(&text, Span::call_site());
    Ok(if v.is_sign_negative() {
        quote! { -#lit }
    } else {
        quote! { #lit }
    })
}

/// IR prose in rustdoc: escape brackets so citations like `[45]` are not read as links.
fn ir_text(s: &str) -> String {
    s.trim().replace('[', "\\[").replace(']', "\\]")
}

fn port_doc(p: &Port) -> String {
    let shape = if p.cols == 1 {
        format!("{}", p.rows)
    } else {
        format!("{}x{}, column-major", p.rows, p.cols)
    };
    let mut s = format!("- `{}` ({shape})", p.name);
    if !p.doc.is_empty() {
        s.push_str(": ");
        s.push_str(&ir_text(&p.doc));
    }
    if let Some(j) = &p.jacobian {
        s.push_str(&format!(" Jacobian d `{}` / d `{}`.", j.of, j.wrt));
    }
    if let Some(c) = &p.components {
        let list = c
            .iter()
            .map(|c| format!("`{c}`"))
            .collect::<Vec<_>>()
            .join(", ");
        s.push_str(&format!(" Components: {list}."));
    }
    s
}

fn function_doc(f: &Function) -> String {
    let mut doc = ir_text(&f.doc);
    if !f.equations.is_empty() {
        doc.push_str(&format!(
            "\n\nSeed equations: {}.",
            equation_list(&f.equations)
        ));
    }
    if let Some(base) = &f.jacobian_of {
        doc.push_str(&format!("\n\nJacobian of [`{base}`]."));
    }
    if !f.inputs.is_empty() {
        doc.push_str("\n\nInputs:");
        for p in &f.inputs {
            doc.push('\n');
            doc.push_str(&port_doc(p));
        }
    }
    doc.push_str("\n\nOutputs:");
    for p in &f.outputs {
        doc.push('\n');
        doc.push_str(&port_doc(p));
    }
    doc
}

/// `pub mod <fn>_<port> { ROWS, COLS, LEN, <COMPONENT>... }` for every port.
fn index_module(f: &Function, p: &Port, kind: &str) -> TokenStream {
    let m = format_ident!("{}_{}", f.name, p.name);
    let (rows, cols, len) = (lit(p.rows), lit(p.cols), lit(p.len()));
    let doc = format!(
        " Shape and index constants of {kind} `{}` of [`{}`].",
        p.name, f.name
    );
    let comps = p.components.iter().flatten().enumerate().map(|(i, c)| {
        let id = Ident::new(&c.to_ascii_uppercase(), Span::call_site());
        let d = format!(" Index of `{c}`.");
        let i = lit(i);
        quote! { #[doc = #d] pub const #id: usize = #i; }
    });
    quote! {
        #[doc = #doc]
        pub mod #m {
            /// Rows.
            pub const ROWS: usize = #rows;
            /// Columns.
            pub const COLS: usize = #cols;
            /// Number of entries (`ROWS * COLS`, column-major).
            pub const LEN: usize = #len;
            #(#comps)*
        }
    }
}

fn lit(n: usize) -> Literal {
    Literal::usize_unsuffixed(n)
}

/// Number of work-slot arguments an op takes, `None` if unknown.
fn arity(op: &str) -> Option<usize> {
    Some(match op {
        "assign" | "neg" | "exp" | "log" | "sqrt" | "sq" | "twice" | "sin" | "cos" | "tan"
        | "asin" | "acos" | "atan" | "not" | "floor" | "ceil" | "fabs" | "sign" | "inv"
        | "sinh" | "cosh" | "tanh" | "asinh" | "acosh" | "atanh" | "log1p" | "expm1" => 1,
        "add" | "sub" | "mul" | "div" | "pow" | "constpow" | "lt" | "le" | "eq" | "ne" | "and"
        | "or" | "fmod" | "copysign" | "if_else_zero" | "fmin" | "fmax" | "atan2" | "hypot" => 2,
        _ => return None,
    })
}

/// Expression of a CasADi op applied to the SSA locals `a` (and `b`), with CasADi's
/// semantics (casadi/core/calculus.h).
fn op_expr(op: &str, a: &Ident, b: Option<&Ident>) -> TokenStream {
    let one = quote! { 1.0_f64 };
    let zero = quote! { 0.0_f64 };
    if let Some(b) = b {
        return match op {
            "add" => quote! { #a + #b },
            "sub" => quote! { #a - #b },
            "mul" => quote! { #a * #b },
            "div" => quote! { #a / #b },
            "pow" | "constpow" => quote! { #a.powf(#b) },
            "lt" => quote! { if #a < #b { #one } else { #zero } },
            "le" => quote! { if #a <= #b { #one } else { #zero } },
            "eq" => quote! { if #a == #b { #one } else { #zero } },
            "ne" => quote! { if #a != #b { #one } else { #zero } },
            "and" => quote! { if #a != 0.0 && #b != 0.0 { #one } else { #zero } },
            "or" => quote! { if #a != 0.0 || #b != 0.0 { #one } else { #zero } },
            "fmod" => quote! { #a % #b },
            "copysign" => quote! { #a.copysign(#b) },
            "if_else_zero" => quote! { if #a != 0.0 { #b } else { #zero } },
            "fmin" => quote! { #a.min(#b) },
            "fmax" => quote! { #a.max(#b) },
            "atan2" => quote! { #a.atan2(#b) },
            "hypot" => quote! { #a.hypot(#b) },
            _ => unreachable!("binary op {op}"),
        };
    }
    match op {
        "assign" => quote! { #a },
        "neg" => quote! { -#a },
        "exp" => quote! { #a.exp() },
        "log" => quote! { #a.ln() },
        "sqrt" => quote! { #a.sqrt() },
        "sq" => quote! { #a * #a },
        "twice" => quote! { #a + #a },
        "sin" => quote! { #a.sin() },
        "cos" => quote! { #a.cos() },
        "tan" => quote! { #a.tan() },
        "asin" => quote! { #a.asin() },
        "acos" => quote! { #a.acos() },
        "atan" => quote! { #a.atan() },
        "not" => quote! { if #a == 0.0 { #one } else { #zero } },
        "floor" => quote! { #a.floor() },
        "ceil" => quote! { #a.ceil() },
        "fabs" => quote! { #a.abs() },
        // CasADi: x < 0 ? -1 : (x > 0 ? 1 : x), so sign(0) = 0 and sign(NaN) = NaN.
        "sign" => quote! { if #a < 0.0 { -1.0_f64 } else if #a > 0.0 { #one } else { #a } },
        "inv" => quote! { 1.0_f64 / #a },
        "sinh" => quote! { #a.sinh() },
        "cosh" => quote! { #a.cosh() },
        "tanh" => quote! { #a.tanh() },
        "asinh" => quote! { #a.asinh() },
        "acosh" => quote! { #a.acosh() },
        "atanh" => quote! { #a.atanh() },
        "log1p" => quote! { #a.ln_1p() },
        "expm1" => quote! { #a.exp_m1() },
        _ => unreachable!("unary op {op}"),
    }
}

/// The straight-line body of one function.
fn function_body(f: &Function) -> Result<Vec<TokenStream>> {
    ensure!(
        f.n_work > 0 || f.algorithm.iter().all(|i| i.op == "output"),
        "n_work is 0"
    );
    let mut slot: Vec<Option<Ident>> = vec![None; f.n_work];
    let mut written: Vec<Vec<bool>> = f.outputs.iter().map(|o| vec![false; o.len()]).collect();
    let mut stmts = Vec::new();
    let mut next = 0usize;
    let work = |s: usize| -> Result<usize> {
        ensure!(
            s < f.n_work,
            "work slot {s} is out of range (n_work = {})",
            f.n_work
        );
        Ok(s)
    };
    for (k, ins) in f.algorithm.iter().enumerate() {
        let ctx = || format!("instruction {k} (`{}`)", ins.op);
        let read = |slot: &[Option<Ident>], s: usize| -> Result<Ident> {
            let s = work(s)?;
            slot[s]
                .clone()
                .with_context(|| format!("work slot {s} is read before it is written"))
        };
        match ins.op.as_str() {
            "output" => {
                let (Some(arg), Some(o), Some(nz)) = (ins.arg, ins.output, ins.nz) else {
                    bail!("{}: an output needs \"arg\", \"output\" and \"nz\"", ctx());
                };
                let port = f
                    .outputs
                    .get(o)
                    .with_context(|| format!("{}: output index {o} out of range", ctx()))?;
                ensure!(
                    nz < port.len(),
                    "{}: nz {nz} out of range for output `{}`",
                    ctx(),
                    port.name
                );
                let src = read(&slot, arg).with_context(ctx)?;
                let name = format_ident!("{}", port.name);
                let nzl = lit(nz);
                stmts.push(quote! { #name[#nzl] = #src; });
                written[o][nz] = true;
            }
            op => {
                let out = ins
                    .out
                    .with_context(|| format!("{}: missing \"out\"", ctx()))?;
                let out = work(out).with_context(ctx)?;
                let expr = match op {
                    "input" => {
                        let (Some(i), Some(nz)) = (ins.input, ins.nz) else {
                            bail!("{}: an input needs \"input\" and \"nz\"", ctx());
                        };
                        let port = f
                            .inputs
                            .get(i)
                            .with_context(|| format!("{}: input index {i} out of range", ctx()))?;
                        ensure!(
                            nz < port.len(),
                            "{}: nz {nz} out of range for input `{}`",
                            ctx(),
                            port.name
                        );
                        let name = format_ident!("{}", port.name);
                        let nz = lit(nz);
                        quote! { #name[#nz] }
                    }
                    "const" => {
                        let v = ins
                            .value
                            .with_context(|| format!("{}: a const needs \"value\"", ctx()))?;
                        float_literal(v).with_context(ctx)?
                    }
                    _ => {
                        let Some(n) = arity(op) else {
                            bail!(
                                "unknown CasADi op `{op}` (instruction {k}); the emitter supports: input, output, const, {}",
                                SUPPORTED_OPS.join(", ")
                            );
                        };
                        let args = ins.args.as_deref().unwrap_or(&[]);
                        ensure!(
                            args.len() == n,
                            "{}: expected {n} args, got {}",
                            ctx(),
                            args.len()
                        );
                        let a = read(&slot, args[0]).with_context(ctx)?;
                        let b = if n == 2 {
                            Some(read(&slot, args[1]).with_context(ctx)?)
                        } else {
                            None
                        };
                        op_expr(op, &a, b.as_ref())
                    }
                };
                let local = format_ident!("w{}", next);
                next += 1;
                stmts.push(quote! { let #local = #expr; });
                slot[out] = Some(local);
            }
        }
    }
    for (o, port) in f.outputs.iter().enumerate() {
        let name = format_ident!("{}", port.name);
        for (nz, w) in written[o].iter().enumerate() {
            if !w {
                let nz = lit(nz);
                stmts.push(quote! { #name[#nz] = 0.0; });
            }
        }
    }
    Ok(stmts)
}

/// All op names besides input/output/const, for error messages and docs.
pub const SUPPORTED_OPS: &[&str] = &[
    "assign",
    "add",
    "sub",
    "mul",
    "div",
    "neg",
    "exp",
    "log",
    "pow",
    "constpow",
    "sqrt",
    "sq",
    "twice",
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "atan",
    "lt",
    "le",
    "eq",
    "ne",
    "not",
    "and",
    "or",
    "floor",
    "ceil",
    "fmod",
    "fabs",
    "sign",
    "copysign",
    "if_else_zero",
    "fmin",
    "fmax",
    "inv",
    "sinh",
    "cosh",
    "tanh",
    "asinh",
    "acosh",
    "atanh",
    "atan2",
    "log1p",
    "expm1",
    "hypot",
];

fn emit_function(f: &Function) -> Result<TokenStream> {
    let docs = doc_lines(&function_doc(f));
    let name = format_ident!("{}", f.name);
    let ins = f.inputs.iter().map(|p| {
        let n = format_ident!("{}", p.name);
        let len = lit(p.len());
        quote! { #n: &[f64; #len] }
    });
    let outs = f.outputs.iter().map(|p| {
        let n = format_ident!("{}", p.name);
        let len = lit(p.len());
        quote! { #n: &mut [f64; #len] }
    });
    let body = function_body(f)?;
    let mods_in = f.inputs.iter().map(|p| index_module(f, p, "input"));
    let mods_out = f.outputs.iter().map(|p| index_module(f, p, "output"));
    Ok(quote! {
        #(#docs)*
        #[inline]
        pub fn #name(#(#ins,)* #(#outs),*) {
            #(#body)*
        }
        #(#mods_in)*
        #(#mods_out)*
    })
}

/// `src/<group>.rs`.
pub fn emit_group(g: &Group, hash: &str) -> Result<String> {
    let mut items = Vec::new();
    let mut item_names = std::collections::BTreeSet::new();
    for f in &g.functions {
        ensure!(
            item_names.insert(f.name.clone()),
            "item name `{}` is generated twice",
            f.name
        );
        for p in f.inputs.iter().chain(&f.outputs) {
            let m = format!("{}_{}", f.name, p.name);
            ensure!(
                item_names.insert(m.clone()),
                "group `{}`: module name `{m}` is generated twice",
                g.group
            );
        }
        items.push(
            emit_function(f)
                .with_context(|| format!("group `{}`, function `{}`", g.group, f.name))?,
        );
    }
    if let Some(d) = crate::emit_descriptor::emit(g)? {
        items.push(d);
    }
    let mut doc = ir_text(&g.doc);
    if doc.is_empty() {
        doc = format!("Kernel group `{}`.", g.group);
    }
    doc.push_str("\n\nGenerated from `generated/ir/");
    doc.push_str(&g.group);
    doc.push_str(".json` (CasADi straight-line code); see `docs/ir.md`.");
    let docs = inner_doc_lines(&doc);
    let allows = module_allows();
    render(
        hash,
        quote! {
            #(#docs)*
            #allows
            #(#items)*
        },
        &format!("module `{}`", g.group),
    )
}

/// `src/lib.rs`.
pub fn emit_lib(ir: &IrSet) -> Result<String> {
    let mods = ir.groups.iter().map(|g| {
        let m = format_ident!("{}", g.group.group);
        let d = if g.group.doc.trim().is_empty() {
            format!(" Kernel group `{}`.", g.group.group)
        } else {
            format!(
                " {}",
                ir_text(g.group.doc.trim().lines().next().unwrap_or_default())
            )
        };
        quote! { #[doc = #d] #[rustfmt::skip] pub mod #m; }
    });
    let hash = &ir.hash;
    // Block test fixtures (groups `block_*`) are components too, listed apart.
    let component_list = |fixtures: bool| {
        ir.groups
            .iter()
            .filter(move |g| {
                matches!(
                    g.group.descriptor,
                    Some(dfl_ir_schema::Descriptor::Component { .. })
                ) && g.group.group.starts_with("block_") == fixtures
            })
            .map(|g| {
                let m = format_ident!("{}", g.group.group);
                quote! { &#m::MODEL }
            })
    };
    let components = component_list(false);
    let fixtures = component_list(true);
    // The lists name `dfl_model_api`: only an IR with components has them (a kernel-only
    // IR, such as the emitter's test fixtures, compiles without that crate).
    let has_components = ir.groups.iter().any(|g| {
        matches!(
            g.group.descriptor,
            Some(dfl_ir_schema::Descriptor::Component { .. })
        )
    });
    let lists = has_components.then(|| {
        quote! {
            /// Every control component (exciters, governors, stabilizers), by group name order.
            pub static COMPONENTS: &[&dfl_model_api::ComponentModel] = &[#(#components),*];
            /// The block test fixtures (groups `block_*`: one control block each, driven by
            /// the test input `u`), not part of the library.
            pub static BLOCK_FIXTURES: &[&dfl_model_api::ComponentModel] = &[#(#fixtures),*];
        }
    });
    render(
        hash,
        quote! {
            //! Kernels generated by `cargo xtask gen` from the modelgen IR (`generated/ir/`),
            //! see `docs/ir.md`. Every function is allocation-free straight-line code.
            //! The modules are formatted by the generator (prettyplease), hence `rustfmt::skip`.
            #(#mods)*
            #lists
            /// Table of all kernels with slice-based entry points (tests, tooling).
            #[rustfmt::skip]
            pub mod registry;
            /// SHA-256 of the canonical IR these kernels were generated from.
            pub const IR_SHA256: &str = #hash;
        },
        "lib.rs",
    )
}

fn port_literal(p: &Port) -> TokenStream {
    let name = &p.name;
    let (rows, cols) = (lit(p.rows), lit(p.cols));
    match &p.jacobian {
        Some(j) => {
            let (of, wrt) = (&j.of, &j.wrt);
            quote! { Port::jacobian_of(#name, #rows, #cols, #of, #wrt) }
        }
        None => quote! { Port::new(#name, #rows, #cols) },
    }
}

/// `src/registry.rs`.
pub fn emit_registry(ir: &IrSet) -> Result<String> {
    let mut kernels = Vec::new();
    let mut wrappers = Vec::new();
    for g in &ir.groups {
        let gname = &g.group.group;
        let gmod = format_ident!("{}", gname);
        for f in &g.group.functions {
            let fname = &f.name;
            let fid = format_ident!("{}", f.name);
            let wrapper = format_ident!("eval_{}__{}", gname, f.name);
            let inputs = f.inputs.iter().map(port_literal);
            let outputs = f.outputs.iter().map(port_literal);
            let jac = match &f.jacobian_of {
                Some(b) => quote! { Some(#b) },
                None => quote! { None },
            };
            kernels.push(quote! {
                Kernel {
                    group: #gname,
                    name: #fname,
                    inputs: &[#(#inputs),*],
                    outputs: &[#(#outputs),*],
                    jacobian_of: #jac,
                    eval: #wrapper,
                }
            });
            let (n_in, n_out) = (f.inputs.len(), f.outputs.len());
            let n_in_l = lit(n_in);
            let in_args = f.inputs.iter().enumerate().map(|(i, p)| {
                let msg = format!(
                    "{gname}::{fname}: input `{}` must have {} entries",
                    p.name,
                    p.len()
                );
                let i = lit(i);
                quote! { inputs[#i].try_into().expect(#msg) }
            });
            let out_binds: Vec<Ident> = (0..n_out).map(|i| format_ident!("o{}", i)).collect();
            let out_args = f.outputs.iter().zip(&out_binds).map(|(p, b)| {
                let msg = format!(
                    "{gname}::{fname}: output `{}` must have {} entries",
                    p.name,
                    p.len()
                );
                quote! { (&mut **#b).try_into().expect(#msg) }
            });
            let msg_in = format!("{gname}::{fname}: expected {n_in} inputs");
            let msg_out = format!("{gname}::{fname}: expected {n_out} outputs");
            wrappers.push(quote! {
                fn #wrapper(inputs: &[&[f64]], outputs: &mut [&mut [f64]]) {
                    assert!(inputs.len() == #n_in_l, #msg_in);
                    let [#(#out_binds),*] = outputs else { panic!(#msg_out) };
                    crate::#gmod::#fid(#(#in_args,)* #(#out_args),*);
                }
            });
        }
    }
    render(
        &ir.hash,
        quote! {
            //! Table of all generated kernels (test and tooling glue: the wrappers panic on
            //! shape mismatches; runtime code calls the typed functions directly).
            #![allow(non_snake_case, clippy::all)]

            /// An input or output of a kernel.
            #[derive(Debug, Clone, Copy, PartialEq, Eq)]
            pub struct Port {
                pub name: &'static str,
                pub rows: usize,
                pub cols: usize,
                /// For a Jacobian output: `(base output, input)` it differentiates.
                pub jacobian: Option<(&'static str, &'static str)>,
            }

            impl Port {
                /// A plain input or output.
                pub const fn new(name: &'static str, rows: usize, cols: usize) -> Port {
                    Port { name, rows, cols, jacobian: None }
                }

                /// A Jacobian output d `of` / d `wrt`.
                pub const fn jacobian_of(name: &'static str, rows: usize, cols: usize, of: &'static str, wrt: &'static str) -> Port {
                    Port { name, rows, cols, jacobian: Some((of, wrt)) }
                }

                /// Number of entries (`rows * cols`, column-major).
                pub const fn len(&self) -> usize {
                    self.rows * self.cols
                }
            }

            /// One generated function with a slice-based entry point.
            #[derive(Debug, Clone, Copy)]
            pub struct Kernel {
                pub group: &'static str,
                pub name: &'static str,
                pub inputs: &'static [Port],
                pub outputs: &'static [Port],
                /// Base function (same group) if this is a Jacobian.
                pub jacobian_of: Option<&'static str>,
                /// Calls the typed function; panics if the slice lengths do not match.
                pub eval: fn(&[&[f64]], &mut [&mut [f64]]),
            }

            /// All kernels, by group then in IR order.
            pub static KERNELS: &[Kernel] = &[#(#kernels),*];

            /// Looks a kernel up by group and name.
            pub fn kernel(group: &str, name: &str) -> Option<&'static Kernel> {
                KERNELS.iter().find(|k| k.group == group && k.name == name)
            }

            #(#wrappers)*
        },
        "registry.rs",
    )
}

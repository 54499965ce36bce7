//! Emission: a vehicle's straight-line programs as a Rust module implementing
//! `maglev_dynamics::VehicleDynamics`.
//!
//! The module's frame is built with `quote` and parsed with `syn` (so that malformed code is
//! caught here, not in a user's build); the bodies of `equations` and `point_kinematics`,
//! nearly all of the code, are built directly as `syn` syntax trees, which cannot be
//! malformed. `selected_point_kinematics` (the kinematics statements regrouped into a shared
//! prefix and one conditional block per class of coincident points) is quoted around the
//! same statements and parsed with the frame; so is the kinematics part of `stage`, whose
//! equations part (the statements of `equations` in a block) is appended as a tree. The file
//! is formatted with `prettyplease`.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use maglev_cas::Symbol;
use maglev_cas::VehiclePrograms;
use maglev_cas::{Instruction, Output, PointSplit, Program};
use maglev_geometry::Geometry;

const ANGLES: [&str; 6] = ["x", "y", "z", "alpha", "beta", "gamma"];

/// Options of the emitted module.
#[derive(Clone, Debug)]
pub struct EmitOptions {
    /// Name of the generated type, e.g. `Conveyor`.
    pub type_name: String,
    /// Path of the `maglev-dynamics` crate as seen from the generated code
    /// (`::maglev_dynamics` for another crate).
    pub dynamics_crate: String,
    /// Whether to emit `equation_partials`, the exact partial derivatives of M, k and g
    /// (`maglev_cas::equation_partials`); without it the engine differences its equations
    /// centrally (the trait's default). On by default; the code grows by about five times the
    /// equations' operations, which matters only for the compile time of large trees.
    pub partials: bool,
    /// Whether to emit `equations_lanes`, the equations generic over the number type
    /// (`maglev_dynamics::Lanes`), and the `equations_batch` that evaluates many states in
    /// SIMD lanes with it; without it `equations_batch` evaluates one state at a time (the
    /// trait's default). On by default; it doubles the equations' share of the compile time.
    pub batch: bool,
    /// Above this many temporaries a function keeps them in one array rather than a `let`
    /// each (default [`MOST_LET_TEMPORARIES`], 2000): a debug build of some four thousand
    /// nested `let`s overflows rustc's stack. In an optimised build neither form is always the
    /// faster (BENCHMARKS.md, "Derivatives"). 0 puts every function's temporaries in an array.
    pub most_let_temporaries: usize,
}

impl Default for EmitOptions {
    fn default() -> Self {
        EmitOptions {
            type_name: "Vehicle".into(),
            dynamics_crate: "::maglev_dynamics".into(),
            partials: true,
            batch: true,
            most_let_temporaries: MOST_LET_TEMPORARIES,
        }
    }
}

/// An error of emission (the generated code does not parse, or an option is not a path).
#[derive(Debug, Clone)]
pub struct EmitError(pub String);

impl std::fmt::Display for EmitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "code emission failed: {}", self.0)
    }
}

impl std::error::Error for EmitError {}

/// The name of coordinate `i` in generated code: x .. gamma, then q6, q7, ... for the joints.
fn coordinate_name(i: u8) -> String {
    ANGLES.get(i as usize).map_or_else(|| format!("q{i}"), |a| a.to_string())
}

fn input_name(s: Symbol) -> Ident {
    let name = match s {
        Symbol::Sin(i) => format!("sin_{}", coordinate_name(i)),
        Symbol::Cos(i) => format!("cos_{}", coordinate_name(i)),
        Symbol::Coordinate(i) => coordinate_name(i),
        Symbol::Rate(i) => format!("{}_rate", coordinate_name(i)),
        Symbol::Acceleration(i) => format!("{}_acceleration", coordinate_name(i)),
        Symbol::Mass => "mass".into(),
        Symbol::FirstMoment(i) => format!("h{}", i + 1),
        Symbol::Inertia(k) => ["i_xx", "i_yy", "i_zz", "i_xy", "i_xz", "i_yz"][k as usize].into(),
        Symbol::Force(p, a) => format!("force_{}_{}", p, a + 1),
        Symbol::Gravity => "g0".into(),
        Symbol::Aux(n) => format!("aux{n}"),
    };
    Ident::new(&name, Span::call_site())
}

/// Builders for the few kinds of syntax tree that the function bodies consist of. The
/// bodies are most of the module, and building their trees directly instead of quoting and
/// parsing tokens makes emission several times faster; the printed code is the same.
mod ast {
    use proc_macro2::{Ident, Literal, Span};
    use syn::punctuated::Punctuated;
    use syn::{BinOp, Expr, Local, LocalInit, Member, Pat, PatIdent, Path, Stmt, UnOp};

    fn span() -> Span {
        Span::call_site()
    }

    pub fn ident(name: &str) -> Ident {
        Ident::new(name, span())
    }

    pub fn path(segments: &[&str]) -> Expr {
        let mut p = Path { leading_colon: None, segments: Punctuated::new() };
        for s in segments {
            p.segments.push(syn::PathSegment::from(ident(s)));
        }
        Expr::Path(syn::ExprPath { attrs: Vec::new(), qself: None, path: p })
    }

    pub fn var(id: &Ident) -> Expr {
        Expr::Path(syn::ExprPath { attrs: Vec::new(), qself: None, path: Path::from(id.clone()) })
    }

    /// A float literal; negative numbers in parentheses, as `(-0.5)`.
    pub fn float(x: f64) -> Expr {
        let lit = Expr::Lit(syn::ExprLit {
            attrs: Vec::new(),
            lit: syn::Lit::Float(syn::LitFloat::from(Literal::f64_unsuffixed(x.abs()))),
        });
        if x.is_sign_negative() {
            paren(neg(lit))
        } else {
            lit
        }
    }

    /// A `usize` literal, as `3usize`.
    pub fn index_literal(i: usize) -> Expr {
        Expr::Lit(syn::ExprLit {
            attrs: Vec::new(),
            lit: syn::Lit::Int(syn::LitInt::from(Literal::usize_suffixed(i))),
        })
    }

    fn paren(e: Expr) -> Expr {
        Expr::Paren(syn::ExprParen {
            attrs: Vec::new(),
            paren_token: Default::default(),
            expr: Box::new(e),
        })
    }

    pub fn neg(e: Expr) -> Expr {
        Expr::Unary(syn::ExprUnary {
            attrs: Vec::new(),
            op: UnOp::Neg(Default::default()),
            expr: Box::new(e),
        })
    }

    pub fn binary(left: Expr, op: BinOp, right: Expr) -> Expr {
        Expr::Binary(syn::ExprBinary {
            attrs: Vec::new(),
            left: Box::new(left),
            op,
            right: Box::new(right),
        })
    }

    /// `base.name`.
    pub fn field(base: Expr, name: &str) -> Expr {
        Expr::Field(syn::ExprField {
            attrs: Vec::new(),
            base: Box::new(base),
            dot_token: Default::default(),
            member: Member::Named(ident(name)),
        })
    }

    /// `base[i]`.
    pub fn index(base: Expr, i: Expr) -> Expr {
        Expr::Index(syn::ExprIndex {
            attrs: Vec::new(),
            expr: Box::new(base),
            bracket_token: Default::default(),
            index: Box::new(i),
        })
    }

    /// `base[(i, j)]`.
    pub fn index2(base: Expr, i: usize, j: usize) -> Expr {
        let mut elems = Punctuated::new();
        elems.push(index_literal(i));
        elems.push(index_literal(j));
        let pair = Expr::Tuple(syn::ExprTuple {
            attrs: Vec::new(),
            paren_token: Default::default(),
            elems,
        });
        index(base, pair)
    }

    /// `f(arg)`.
    pub fn call(f: Expr, arg: Expr) -> Expr {
        Expr::Call(syn::ExprCall {
            attrs: Vec::new(),
            func: Box::new(f),
            paren_token: Default::default(),
            args: std::iter::once(arg).collect(),
        })
    }

    /// `receiver.name(args, ...)`.
    pub fn method_call(receiver: Expr, name: &str, args: Vec<Expr>) -> Expr {
        Expr::MethodCall(syn::ExprMethodCall {
            attrs: Vec::new(),
            receiver: Box::new(receiver),
            dot_token: Default::default(),
            method: ident(name),
            turbofish: None,
            paren_token: Default::default(),
            args: args.into_iter().collect(),
        })
    }

    /// `S::splat(x)`: `x` (an `f64`) in every lane of the lane code's number type `S`.
    pub fn splat(x: Expr) -> Expr {
        call(path(&["S", "splat"]), x)
    }

    /// `f([args, ...])`.
    pub fn call_with_array(f: Expr, args: Vec<Expr>) -> Expr {
        let array = Expr::Array(syn::ExprArray {
            attrs: Vec::new(),
            bracket_token: Default::default(),
            elems: args.into_iter().collect(),
        });
        call(f, array)
    }

    pub fn pat_ident(id: Ident) -> Pat {
        if id == "_" {
            return Pat::Wild(syn::PatWild {
                attrs: Vec::new(),
                underscore_token: Default::default(),
            });
        }
        Pat::Ident(PatIdent {
            attrs: Vec::new(),
            by_ref: None,
            mutability: None,
            ident: id,
            subpat: None,
        })
    }

    /// `[(a, b), ...]`.
    pub fn pat_pairs(pairs: Vec<(Ident, Ident)>) -> Pat {
        let elems = pairs
            .into_iter()
            .map(|(a, b)| {
                let mut elems = Punctuated::new();
                elems.push(pat_ident(a));
                elems.push(pat_ident(b));
                Pat::Tuple(syn::PatTuple {
                    attrs: Vec::new(),
                    paren_token: Default::default(),
                    elems,
                })
            })
            .collect();
        Pat::Slice(syn::PatSlice { attrs: Vec::new(), bracket_token: Default::default(), elems })
    }

    /// `let pat = value;`.
    pub fn let_stmt(pat: Pat, value: Expr) -> Stmt {
        Stmt::Local(Local {
            attrs: Vec::new(),
            let_token: Default::default(),
            pat,
            init: Some(LocalInit {
                eq_token: Default::default(),
                expr: Box::new(value),
                diverge: None,
            }),
            semi_token: Default::default(),
        })
    }

    /// `place = value;`.
    pub fn assign(place: Expr, value: Expr) -> Stmt {
        Stmt::Expr(
            Expr::Assign(syn::ExprAssign {
                attrs: Vec::new(),
                left: Box::new(place),
                eq_token: Default::default(),
                right: Box::new(value),
            }),
            Some(Default::default()),
        )
    }
}

/// Where the lane code (`equations_lanes`) reads input `s`: the state and forces are lanes
/// already; the parameters and gravity, one number for all lanes, are splat.
fn lane_input_source(s: Symbol) -> syn::Expr {
    use ast::{index_literal, method_call, path};
    let state = |name: &str, args: Vec<syn::Expr>| method_call(path(&["state"]), name, args);
    match s {
        Symbol::Coordinate(i) => state("coordinate", vec![index_literal(i as usize)]),
        Symbol::Rate(i) => state("rate", vec![index_literal(i as usize)]),
        Symbol::Force(p, a) => {
            state("force", vec![index_literal(p as usize), index_literal(a as usize)])
        }
        _ => ast::splat(input_source(s)),
    }
}

fn input_source(s: Symbol) -> syn::Expr {
    use ast::{field, index, index2, index_literal, path};
    let state = |name: &str| field(path(&["state"]), name);
    let parameters = |name: &str| field(path(&["parameters"]), name);
    match s {
        Symbol::Coordinate(i) => index(state("coordinates"), index_literal(i as usize)),
        Symbol::Rate(i) => index(state("rates"), index_literal(i as usize)),
        Symbol::Mass => parameters("mass"),
        Symbol::FirstMoment(i) => index(parameters("first_moment"), index_literal(i as usize)),
        Symbol::Inertia(k) => {
            let (i, j) = [(0usize, 0usize), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)][k as usize];
            index2(parameters("inertia"), i, j)
        }
        Symbol::Force(p, a) => {
            index(index(path(&["forces"]), index_literal(p as usize)), index_literal(a as usize))
        }
        Symbol::Gravity => path(&["g0"]),
        other => panic!("symbol {other} is not an input of the generated code"),
    }
}

fn float(x: f64) -> TokenStream {
    let lit = Literal::f64_unsuffixed(x.abs());
    if x.is_sign_negative() {
        quote!((-#lit))
    } else {
        quote!(#lit)
    }
}

/// The statements computing a program's instructions, one instruction at a time.
struct Statements {
    /// The `sin_cos_all` call computing sin and cos of every angle the program uses.
    trig: Option<syn::Stmt>,
    /// `let mut t = [0.0f64; N];` where the temporaries are elements of one array (see
    /// [`body_in_array`]), to be placed before the first instruction's statement.
    declaration: Option<syn::Stmt>,
    /// The statement computing each instruction (`let` of a temporary or of an input, or an
    /// assignment to an element of the array), or `None` if its value needs none (a constant,
    /// sin or cos).
    instruction: Vec<Option<syn::Stmt>>,
    /// The expression for each instruction's value.
    value: Vec<syn::Expr>,
}

/// The default of [`EmitOptions::most_let_temporaries`]: the shipped vehicles' functions stay
/// below it (only the large chains of the benchmarks go above).
pub const MOST_LET_TEMPORARIES: usize = 2000;

/// The `sin_cos_all` call computing sin and cos of every angle that one of `programs` uses
/// (`_` for a sin or cos none uses), or `None` if they use none. sin and cos of an angle do
/// not depend on which other angles are in the call (`sin_cos_all` picks, for all angles at
/// once, a kernel that `sin_cos` would pick for each of them), so one call can serve several
/// programs.
fn trig_statement(programs: &[&Program]) -> Option<syn::Stmt> {
    trig_call(programs, "sin_cos_all")
}

/// [`trig_statement`] calling `function` (`sin_cos_all`, or `sin_cos_lanes` in lane code).
fn trig_call(programs: &[&Program], function: &str) -> Option<syn::Stmt> {
    let source = if function == "sin_cos_lanes" { lane_input_source } else { input_source };
    let has = |s: Symbol| programs.iter().any(|p| p.instructions.contains(&Instruction::Input(s)));
    let (mut patterns, mut angles) = (Vec::new(), Vec::new());
    for q in 0..=u8::MAX {
        let (sin, cos) = (Symbol::Sin(q), Symbol::Cos(q));
        if !has(sin) && !has(cos) {
            continue;
        }
        let name = |s: Symbol| if has(s) { input_name(s) } else { ast::ident("_") };
        patterns.push((name(sin), name(cos)));
        angles.push(source(Symbol::Coordinate(q)));
    }
    (!angles.is_empty()).then(|| {
        let call = ast::call_with_array(ast::path(&["dynamics", function]), angles);
        ast::let_stmt(ast::pat_pairs(patterns), call)
    })
}

/// `t`, the array that keeps a program's temporaries if it has more than `most_lets`
/// ([`EmitOptions::most_let_temporaries`]), or `None` for one `let` each.
fn temporary_array(program: &Program, most_lets: usize) -> Option<Ident> {
    let temporaries = program
        .instructions
        .iter()
        .filter(|i| {
            !matches!(
                i,
                Instruction::Constant(_) | Instruction::Input(Symbol::Sin(_) | Symbol::Cos(_))
            )
        })
        .count();
    (temporaries > most_lets).then(|| ast::ident("t"))
}

impl Statements {
    /// The statements of `program`, with `let`s up to `most_lets` temporaries and in one array
    /// `t` above ([`EmitOptions::most_let_temporaries`]).
    fn new(program: &Program, most_lets: usize) -> Statements {
        Statements::with_temporaries(program, temporary_array(program, most_lets).as_ref(), false)
    }

    /// As [`Statements::new`], with every temporary and input (but sin and cos) an element of
    /// the array `array` if given, rather than a `let` of its own: see [`body_in_array`].
    /// With `lanes`, the statements of lane code, generic over the number type `S`
    /// (`equations_lanes`): constants, parameters and gravity are splat, trig is
    /// `sin_cos_lanes`; the operations are the same, in the same order.
    fn with_temporaries(program: &Program, array: Option<&Ident>, lanes: bool) -> Statements {
        // sin and cos of all angles come from one sin_cos_all call.
        let trig = trig_call(&[program], if lanes { "sin_cos_lanes" } else { "sin_cos_all" });
        let source = if lanes { lane_input_source } else { input_source };
        let mut instruction = Vec::with_capacity(program.instructions.len());
        let mut value: Vec<syn::Expr> = Vec::with_capacity(program.instructions.len());
        let mut temp = 0usize;
        for ins in &program.instructions {
            let v = |n: &u32| value[*n as usize].clone();
            let (statement, expr) = match ins {
                Instruction::Input(s @ (Symbol::Sin(_) | Symbol::Cos(_))) => {
                    (None, ast::var(&input_name(*s)))
                }
                Instruction::Input(s) if array.is_none() => {
                    let id = input_name(*s);
                    (Some(ast::let_stmt(ast::pat_ident(id.clone()), source(*s))), ast::var(&id))
                }
                Instruction::Constant(bits) if lanes => {
                    (None, ast::splat(ast::float(f64::from_bits(*bits))))
                }
                Instruction::Constant(bits) => (None, ast::float(f64::from_bits(*bits))),
                op => {
                    let rhs = match op {
                        Instruction::Input(s) => source(*s),
                        Instruction::Add(a, b) => {
                            ast::binary(v(a), syn::BinOp::Add(Default::default()), v(b))
                        }
                        Instruction::Sub(a, b) => {
                            ast::binary(v(a), syn::BinOp::Sub(Default::default()), v(b))
                        }
                        Instruction::Mul(a, b) => {
                            ast::binary(v(a), syn::BinOp::Mul(Default::default()), v(b))
                        }
                        Instruction::Neg(a) => ast::neg(v(a)),
                        _ => unreachable!(),
                    };
                    let place = match array {
                        Some(t) => ast::index(ast::var(t), ast::index_literal(temp)),
                        None => ast::var(&format_ident!("t{}", temp)),
                    };
                    temp += 1;
                    let statement = match (array, &place) {
                        (None, syn::Expr::Path(p)) => {
                            let id = p.path.get_ident().expect("a temporary's name").clone();
                            ast::let_stmt(ast::pat_ident(id), rhs)
                        }
                        _ => ast::assign(place.clone(), rhs),
                    };
                    (Some(statement), place)
                }
            };
            instruction.push(statement);
            value.push(expr);
        }
        let declaration = array.map(|t| {
            let count = instruction.iter().flatten().count();
            if lanes {
                syn::parse_quote!(let mut #t = [S::splat(0.0); #count];)
            } else {
                syn::parse_quote!(let mut #t = [0.0f64; #count];)
            }
        });
        Statements { trig, declaration, instruction, value }
    }

    /// The statements of the instructions at `indices`, in that order.
    fn of(&self, indices: &[u32]) -> Vec<syn::Stmt> {
        indices.iter().filter_map(|&i| self.instruction[i as usize].clone()).collect()
    }
}

/// Statements computing a program's instructions; returns the statements and the
/// expression for each instruction's value.
fn body(program: &Program, most_lets: usize) -> (Vec<syn::Stmt>, Vec<syn::Expr>) {
    let Statements { trig, declaration, instruction, value } = Statements::new(program, most_lets);
    let statements =
        trig.into_iter().chain(declaration).chain(instruction.into_iter().flatten()).collect();
    (statements, value)
}

/// As [`body`], with the temporaries in one array `t` (`let mut t = [0.0f64; N];` first).
///
/// For long programs: every `let` opens a lexical scope nested in the one before, and LLVM
/// writes the debug information of nested scopes recursively, so a debug build of a function
/// with some four thousand `let`s overflows rustc's stack (seen with the sprung conveyor's
/// partials). The array is one variable; an optimised build keeps its elements in registers
/// all the same (scalar replacement of aggregates).
fn body_in_array(program: &Program) -> (Vec<syn::Stmt>, Vec<syn::Expr>) {
    let t = ast::ident("t");
    let Statements { trig, declaration, instruction, value } =
        Statements::with_temporaries(program, Some(&t), false);
    let statements =
        trig.into_iter().chain(declaration).chain(instruction.into_iter().flatten()).collect();
    (statements, value)
}

/// The statements of `equations` after its length check.
fn equations_body(program: &Program, most_lets: usize) -> Vec<syn::Stmt> {
    let (mut statements, value) = body(program, most_lets);
    equations_outputs(program, &value, &mut statements);
    statements
}

/// The statements of `equations_lanes`: those of `equations`, generic over the number type
/// `S`, storing through `LaneOutputs` (`out.set_mass_matrix(i, j, v)`), zeros included for the
/// entries of M no output covers (between separate branches of a tree), so that every entry
/// is written.
fn lane_equations_body(program: &Program, n: usize, most_lets: usize) -> Vec<syn::Stmt> {
    use ast::{index_literal, method_call, path};
    let array = temporary_array(program, most_lets);
    let Statements { trig, declaration, instruction, value } =
        Statements::with_temporaries(program, array.as_ref(), true);
    let mut statements: Vec<syn::Stmt> =
        trig.into_iter().chain(declaration).chain(instruction.into_iter().flatten()).collect();
    let set = |name: &str, indices: &[u8], v: &syn::Expr| {
        let mut args: Vec<syn::Expr> = indices.iter().map(|&i| index_literal(i as usize)).collect();
        args.push(v.clone());
        syn::Stmt::Expr(method_call(path(&["out"]), name, args), Some(Default::default()))
    };
    for &(o, n) in &program.outputs {
        let v = &value[n as usize];
        match o {
            Output::MassMatrix(i, j) => {
                statements.push(set("set_mass_matrix", &[i, j], v));
                if i != j {
                    statements.push(set("set_mass_matrix", &[j, i], v));
                }
            }
            Output::Gyroscopic(i) => statements.push(set("set_gyroscopic", &[i], v)),
            Output::GeneralizedForce(i) => statements.push(set("set_generalized_force", &[i], v)),
            _ => panic!("kinematic output in the equations program"),
        }
    }
    let covered: std::collections::BTreeSet<(u8, u8)> = program
        .outputs
        .iter()
        .filter_map(|&(o, _)| match o {
            Output::MassMatrix(i, j) => Some((i.min(j), i.max(j))),
            _ => None,
        })
        .collect();
    let zero = ast::splat(ast::float(0.0));
    for i in 0..n as u8 {
        for j in i..n as u8 {
            if !covered.contains(&(i, j)) {
                statements.push(set("set_mass_matrix", &[i, j], &zero));
                if i != j {
                    statements.push(set("set_mass_matrix", &[j, i], &zero));
                }
            }
        }
    }
    statements
}

/// The equations part of `stage`: the statements of `equations` after its length check but
/// without the `sin_cos_all` call (`stage` makes it before), in a block of their own.
fn stage_equations_block(program: &Program, most_lets: usize) -> syn::Stmt {
    let Statements { declaration, instruction, value, .. } = Statements::new(program, most_lets);
    let mut statements: Vec<syn::Stmt> =
        declaration.into_iter().chain(instruction.into_iter().flatten()).collect();
    equations_outputs(program, &value, &mut statements);
    let block = syn::Block { brace_token: Default::default(), stmts: statements };
    syn::Stmt::Expr(
        syn::Expr::Block(syn::ExprBlock { attrs: Vec::new(), label: None, block }),
        None,
    )
}

/// Appends the assignments of the outputs of the equations `program` (values `value`) to
/// `out` to `statements`.
fn equations_outputs(program: &Program, value: &[syn::Expr], statements: &mut Vec<syn::Stmt>) {
    use ast::{assign, field, index, index2, index_literal, path};
    let out = |name: &str| field(path(&["out"]), name);
    for &(o, n) in &program.outputs {
        let v = &value[n as usize];
        match o {
            Output::MassMatrix(i, j) => {
                let (i, j) = (i as usize, j as usize);
                statements.push(assign(index2(out("mass_matrix"), i, j), v.clone()));
                if i != j {
                    statements.push(assign(index2(out("mass_matrix"), j, i), v.clone()));
                }
            }
            Output::Gyroscopic(i) => statements
                .push(assign(index(out("gyroscopic"), index_literal(i as usize)), v.clone())),
            Output::GeneralizedForce(i) => statements.push(assign(
                index(out("generalized_forces"), index_literal(i as usize)),
                v.clone(),
            )),
            _ => panic!("kinematic output in the equations program"),
        }
    }
}

/// The statements of `equation_partials` after its size check: the partials program
/// (`maglev_cas::equation_partials`), then every output stored into `out`, an
/// `EquationPartials` whose partials were zeroed (M and its partials mirrored).
fn partials_body(program: &Program) -> Vec<syn::Stmt> {
    use ast::{assign, field, index, index2, index_literal, path};
    let (mut statements, value) = body_in_array(program);
    let out = |name: &str| field(path(&["out"]), name);
    let values = |name: &str| field(out("equations"), name);
    let column = |s: Symbol| match s {
        Symbol::Coordinate(k) | Symbol::Rate(k) => k as usize,
        Symbol::Force(p, a) => 3 * p as usize + a as usize,
        other => panic!("a partial by {other}"),
    };
    // Which dM/dY_k the program writes: marked once, before the stores.
    let mut depends: Vec<u8> = program
        .outputs
        .iter()
        .filter_map(|(o, _)| match o {
            Output::MassMatrixPartial(_, _, Symbol::Coordinate(k)) => Some(*k),
            _ => None,
        })
        .collect();
    depends.sort_unstable();
    depends.dedup();
    for k in depends {
        let place = index(out("mass_matrix_depends_on"), index_literal(k as usize));
        statements.push(assign(place, syn::parse_quote!(true)));
    }
    for &(o, n) in &program.outputs {
        let v = value[n as usize].clone();
        let mut symmetric = |base: syn::Expr, i: u8, j: u8| {
            let (i, j) = (i as usize, j as usize);
            statements.push(assign(index2(base.clone(), i, j), v.clone()));
            if i != j {
                statements.push(assign(index2(base, j, i), v.clone()));
            }
        };
        let place = match o {
            Output::MassMatrix(i, j) => {
                symmetric(values("mass_matrix"), i, j);
                continue;
            }
            Output::MassMatrixPartial(i, j, Symbol::Coordinate(k)) => {
                let base = index(out("mass_matrix_by_coordinates"), index_literal(k as usize));
                symmetric(base, i, j);
                continue;
            }
            Output::Gyroscopic(i) => index(values("gyroscopic"), index_literal(i as usize)),
            Output::GeneralizedForce(i) => {
                index(values("generalized_forces"), index_literal(i as usize))
            }
            Output::GyroscopicPartial(i, s @ Symbol::Coordinate(_)) => {
                index2(out("gyroscopic_by_coordinates"), i as usize, column(s))
            }
            Output::GyroscopicPartial(i, s @ Symbol::Rate(_)) => {
                index2(out("gyroscopic_by_rates"), i as usize, column(s))
            }
            Output::GeneralizedForcePartial(i, s @ Symbol::Coordinate(_)) => {
                index2(out("generalized_forces_by_coordinates"), i as usize, column(s))
            }
            Output::GeneralizedForcePartial(i, s @ Symbol::Rate(_)) => {
                index2(out("generalized_forces_by_rates"), i as usize, column(s))
            }
            Output::GeneralizedForcePartial(i, s @ Symbol::Force(..)) => {
                index2(out("generalized_forces_by_forces"), i as usize, column(s))
            }
            other => panic!("unexpected output {other:?} of the partials program"),
        };
        statements.push(assign(place, v));
    }
    statements
}

/// The statements of `point_jacobians` after its size check: the kinematics partials program
/// (`maglev_cas::kinematics_partials`), then every output stored into `out`, whose Jacobians
/// were zeroed.
fn jacobians_body(program: &Program) -> Vec<syn::Stmt> {
    use ast::{assign, field, index, index2, index_literal, path};
    let (mut statements, value) = body_in_array(program);
    for &(o, n) in &program.outputs {
        let (p, a, name, k) = match o {
            Output::PositionPartial(p, a, Symbol::Coordinate(k)) => {
                (p, a, "position_by_coordinates", k)
            }
            Output::VelocityPartial(p, a, Symbol::Coordinate(k)) => {
                (p, a, "velocity_by_coordinates", k)
            }
            Output::VelocityPartial(p, a, Symbol::Rate(k)) => (p, a, "velocity_by_rates", k),
            other => panic!("unexpected output {other:?} of the kinematics partials"),
        };
        let point = index(path(&["out"]), index_literal(p as usize));
        let place = index2(field(point, name), a as usize, k as usize);
        statements.push(assign(place, value[n as usize].clone()));
    }
    statements
}

/// `equation_partials` and `exact_partials` of either trait (`state_type`: `State` or
/// `TreeState`), the body appended by [`partials_body`].
fn partials_fn(state_type: &str, coordinate_count: usize, n_points: usize) -> TokenStream {
    let state_type = format_ident!("{state_type}");
    quote! {
        // A constant output (an entry of M between two prismatic joints) is a parenthesised
        // negative literal.
        #[allow(unused_variables, unused_parens, clippy::all)]
        fn equation_partials(
            &self,
            parameters: &dynamics::InertialParameters,
            state: &dynamics::#state_type,
            forces: &[dynamics::Vector3<f64>],
            g0: f64,
            out: &mut dynamics::EquationPartials,
        ) {
            assert_eq!(forces.len(), #n_points, "one force per point of the geometry");
            assert!(
                state.coordinates.len() == #coordinate_count && state.rates.len() == #coordinate_count,
                "the state of geometry `{}` has {} coordinates",
                self.name(),
                #coordinate_count
            );
            out.check_size(#coordinate_count, #n_points);
            out.zero_partials();
        }

        #[allow(unused_variables, unused_parens, clippy::all)]
        fn point_jacobians(&self, state: &dynamics::#state_type, out: &mut [dynamics::PointJacobian]) {
            assert_eq!(out.len(), #n_points, "one Jacobian per point of the geometry");
            assert!(
                state.coordinates.len() == #coordinate_count && state.rates.len() == #coordinate_count,
                "the state of geometry `{}` has {} coordinates",
                self.name(),
                #coordinate_count
            );
            dynamics::PointJacobian::check_sizes(out, #coordinate_count);
            out.iter_mut().for_each(dynamics::PointJacobian::zero);
        }

        fn exact_partials(&self) -> bool {
            true
        }
    }
}

/// The statements of `point_kinematics` after its length check.
fn kinematics_body(program: &Program, most_lets: usize) -> Vec<syn::Stmt> {
    use ast::{assign, field, index, index_literal, path};
    let (mut statements, value) = body(program, most_lets);
    for &(o, n) in &program.outputs {
        let v = &value[n as usize];
        let (p, k, name) = match o {
            Output::Position(p, k) => (p, k, "position"),
            Output::Velocity(p, k) => (p, k, "velocity"),
            _ => panic!("dynamic output in the kinematics program"),
        };
        let point = index(path(&["out"]), index_literal(p as usize));
        statements.push(assign(index(field(point, name), index_literal(k as usize)), v.clone()));
    }
    statements
}

fn equations_fn(n_points: usize) -> TokenStream {
    quote! {
        #[allow(unused_variables, clippy::all)]
        fn equations(
            &self,
            parameters: &dynamics::InertialParameters,
            state: &dynamics::State,
            forces: &[dynamics::Vector3<f64>],
            g0: f64,
            out: &mut dynamics::Equations,
        ) {
            assert_eq!(forces.len(), #n_points, "one force per point of the geometry");
        }
    }
}

/// `equations_lanes` (its statements appended after parsing, [`lane_equations_body`]), an
/// inherent function of the generated type.
fn lane_equations_fn() -> TokenStream {
    quote! {
        /// M, k and g of paper eq. 2 for `S::WIDTH` states at once, one in each lane of `S`
        /// (`f64`, or `dynamics::Batch`, two or four lanes): the operations of `equations`, in the
        /// same order, generic over the number type, so every lane equals `equations` of its
        /// state bit for bit. `state` gives Y, Yd and the force on each point \[N\] in the
        /// axes of its body (a `dynamics::LaneState`, or the rows of a batch); `parameters`
        /// and `g0` \[m/s^2\] are the same for all lanes.
        // A constant is a splat literal, in parentheses where negative.
        #[allow(unused_variables, unused_parens, clippy::all)]
        #[inline(always)]
        pub fn equations_lanes<S: dynamics::Lanes>(
            parameters: &dynamics::InertialParameters,
            state: &impl dynamics::LaneInputs<S>,
            g0: f64,
            out: &mut impl dynamics::LaneOutputs<S>,
        ) {
        }
    }
}

/// `equations_batch` of the engine trait on `equations_lanes`.
fn equations_batch_fn(coordinate_count: usize, n_points: usize) -> TokenStream {
    quote! {
        fn equations_batch(
            &self,
            parameters: &dynamics::InertialParameters,
            states: (&[f64], &[f64]),
            forces: Option<&[f64]>,
            g0: f64,
            out: &mut dynamics::EquationBatch,
        ) {
            dynamics::equations_by_lanes::<#coordinate_count>(
                self, parameters, states, forces, #n_points, g0, out,
            );
        }
    }
}

/// The generated type's `LaneKernel`, which the batch API runs.
fn lane_kernel_impl(ty: &Ident, coordinate_count: usize) -> TokenStream {
    quote! {
        impl dynamics::LaneKernel<#coordinate_count> for #ty {
            fn lane_equations(
                &self,
                parameters: &dynamics::InertialParameters,
                state: &impl dynamics::LaneInputs<dynamics::Batch>,
                g0: f64,
                out: &mut impl dynamics::LaneOutputs<dynamics::Batch>,
            ) {
                Self::equations_lanes(parameters, state, g0, out)
            }
        }
    }
}

fn kinematics_fn(n_points: usize) -> TokenStream {
    quote! {
        #[allow(unused_variables, clippy::all)]
        fn point_kinematics(&self, state: &dynamics::State, out: &mut [dynamics::PointKinematics]) {
            assert_eq!(out.len(), #n_points, "one output per point of the geometry");
        }
    }
}

/// `selected_point_kinematics`: a first loop over the chosen points finds each point's class
/// of coincident points (panicking on an index out of range) and records the first output
/// of each chosen class; then the instructions shared by two or more classes; then for each
/// chosen class, in a block of its own, only the instructions that class alone needs (see
/// [`Program::split_by_point`]), written to the class's first output; if a class was chosen
/// more than once (a repeated or coincident point), a last loop copies its first output.
///
/// The blocks are `if`s outside any loop on purpose. As `match` arms inside the loop over the
/// points, they depend only on values computed before the loop, and LLVM hoists all of them
/// out of it (floating-point arithmetic may be executed speculatively), which computes every
/// point again (measured: 587 instructions per call for the 4 conveyor magnets against 623
/// for all 12 points; 509 with this layout).
///
/// Each value is computed by the same operations on the same operands as in
/// `point_kinematics`, so both give the same bits.
///
/// For a tree (`tree_coordinates`: its number of coordinates), the state is a
/// `dynamics::TreeState`, whose size is checked.
fn selected_kinematics_fn(
    program: &Program,
    split: &PointSplit,
    n_points: usize,
    tree_coordinates: Option<usize>,
    most_lets: usize,
) -> TokenStream {
    let tree = tree_coordinates.is_some();
    use ast::index_literal;
    let statements = Statements::new(program, most_lets);
    let trig = &statements.trig;
    let declaration = &statements.declaration;
    let prefix = statements.of(&split.prefix);
    let n_classes = split.arms.len();
    let patterns: Vec<TokenStream> = split
        .arms
        .iter()
        .map(|arm| {
            let points = arm.points.iter().map(|&p| index_literal(p as usize));
            quote!(#(#points)|*)
        })
        .collect();
    let class_index: Vec<syn::Expr> = (0..n_classes).map(index_literal).collect();
    let classes = class_blocks(split, &statements, "first", "out", "kinematics");
    // A tree's constant output may be a parenthesised negative literal.
    let allow = if tree {
        quote!(#[allow(unused_variables, unused_parens, clippy::all)])
    } else {
        quote!(#[allow(unused_variables, clippy::all)])
    };
    let state = if tree { quote!(dynamics::TreeState) } else { quote!(dynamics::State) };
    // A tree's state is of dynamic size: checked as in its `point_kinematics`.
    let state_check = if let Some(n) = tree_coordinates {
        quote! {
            assert!(
                state.coordinates.len() == #n && state.rates.len() == #n,
                "the state of geometry `{}` has {} coordinates",
                Self::GEOMETRY_NAME,
                #n
            );
        }
    } else {
        quote!()
    };
    quote! {
        #allow
        fn selected_point_kinematics(
            &self,
            state: &#state,
            points: &[usize],
            out: &mut [dynamics::PointKinematics],
        ) {
            assert_eq!(points.len(), out.len(), "one output per selected point");
            #state_check
            let mut first = [usize::MAX; #n_classes];
            let mut repeated = false;
            for (j, &point) in points.iter().enumerate() {
                let class = match point {
                    #(#patterns => #class_index,)*
                    p => panic!("point index {} out of range: the geometry has {} points", p, #n_points),
                };
                if first[class] == usize::MAX {
                    first[class] = j;
                } else {
                    repeated = true;
                }
            }
            #trig
            #declaration
            #(#prefix)*
            #(#classes)*
            if repeated {
                for j in 0..points.len() {
                    let class = match points[j] {
                        #(#patterns => #class_index,)*
                        _ => unreachable!(),
                    };
                    out[j] = out[first[class]];
                }
            }
        }
    }
}

/// One block per class of coincident points, computing the class's arm of the kinematics
/// program if its slot (`slots[c]`, an array or slice of output indices) is not
/// `usize::MAX`, and writing its position and velocity to `out[slots[c]]` through a binding
/// named `binding`.
fn class_blocks(
    split: &PointSplit,
    statements: &Statements,
    slots: &str,
    out: &str,
    binding: &str,
) -> Vec<TokenStream> {
    use ast::{assign, field, index, index_literal};
    let (slots, out, binding) = (ast::ident(slots), ast::ident(out), ast::ident(binding));
    split
        .arms
        .iter()
        .enumerate()
        .map(|(c, arm)| {
            let c = index_literal(c);
            let temporaries = statements.of(&arm.instructions);
            let outputs = arm.outputs.iter().enumerate().map(|(slot, &n)| {
                let (output, k) =
                    if slot < 3 { ("position", slot) } else { ("velocity", slot - 3) };
                let place = index(field(ast::var(&binding), output), index_literal(k));
                assign(place, statements.value[n as usize].clone())
            });
            quote! {
                if #slots[#c] != usize::MAX {
                    #(#temporaries)*
                    let #binding = &mut #out[#slots[#c]];
                    #(#outputs)*
                }
            }
        })
        .collect()
}

/// `point_classes`, an inherent function of the generated type: the class of coincident
/// points of each point (the index of its arm in [`Program::split_by_point`]), in a `static`
/// so that every selection of `select_points` refers to the same slice.
fn point_classes_fn(split: &PointSplit, n_points: usize) -> TokenStream {
    let mut class = vec![0u16; n_points];
    for (c, arm) in split.arms.iter().enumerate() {
        for &p in &arm.points {
            class[p as usize] = c as u16;
        }
    }
    let class = class.into_iter().map(Literal::u16_unsuffixed);
    quote! {
        /// The class of coincident points (points at the same body position) of each point:
        /// what the selections of `select_points` are grouped by.
        fn point_classes() -> &'static [u16] {
            static CLASSES: [u16; #n_points] = [#(#class),*];
            &CLASSES
        }
    }
}

/// `select_points`: the selection grouped by [`point_classes_fn`]'s classes.
fn select_points_fn() -> TokenStream {
    quote! {
        fn select_points(&self, points: &[usize]) -> dynamics::PointSelection {
            dynamics::PointSelection::with_classes(points, Self::point_classes())
        }
    }
}

/// `stage`, up to the callback: if the selection was grouped by this engine's classes, the
/// `sin_cos_all` call of both programs (the union of their angles), then in a block the
/// kinematics prefix and the blocks of the classes with a slot (as in
/// `selected_point_kinematics`, with the slots recorded by the selection), the copies of
/// the other entries, and the callback. [`stage_equations_block`] and `true` are appended
/// after parsing. A selection of another engine goes through `selected_point_kinematics`,
/// the callback and `equations`.
///
/// The kinematics and the equations are the same statements, in the same order, as in
/// `selected_point_kinematics` and `equations`, so they give the same bits; each program's
/// temporaries are in a block of their own (both programs name them `t0`, `t1`, ...).
fn stage_fn(
    programs: &VehiclePrograms,
    split: &PointSplit,
    n_points: usize,
    most_lets: usize,
) -> TokenStream {
    let statements = Statements::new(&programs.kinematics, most_lets);
    let trig = trig_statement(&[&programs.kinematics, &programs.equations]);
    let declaration = &statements.declaration;
    let prefix = statements.of(&split.prefix);
    let classes = class_blocks(split, &statements, "slots", "kinematics", "point");
    let n_classes = split.arms.len();
    quote! {
        #[allow(unused_variables, clippy::all)]
        fn stage(
            &self,
            parameters: &dynamics::InertialParameters,
            state: &dynamics::State,
            selection: &dynamics::PointSelection,
            kinematics: &mut [dynamics::PointKinematics],
            forces: &mut [dynamics::Vector3<f64>],
            apply_forces: &mut dynamics::ApplyForces<'_>,
            g0: f64,
            out: &mut dynamics::Equations,
        ) -> bool {
            let Some(slots) = selection.class_slots(Self::point_classes()) else {
                self.selected_point_kinematics(state, selection.points(), kinematics);
                if !apply_forces(kinematics, forces) {
                    return false;
                }
                self.equations(parameters, state, forces, g0, out);
                return true;
            };
            // An array, so that indexing it needs no bounds checks.
            let slots: &[usize; #n_classes] = slots.try_into().expect("one slot per class");
            assert_eq!(kinematics.len(), selection.len(), "one output per selected point");
            assert_eq!(forces.len(), #n_points, "one force per point of the geometry");
            #trig
            {
                #declaration
                #(#prefix)*
                #(#classes)*
            }
            for &(j, i) in selection.copies() {
                kinematics[j] = kinematics[i];
            }
            if !apply_forces(kinematics, forces) {
                return false;
            }
        }
    }
}

/// Appends `statements` to the body of method `name` of the trait impl in `file`.
fn extend_method(file: &mut syn::File, name: &str, statements: Vec<syn::Stmt>) {
    for item in &mut file.items {
        if let syn::Item::Impl(imp) = item {
            for member in &mut imp.items {
                if let syn::ImplItem::Fn(f) = member {
                    if f.sig.ident == name {
                        f.block.stmts.extend(statements);
                        return;
                    }
                }
            }
        }
    }
    panic!("method {name} not in the emitted module");
}

/// Emits the Rust module for a geometry's programs, formatted: a type implementing
/// `maglev_dynamics::VehicleDynamics` for a single rigid body, or
/// `maglev_dynamics::MultibodyDynamics` for a tree of bodies, which converts into a
/// `maglev_dynamics::DynamicsEngine` either way.
pub fn emit(
    geometry: &Geometry,
    programs: &VehiclePrograms,
    options: &EmitOptions,
) -> Result<String, EmitError> {
    let ty = syn::parse_str::<Ident>(&options.type_name)
        .map_err(|e| EmitError(format!("type name `{}`: {e}", options.type_name)))?;
    let krate = syn::parse_str::<syn::Path>(&options.dynamics_crate)
        .map_err(|e| EmitError(format!("crate path `{}`: {e}", options.dynamics_crate)))?;
    if geometry.is_multibody() {
        emit_tree(geometry, programs, &ty, &krate, options)
    } else {
        emit_rigid(geometry, programs, &ty, &krate, options)
    }
}

/// What both kinds of generated vehicle have besides their trait: `Default`, and the
/// conversion into the engine the simulation takes (`constructor`: `rigid` or `tree`).
fn default_and_engine(ty: &Ident, constructor: &str) -> TokenStream {
    let constructor = format_ident!("{constructor}");
    quote! {
        impl Default for #ty {
            fn default() -> Self {
                Self::new()
            }
        }

        /// The generated vehicle as the simulation takes any engine.
        impl From<#ty> for dynamics::DynamicsEngine {
            fn from(vehicle: #ty) -> Self {
                dynamics::DynamicsEngine::#constructor(vehicle)
            }
        }
    }
}

/// [`emit`] of a single rigid body.
fn emit_rigid(
    geometry: &Geometry,
    programs: &VehiclePrograms,
    ty: &Ident,
    krate: &syn::Path,
    options: &EmitOptions,
) -> Result<String, EmitError> {
    let n = geometry.points().len();
    let lets = options.most_let_temporaries;
    let name = geometry.name();
    let small_angle = geometry.options().small_angle;
    let points = point_literals(geometry);
    let equations = equations_fn(n);
    let kinematics = kinematics_fn(n);
    let split = programs.kinematics.split_by_point(n);
    let selected_kinematics = selected_kinematics_fn(&programs.kinematics, &split, n, None, lets);
    let point_classes = point_classes_fn(&split, n);
    let select_points = select_points_fn();
    let stage = stage_fn(programs, &split, n, lets);
    let partials_program =
        options.partials.then(|| maglev_cas::equation_partials(&programs.equations, 6, n));
    let partials = partials_program.as_ref().map(|_| partials_fn("State", 6, n));
    let lanes = options.batch.then(lane_equations_fn);
    let batch = options.batch.then(|| equations_batch_fn(6, n));
    let kernel = options.batch.then(|| lane_kernel_impl(ty, 6));
    let common = default_and_engine(ty, "rigid");
    let counts = programs.equations.counts();
    let doc = format!(
        " Dynamics of geometry `{name}` ({n} points{}), generated by maglev-codegen: \
         M, k, g of paper eq. 2 in {} operations and {} sin/cos evaluations.",
        if small_angle { ", small-angle approximation" } else { "" },
        counts.operations(),
        counts.trig
    );
    let tokens = quote! {
        // @generated by maglev-codegen. Do not edit: change the geometry file and rebuild.
        use #krate as dynamics;

        #[doc = #doc]
        #[derive(Debug, Clone)]
        pub struct #ty {
            points: Vec<dynamics::Point>,
        }

        impl #ty {
            /// Name of the geometry this code was generated from.
            pub const GEOMETRY_NAME: &'static str = #name;
            /// Whether the small-angle approximation (paper III.A) was applied.
            pub const SMALL_ANGLE: bool = #small_angle;

            /// The vehicle with the points of its geometry file.
            pub fn new() -> Self {
                #ty { points: vec![#(#points),*] }
            }

            /// True if `geometry` is the one this code was generated from: same name, same
            /// points (names, kinds, exact positions) and options. Mass and inertia are
            /// run-time inputs and may differ.
            pub fn was_generated_from(geometry: &dynamics::Geometry) -> bool {
                geometry.name() == Self::GEOMETRY_NAME
                    && geometry.options().small_angle == Self::SMALL_ANGLE
                    && geometry.points() == Self::new().points
            }

            #point_classes

            #lanes
        }

        #common

        #kernel

        impl dynamics::VehicleDynamics for #ty {
            fn name(&self) -> &str {
                Self::GEOMETRY_NAME
            }

            fn points(&self) -> &[dynamics::Point] {
                &self.points
            }

            #equations

            #kinematics

            #selected_kinematics

            #select_points

            #stage

            #partials

            #batch
        }
    };
    let mut file: syn::File = syn::parse2(tokens).map_err(|e| EmitError(e.to_string()))?;
    extend_method(&mut file, "equations", equations_body(&programs.equations, lets));
    if options.batch {
        let body = lane_equations_body(&programs.equations, 6, lets);
        extend_method(&mut file, "equations_lanes", body);
    }
    extend_method(&mut file, "point_kinematics", kinematics_body(&programs.kinematics, lets));
    if let Some(program) = &partials_program {
        extend_method(&mut file, "equation_partials", partials_body(program));
        let jacobians = maglev_cas::kinematics_partials(&programs.kinematics, 6);
        extend_method(&mut file, "point_jacobians", jacobians_body(&jacobians));
    }
    let done = syn::Expr::Lit(syn::ExprLit {
        attrs: Vec::new(),
        lit: syn::Lit::Bool(syn::LitBool::new(true, Span::call_site())),
    });
    extend_method(
        &mut file,
        "stage",
        vec![stage_equations_block(&programs.equations, lets), syn::Stmt::Expr(done, None)],
    );
    Ok(prettyplease::unparse(&file))
}

/// The `dynamics::Point` literals of a geometry's points.
fn point_literals(geometry: &Geometry) -> Vec<TokenStream> {
    geometry
        .points()
        .iter()
        .map(|p| {
            let pname = &p.name;
            let kind = format_ident!(
                "{}",
                match p.kind {
                    maglev_geometry::PointKind::SupportMagnet => "SupportMagnet",
                    maglev_geometry::PointKind::Motor => "Motor",
                    maglev_geometry::PointKind::LightBarrier => "LightBarrier",
                    maglev_geometry::PointKind::Sensor => "Sensor",
                }
            );
            let [x, y, z] = p.position.map(float);
            quote! {
                dynamics::Point { name: #pname.to_string(), kind: dynamics::PointKind::#kind, position: [#x, #y, #z] }
            }
        })
        .collect()
}

/// The `dynamics::Body` literals of a tree's bodies (their numbers are folded into the
/// generated code, so `was_generated_from` compares them).
fn body_literals(geometry: &Geometry) -> Vec<TokenStream> {
    geometry
        .bodies()
        .iter()
        .map(|b| {
            let name = &b.name;
            let parent = b.parent;
            let kind = format_ident!(
                "{}",
                match b.joint.kind {
                    maglev_geometry::JointKind::Revolute => "Revolute",
                    maglev_geometry::JointKind::Prismatic => "Prismatic",
                    maglev_geometry::JointKind::Fixed => "Fixed",
                }
            );
            let vector = |v: [f64; 3]| {
                let [x, y, z] = v.map(float);
                quote!([#x, #y, #z])
            };
            let (axis, position) = (vector(b.joint.axis), vector(b.joint.position));
            let (stiffness, damping, rest) =
                (float(b.joint.stiffness), float(b.joint.damping), float(b.joint.rest));
            let (mass, center) = (float(b.mass), vector(b.center_of_mass));
            let inertia = b.inertia.map(vector);
            quote! {
                dynamics::Body {
                    name: #name.to_string(),
                    parent: #parent,
                    joint: dynamics::Joint {
                        kind: dynamics::JointKind::#kind,
                        axis: #axis,
                        position: #position,
                        stiffness: #stiffness,
                        damping: #damping,
                        rest: #rest,
                    },
                    mass: #mass,
                    center_of_mass: #center,
                    inertia: [#(#inertia),*],
                }
            }
        })
        .collect()
}

/// [`emit`] of a tree of bodies.
fn emit_tree(
    geometry: &Geometry,
    programs: &VehiclePrograms,
    ty: &Ident,
    krate: &syn::Path,
    options: &EmitOptions,
) -> Result<String, EmitError> {
    let coordinate_count = geometry.coordinate_count();
    let lets = options.most_let_temporaries;
    let common = default_and_engine(ty, "tree");
    let n_points = geometry.points().len();
    let name = geometry.name();
    let small_angle = geometry.options().small_angle;
    let points = point_literals(geometry);
    let bodies = body_literals(geometry);
    let point_bodies: Vec<usize> = (0..n_points).map(|p| geometry.point_body(p)).collect();
    let split = programs.kinematics.split_by_point(n_points);
    let selected_kinematics = selected_kinematics_fn(
        &programs.kinematics,
        &split,
        n_points,
        Some(coordinate_count),
        lets,
    );
    let partials_program = options
        .partials
        .then(|| maglev_cas::equation_partials(&programs.equations, coordinate_count, n_points));
    let partials =
        partials_program.as_ref().map(|_| partials_fn("TreeState", coordinate_count, n_points));
    let lanes = options.batch.then(lane_equations_fn);
    let batch = options.batch.then(|| equations_batch_fn(coordinate_count, n_points));
    let kernel = options.batch.then(|| lane_kernel_impl(ty, coordinate_count));
    let counts = programs.equations.counts();
    let doc = format!(
        " Dynamics of the tree `{name}` ({} bodies, {coordinate_count} coordinates, {n_points} \
         points{}), generated by maglev-codegen: M, k, g of paper eq. 2 in {} operations and \
         {} sin/cos evaluations.",
        geometry.bodies().len() + 1,
        if small_angle { ", small-angle approximation" } else { "" },
        counts.operations(),
        counts.trig
    );
    let tokens = quote! {
        // @generated by maglev-codegen. Do not edit: change the geometry file and rebuild.
        use #krate as dynamics;

        #[doc = #doc]
        #[derive(Debug, Clone)]
        pub struct #ty {
            points: Vec<dynamics::Point>,
            point_bodies: Vec<usize>,
        }

        impl #ty {
            /// Name of the geometry this code was generated from.
            pub const GEOMETRY_NAME: &'static str = #name;
            /// Whether the small-angle approximation (paper III.A) was applied.
            pub const SMALL_ANGLE: bool = #small_angle;
            /// Number of coordinates, 6 + the joints'.
            pub const COORDINATE_COUNT: usize = #coordinate_count;

            /// The vehicle with the points of its geometry file.
            pub fn new() -> Self {
                #ty { points: vec![#(#points),*], point_bodies: vec![#(#point_bodies),*] }
            }

            /// The bodies of the geometry file, whose numbers the code has folded in.
            pub fn bodies() -> Vec<dynamics::Body> {
                vec![#(#bodies),*]
            }

            /// True if `geometry` is the one this code was generated from: same name, points,
            /// bodies (every number exact) and options. The vehicle's mass and inertia are
            /// run-time inputs and may differ.
            pub fn was_generated_from(geometry: &dynamics::Geometry) -> bool {
                let vehicle = Self::new();
                geometry.name() == Self::GEOMETRY_NAME
                    && geometry.options().small_angle == Self::SMALL_ANGLE
                    && geometry.points() == vehicle.points
                    && (0..geometry.points().len()).map(|p| geometry.point_body(p)).eq(vehicle.point_bodies.iter().copied())
                    && geometry.bodies() == Self::bodies()
            }

            #lanes
        }

        #common

        #kernel

        impl dynamics::MultibodyDynamics for #ty {
            fn name(&self) -> &str {
                Self::GEOMETRY_NAME
            }

            fn points(&self) -> &[dynamics::Point] {
                &self.points
            }

            fn point_bodies(&self) -> &[usize] {
                &self.point_bodies
            }

            fn coordinate_count(&self) -> usize {
                Self::COORDINATE_COUNT
            }

            // A constant output (a mass-matrix entry between two prismatic joints) is a
            // parenthesised negative literal.
            #[allow(unused_variables, unused_parens, clippy::all)]
            fn equations(
                &self,
                parameters: &dynamics::InertialParameters,
                state: &dynamics::TreeState,
                forces: &[dynamics::Vector3<f64>],
                g0: f64,
                out: &mut dynamics::TreeEquations,
            ) {
                assert_eq!(forces.len(), #n_points, "one force per point of the geometry");
                assert!(
                    state.coordinates.len() == #coordinate_count
                        && state.rates.len() == #coordinate_count
                        && out.mass_matrix.shape() == (#coordinate_count, #coordinate_count)
                        && out.gyroscopic.len() == #coordinate_count
                        && out.generalized_forces.len() == #coordinate_count,
                    "the state and the equations of geometry `{}` have {} coordinates",
                    Self::GEOMETRY_NAME,
                    #coordinate_count
                );
            }

            // A constant output (a mass-matrix entry between two prismatic joints) is a
            // parenthesised negative literal.
            #[allow(unused_variables, unused_parens, clippy::all)]
            fn point_kinematics(&self, state: &dynamics::TreeState, out: &mut [dynamics::PointKinematics]) {
                assert_eq!(out.len(), #n_points, "one output per point of the geometry");
                assert!(
                    state.coordinates.len() == #coordinate_count && state.rates.len() == #coordinate_count,
                    "the state of geometry `{}` has {} coordinates",
                    Self::GEOMETRY_NAME,
                    #coordinate_count
                );
            }

            #selected_kinematics

            #partials

            #batch
        }
    };
    let mut file: syn::File = syn::parse2(tokens).map_err(|e| EmitError(e.to_string()))?;
    extend_method(&mut file, "equations", equations_body(&programs.equations, lets));
    if options.batch {
        let body = lane_equations_body(&programs.equations, coordinate_count, lets);
        extend_method(&mut file, "equations_lanes", body);
    }
    extend_method(&mut file, "point_kinematics", kinematics_body(&programs.kinematics, lets));
    if let Some(program) = &partials_program {
        extend_method(&mut file, "equation_partials", partials_body(program));
        let jacobians = maglev_cas::kinematics_partials(&programs.kinematics, coordinate_count);
        extend_method(&mut file, "point_jacobians", jacobians_body(&jacobians));
    }
    Ok(prettyplease::unparse(&file))
}

//! Emission: a vehicle's straight-line programs as a Rust module implementing
//! `maglev_dynamics::VehicleDynamics`.
//!
//! Tokens are built with `quote`, parsed back with `syn` (so that malformed code is caught
//! here, not in a user's build) and formatted with `prettyplease`.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use crate::expr::Symbol;
use crate::generate::VehiclePrograms;
use crate::geometry::Geometry;
use crate::program::{Instruction, Output, Program};

const ANGLES: [&str; 6] = ["x", "y", "z", "alpha", "beta", "gamma"];

/// Options of the emitted module.
#[derive(Clone, Debug)]
pub struct EmitOptions {
    /// Name of the generated type, e.g. `Conveyor`.
    pub type_name: String,
    /// Path of the `maglev-dynamics` crate as seen from the generated code
    /// (`::maglev_dynamics` for another crate).
    pub dynamics_crate: String,
}

impl Default for EmitOptions {
    fn default() -> Self {
        EmitOptions { type_name: "Vehicle".into(), dynamics_crate: "::maglev_dynamics".into() }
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

fn input_name(s: Symbol) -> Ident {
    let name = match s {
        Symbol::Sin(i) => format!("sin_{}", ANGLES[i as usize]),
        Symbol::Cos(i) => format!("cos_{}", ANGLES[i as usize]),
        Symbol::Coordinate(i) => ANGLES[i as usize].to_string(),
        Symbol::Rate(i) => format!("{}_rate", ANGLES[i as usize]),
        Symbol::Acceleration(i) => format!("{}_acceleration", ANGLES[i as usize]),
        Symbol::Mass => "mass".into(),
        Symbol::FirstMoment(i) => format!("h{}", i + 1),
        Symbol::Inertia(k) => ["i_xx", "i_yy", "i_zz", "i_xy", "i_xz", "i_yz"][k as usize].into(),
        Symbol::Force(p, a) => format!("force_{}_{}", p, a + 1),
        Symbol::Gravity => "g0".into(),
        Symbol::Aux(n) => format!("aux{n}"),
    };
    Ident::new(&name, Span::call_site())
}

fn input_source(s: Symbol) -> TokenStream {
    match s {
        Symbol::Coordinate(i) => {
            let i = i as usize;
            quote!(state.coordinates[#i])
        }
        Symbol::Rate(i) => {
            let i = i as usize;
            quote!(state.rates[#i])
        }
        Symbol::Mass => quote!(parameters.mass),
        Symbol::FirstMoment(i) => {
            let i = i as usize;
            quote!(parameters.first_moment[#i])
        }
        Symbol::Inertia(k) => {
            let (i, j) = [(0usize, 0usize), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)][k as usize];
            quote!(parameters.inertia[(#i, #j)])
        }
        Symbol::Force(p, a) => {
            let (p, a) = (p as usize, a as usize);
            quote!(forces[#p][#a])
        }
        Symbol::Gravity => quote!(g0),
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

/// Statements computing a program's instructions; returns the statements and a function
/// giving the token expression for any instruction's value.
fn body(program: &Program) -> (Vec<TokenStream>, Vec<TokenStream>) {
    let mut statements = Vec::new();
    let mut value: Vec<TokenStream> = Vec::with_capacity(program.instructions.len());
    // sin and cos of all angles come from one sin_cos_all call.
    let has = |s: Symbol| program.instructions.contains(&Instruction::Input(s));
    let (mut patterns, mut angles) = (Vec::new(), Vec::new());
    for q in 0..6u8 {
        let (sin, cos) = (Symbol::Sin(q), Symbol::Cos(q));
        if !has(sin) && !has(cos) {
            continue;
        }
        let name = |s: Symbol| if has(s) { input_name(s) } else { format_ident!("_") };
        let (s, c) = (name(sin), name(cos));
        let angle = q as usize;
        patterns.push(quote!((#s, #c)));
        angles.push(quote!(state.coordinates[#angle]));
    }
    if !angles.is_empty() {
        statements
            .push(quote!(let [#(#patterns),*] = dynamics::trig::sin_cos_all([#(#angles),*]);));
    }
    let mut temp = 0usize;
    for ins in &program.instructions {
        let v = |n: &u32| value[*n as usize].clone();
        let tokens = match ins {
            Instruction::Input(s @ (Symbol::Sin(_) | Symbol::Cos(_))) => {
                let id = input_name(*s);
                quote!(#id)
            }
            Instruction::Input(s) => {
                let id = input_name(*s);
                let src = input_source(*s);
                statements.push(quote!(let #id = #src;));
                quote!(#id)
            }
            Instruction::Constant(bits) => float(f64::from_bits(*bits)),
            op => {
                let rhs = match op {
                    Instruction::Add(a, b) => {
                        let (a, b) = (v(a), v(b));
                        quote!(#a + #b)
                    }
                    Instruction::Sub(a, b) => {
                        let (a, b) = (v(a), v(b));
                        quote!(#a - #b)
                    }
                    Instruction::Mul(a, b) => {
                        let (a, b) = (v(a), v(b));
                        quote!(#a * #b)
                    }
                    Instruction::Neg(a) => {
                        let a = v(a);
                        quote!(-#a)
                    }
                    _ => unreachable!(),
                };
                let id = format_ident!("t{}", temp);
                temp += 1;
                statements.push(quote!(let #id = #rhs;));
                quote!(#id)
            }
        };
        value.push(tokens);
    }
    (statements, value)
}

fn equations_fn(program: &Program, n_points: usize) -> TokenStream {
    let (mut statements, value) = body(program);
    for &(out, n) in &program.outputs {
        let v = &value[n as usize];
        statements.push(match out {
            Output::MassMatrix(i, j) => {
                let (i, j) = (i as usize, j as usize);
                if i == j {
                    quote!(out.mass_matrix[(#i, #j)] = #v;)
                } else {
                    quote!(out.mass_matrix[(#i, #j)] = #v; out.mass_matrix[(#j, #i)] = #v;)
                }
            }
            Output::Gyroscopic(i) => {
                let i = i as usize;
                quote!(out.gyroscopic[#i] = #v;)
            }
            Output::GeneralizedForce(i) => {
                let i = i as usize;
                quote!(out.generalized_forces[#i] = #v;)
            }
            _ => panic!("kinematic output in the equations program"),
        });
    }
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
            #(#statements)*
        }
    }
}

fn kinematics_fn(program: &Program, n_points: usize) -> TokenStream {
    let (mut statements, value) = body(program);
    for &(out, n) in &program.outputs {
        let v = &value[n as usize];
        statements.push(match out {
            Output::Position(p, k) => {
                let (p, k) = (p as usize, k as usize);
                quote!(out[#p].position[#k] = #v;)
            }
            Output::Velocity(p, k) => {
                let (p, k) = (p as usize, k as usize);
                quote!(out[#p].velocity[#k] = #v;)
            }
            _ => panic!("dynamic output in the kinematics program"),
        });
    }
    quote! {
        #[allow(unused_variables, clippy::all)]
        fn point_kinematics(&self, state: &dynamics::State, out: &mut [dynamics::PointKinematics]) {
            assert_eq!(out.len(), #n_points, "one output per point of the geometry");
            #(#statements)*
        }
    }
}

/// Emits the Rust module for a geometry's programs, formatted.
pub fn emit(
    geometry: &Geometry,
    programs: &VehiclePrograms,
    options: &EmitOptions,
) -> Result<String, EmitError> {
    let ty = syn::parse_str::<Ident>(&options.type_name)
        .map_err(|e| EmitError(format!("type name `{}`: {e}", options.type_name)))?;
    let krate = syn::parse_str::<syn::Path>(&options.dynamics_crate)
        .map_err(|e| EmitError(format!("crate path `{}`: {e}", options.dynamics_crate)))?;
    let n = geometry.points.len();
    let name = &geometry.name;
    let small_angle = geometry.options.small_angle;
    let points = geometry.points.iter().map(|p| {
        let pname = &p.name;
        let kind = format_ident!(
            "{}",
            match p.kind {
                crate::geometry::PointKind::SupportMagnet => "SupportMagnet",
                crate::geometry::PointKind::Motor => "Motor",
                crate::geometry::PointKind::LightBarrier => "LightBarrier",
                crate::geometry::PointKind::Sensor => "Sensor",
            }
        );
        let [x, y, z] = p.position.map(float);
        quote! {
            dynamics::Point { name: #pname.to_string(), kind: dynamics::PointKind::#kind, position: [#x, #y, #z] }
        }
    });
    let equations = equations_fn(&programs.equations, n);
    let kinematics = kinematics_fn(&programs.kinematics, n);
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
                geometry.name == Self::GEOMETRY_NAME
                    && geometry.options.small_angle == Self::SMALL_ANGLE
                    && geometry.points == Self::new().points
            }
        }

        impl Default for #ty {
            fn default() -> Self {
                Self::new()
            }
        }

        impl dynamics::VehicleDynamics for #ty {
            fn name(&self) -> &str {
                Self::GEOMETRY_NAME
            }

            fn points(&self) -> &[dynamics::Point] {
                &self.points
            }

            #equations

            #kinematics
        }
    };
    let file: syn::File = syn::parse2(tokens).map_err(|e| EmitError(e.to_string()))?;
    Ok(prettyplease::unparse(&file))
}

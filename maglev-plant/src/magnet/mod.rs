//! Support magnets: the force and flux-linkage models that feed the voltage equation (paper
//! eq. 3) and the equations of motion.
//!
//! A model maps (current linkage theta \[A\], air gap delta \[m\], lateral offset eps \[m\]) to the
//! lift force F \[N\] (positive: attracts the vehicle toward the rail, i.e. along body axis 3),
//! the guidance force \[N\] (along body axis 2, restoring: opposite in sign to eps), the flux
//! linkage psi \[Wb\] and the partial derivatives needed by eq. 3 and by the controller design.
//!
//! Models:
//! - [`TableMagnet`]: the hybrid-excited support magnet (paper section III.B.1) from
//!   look-up tables F(theta, delta), psi(theta, delta) ([`MagnetTable`]: JSON table
//!   files, CSV grids from FE tools, or generated from the magnetic equivalent circuit of
//!   [`CircuitParameters`]), bicubic spline interpolation (C2, derivatives of the interpolant), linear
//!   guidance law; [`default_table`] tabulates the default circuit.
//! - [`Electromagnet`]: the analytic electromagnet of paper eqs. 5, 6
//!   (section III.B.2), for the curve ride.

mod bicubic;
use maglev_geometry::Num;

mod circuit;
mod electromagnet;
mod errors;
mod table;

pub use circuit::{BhCurve, CircuitParameters, CircuitSolution, MU0};
pub use electromagnet::Electromagnet;
pub use errors::{MagnetErrors, ScaledMagnet};
pub use table::{
    CsvTableHeader, MagnetTable, MagnetTableFormat, OutOfRangePolicy, TableError, TableGrid,
    TableInfo, TableMagnet, MAX_GRID_NODES, TABLE_FORMAT,
};

/// The look-up table of the default hybrid magnet: the magnetic equivalent circuit with the
/// defaults of the default design ([`CircuitParameters::default`]) on the default grid
/// ([`TableGrid::default`]: theta in \[-4000, 6000\] A step 100, delta in \[0.5, 6.0\] mm step
/// 0.1 mm), out-of-range policy "clamp" (the amplifier's +-8 A = +-4800 A reaches beyond the
/// grid's lower end).
pub fn default_table() -> MagnetTable {
    MagnetTable::from_circuit(
        &CircuitParameters::default(),
        &TableGrid::default(),
        OutOfRangePolicy::Clamp,
    )
    .expect("the default circuit and grid are valid")
}

/// Inputs of a magnet model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MagnetInput {
    /// Current linkage theta = N i \[A\].
    pub current_linkage: f64,
    /// Air gap delta \[m\] (docs/formats.md: rail underside minus working point height).
    pub air_gap: f64,
    /// Lateral offset eps \[m\] (positive toward the vehicle's left).
    pub lateral_offset: f64,
}

/// Outputs of a magnet model at one input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MagnetOutput {
    /// Lift force F(theta, delta, eps) \[N\], > 0 attracts toward the rail.
    pub lift_force: f64,
    /// Guidance force f_y along body axis 2 \[N\], restoring (opposite in sign to eps).
    pub guidance_force: f64,
    /// Flux linkage psi \[Wb\].
    pub flux_linkage: f64,
    /// dF/dtheta \[N/A\].
    pub dforce_dcurrent_linkage: f64,
    /// dF/ddelta \[N/m\].
    pub dforce_dair_gap: f64,
    /// dF/deps \[N/m\] (zero for models without lateral dependence of F).
    pub dforce_dlateral_offset: f64,
    /// df_y/dtheta \[N/A\].
    pub dguidance_dcurrent_linkage: f64,
    /// df_y/ddelta \[N/m\].
    pub dguidance_dair_gap: f64,
    /// df_y/deps \[N/m\] (minus the guidance stiffness).
    pub dguidance_dlateral_offset: f64,
    /// dpsi/dtheta \[Wb/A\].
    pub dflux_dcurrent_linkage: f64,
    /// dpsi/ddelta \[Wb/m\].
    pub dflux_dair_gap: f64,
    /// dpsi/deps \[Wb/m\] (zero for models without lateral dependence of psi).
    pub dflux_dlateral_offset: f64,
    /// True if an input was outside the model's valid range and was clamped to it.
    pub clamped: bool,
}

/// The outputs of a magnet model that the simulation's plant uses, at one input: the forces on
/// the vehicle (lift and guidance, paper eq. 2's point forces) and the partial derivatives of
/// the flux linkage in the voltage equation (paper eq. 3),
/// `u = R theta / N + dpsi/dtheta theta' + dpsi/ddelta delta' + dpsi/deps eps'`, solved for
/// theta'. Each field equals the [`MagnetOutput`] field of the same name
/// ([`MagnetModel::evaluate_for_plant`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantMagnetOutput {
    /// Lift force F(theta, delta, eps) \[N\], > 0 attracts toward the rail (along body axis 3).
    pub lift_force: f64,
    /// Guidance force f_y along body axis 2 \[N\], restoring (opposite in sign to eps).
    pub guidance_force: f64,
    /// dpsi/dtheta \[Wb/A\] (incremental inductance over N): divides eq. 3 for theta'.
    pub dflux_dcurrent_linkage: f64,
    /// dpsi/ddelta \[Wb/m\]: multiplies the air-gap rate in eq. 3 (motion-induced voltage).
    pub dflux_dair_gap: f64,
    /// dpsi/deps \[Wb/m\]: multiplies the lateral rate in eq. 3 (zero for models without
    /// lateral dependence of psi).
    pub dflux_dlateral_offset: f64,
    /// True if an input was outside the model's valid range and was clamped to it.
    pub clamped: bool,
}

impl From<&MagnetOutput> for PlantMagnetOutput {
    /// The plant's fields of a full output.
    fn from(o: &MagnetOutput) -> PlantMagnetOutput {
        PlantMagnetOutput {
            lift_force: o.lift_force,
            guidance_force: o.guidance_force,
            dflux_dcurrent_linkage: o.dflux_dcurrent_linkage,
            dflux_dair_gap: o.dflux_dair_gap,
            dflux_dlateral_offset: o.dflux_dlateral_offset,
            clamped: o.clamped,
        }
    }
}

/// The second partial derivatives of a magnet's flux linkage psi(theta, delta, eps) at one
/// input: what the exact Jacobian of the voltage equation (paper eq. 3) needs, since
/// theta' = (u - R theta / N - dpsi/ddelta delta' - dpsi/deps eps') / (dpsi/dtheta) contains
/// the first derivatives ([`MagnetModel::flux_second_derivatives`]). theta is the current
/// linkage \[A\], delta the air gap \[m\], eps the lateral offset \[m\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FluxSecondDerivatives {
    /// d²psi/dtheta² \[Wb/A²\].
    pub theta_theta: f64,
    /// d²psi/(dtheta ddelta) \[Wb/(A m)\].
    pub theta_gap: f64,
    /// d²psi/(dtheta deps) \[Wb/(A m)\].
    pub theta_offset: f64,
    /// d²psi/ddelta² \[Wb/m²\].
    pub gap_gap: f64,
    /// d²psi/(ddelta deps) \[Wb/m²\].
    pub gap_offset: f64,
    /// d²psi/deps² \[Wb/m²\].
    pub offset_offset: f64,
}

impl FluxSecondDerivatives {
    /// Every entry times `scale` (a flux linkage scaled by it).
    pub fn scaled(self, scale: f64) -> FluxSecondDerivatives {
        FluxSecondDerivatives {
            theta_theta: self.theta_theta * scale,
            theta_gap: self.theta_gap * scale,
            theta_offset: self.theta_offset * scale,
            gap_gap: self.gap_gap * scale,
            gap_offset: self.gap_offset * scale,
            offset_offset: self.offset_offset * scale,
        }
    }

    /// Central differences of a model's first derivatives of psi: the default of
    /// [`MagnetModel::flux_second_derivatives`]. Steps 1e-6 of theta (at least 1e-3 A) and of
    /// delta and eps (at least 1e-9 m), one-sided where a central difference would leave
    /// the model's range under its "error" policy. Under "clamp" an input beyond the range is
    /// clamped, so a difference that crosses the edge sees the flat continuation (the exact
    /// overrides give the derivatives at the clamped input instead).
    pub fn by_differences<M: MagnetModel + ?Sized>(
        model: &M,
        input: MagnetInput,
    ) -> Result<FluxSecondDerivatives, OutOfRange> {
        let flux = |i: MagnetInput| -> Result<[f64; 3], OutOfRange> {
            let o = model.evaluate(i)?;
            Ok([o.dflux_dcurrent_linkage, o.dflux_dair_gap, o.dflux_dlateral_offset])
        };
        let at = flux(input)?;
        let mut columns = [[0.0; 3]; 3];
        for (k, column) in columns.iter_mut().enumerate() {
            let x = [input.current_linkage, input.air_gap, input.lateral_offset][k];
            let h = 1e-6 * x.abs().max(if k == 0 { 1e3 } else { 1e-3 });
            let shifted = |dx: f64| {
                let mut i = input;
                match k {
                    0 => i.current_linkage += dx,
                    1 => i.air_gap += dx,
                    _ => i.lateral_offset += dx,
                }
                i
            };
            let (up, down) = (flux(shifted(h)), flux(shifted(-h)));
            *column = match (up, down) {
                (Ok(u), Ok(d)) => std::array::from_fn(|j| (u[j] - d[j]) / (2.0 * h)),
                (Ok(u), Err(_)) => std::array::from_fn(|j| (u[j] - at[j]) / h),
                (Err(_), Ok(d)) => std::array::from_fn(|j| (at[j] - d[j]) / h),
                (Err(e), Err(_)) => return Err(e),
            };
        }
        // Symmetric: the mean of the two differences of each mixed derivative.
        let mixed = |a: usize, b: usize| 0.5 * (columns[a][b] + columns[b][a]);
        Ok(FluxSecondDerivatives {
            theta_theta: columns[0][0],
            theta_gap: mixed(0, 1),
            theta_offset: mixed(0, 2),
            gap_gap: columns[1][1],
            gap_offset: mixed(1, 2),
            offset_offset: columns[2][2],
        })
    }
}

/// An input outside a model's valid range, under the "error" policy.
#[derive(Debug, Clone, PartialEq)]
pub struct OutOfRange {
    /// Which input: `current_linkage`, `air_gap` or `lateral_offset`.
    pub input: &'static str,
    /// The value given.
    pub value: f64,
    /// The valid interval.
    pub min: f64,
    /// The valid interval.
    pub max: f64,
}

impl std::fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "magnet {} = {} outside the model's range [{}, {}]",
            self.input,
            Num(self.value),
            Num(self.min),
            Num(self.max)
        )
    }
}

impl std::error::Error for OutOfRange {}

/// The loop behind [`MagnetModel::evaluate_all`]; a model overrides `evaluate_all` with a call
/// to this so that its own `evaluate` is dispatched statically (and can be inlined).
pub fn evaluate_each<M: MagnetModel + ?Sized>(
    model: &M,
    inputs: &[MagnetInput],
    outputs: &mut [MagnetOutput],
) -> Result<(), (usize, OutOfRange)> {
    for_each_input(inputs, outputs, |input, output| {
        *output = model.evaluate(*input)?;
        Ok(())
    })
}

/// The contract of the batch evaluations: `evaluate(inputs[i], &mut outputs[i])` in order,
/// stopping at the first failure with its index (the outputs before it are written); panics if
/// the lengths differ.
#[inline(always)]
pub fn for_each_input<O>(
    inputs: &[MagnetInput],
    outputs: &mut [O],
    mut evaluate: impl FnMut(&MagnetInput, &mut O) -> Result<(), OutOfRange>,
) -> Result<(), (usize, OutOfRange)> {
    assert_eq!(inputs.len(), outputs.len(), "one output per magnet input");
    for (i, (input, output)) in inputs.iter().zip(outputs.iter_mut()).enumerate() {
        evaluate(input, output).map_err(|e| (i, e))?;
    }
    Ok(())
}

/// Rejects a non-finite current linkage \[A\] and a non-positive or non-finite air gap \[m\]:
/// no model is defined there (the analytic ones divide by the gap).
pub fn check_current_and_gap(current_linkage: f64, air_gap: f64) -> Result<(), OutOfRange> {
    if !current_linkage.is_finite() {
        return Err(OutOfRange {
            input: "current_linkage",
            value: current_linkage,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
        });
    }
    if !(air_gap > 0.0 && air_gap.is_finite()) {
        return Err(OutOfRange { input: "air_gap", value: air_gap, min: 0.0, max: f64::INFINITY });
    }
    Ok(())
}

/// A support-magnet model (hybrid magnet from look-up tables, or the analytic electromagnet).
pub trait MagnetModel: Send + Sync {
    /// Evaluates forces, flux linkage and partial derivatives.
    fn evaluate(&self, input: MagnetInput) -> Result<MagnetOutput, OutOfRange>;

    /// [`Self::evaluate`] at every input, `outputs[i]` for `inputs[i]`; on failure the index
    /// of the first input outside the range, with the reason. The simulation evaluates all its
    /// magnets at every integration stage through this: one dynamic call, and the outputs
    /// written in place instead of returned one by one. Panics if the lengths differ.
    fn evaluate_all(
        &self,
        inputs: &[MagnetInput],
        outputs: &mut [MagnetOutput],
    ) -> Result<(), (usize, OutOfRange)> {
        evaluate_each(self, inputs, outputs)
    }

    /// The fields of [`Self::evaluate_all`] that the simulation's plant uses
    /// ([`PlantMagnetOutput`]), `outputs[i]` for `inputs[i]`, with the same values, the same
    /// out-of-range behaviour (clamping and `clamped`, or the index of the first input outside
    /// the range with the reason; the outputs before it are written) and the same panic if the
    /// lengths differ. The default takes them from [`Self::evaluate`]; a model overrides it
    /// where computing only these is cheaper.
    fn evaluate_for_plant(
        &self,
        inputs: &[MagnetInput],
        outputs: &mut [PlantMagnetOutput],
    ) -> Result<(), (usize, OutOfRange)> {
        for_each_input(inputs, outputs, |input, output| {
            *output = PlantMagnetOutput::from(&self.evaluate(*input)?);
            Ok(())
        })
    }

    /// The second partial derivatives of the flux linkage at `input`
    /// ([`FluxSecondDerivatives`]), with the out-of-range behaviour of [`Self::evaluate`]
    /// (derivatives of the model at the clamped input). The default differences the first
    /// derivatives of [`Self::evaluate`] ([`FluxSecondDerivatives::by_differences`]); the
    /// table magnet (its bicubic's second derivatives) and the electromagnet (eqs. 5-6
    /// differentiated) override it with exact ones.
    fn flux_second_derivatives(
        &self,
        input: MagnetInput,
    ) -> Result<FluxSecondDerivatives, OutOfRange> {
        FluxSecondDerivatives::by_differences(self, input)
    }

    /// Number of turns N of the coil.
    fn turns(&self) -> f64;
    /// Coil resistance R \[ohm\].
    fn resistance(&self) -> f64;
}

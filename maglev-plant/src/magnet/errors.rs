//! Model errors of the magnets: the plant's magnets differ from the model the controller was
//! designed on by factors the design does not know (design studies of robustness).

use super::{
    FluxSecondDerivatives, MagnetInput, MagnetModel, MagnetOutput, OutOfRange, PlantMagnetOutput,
};

/// How far the real magnets are from their model: the lift and guidance forces, the flux
/// linkage psi (and so its partial derivatives in eq. 3) and the coil resistance, each scaled
/// by a factor (1 for a perfect model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagnetErrors {
    /// Factor on the lift force F and the guidance force f_y \[-\].
    pub force_scale: f64,
    /// Factor on the flux linkage psi(theta, delta, eps) \[-\].
    pub flux_linkage_scale: f64,
    /// Factor on the coil resistance R \[-\].
    pub resistance_scale: f64,
}

impl Default for MagnetErrors {
    /// A perfect model: every factor 1.
    fn default() -> Self {
        MagnetErrors { force_scale: 1.0, flux_linkage_scale: 1.0, resistance_scale: 1.0 }
    }
}

impl MagnetErrors {
    /// True if every factor is 1.
    pub fn is_none(&self) -> bool {
        *self == MagnetErrors::default()
    }
}

/// A magnet model with [`MagnetErrors`] applied: what the plant simulates when the scenario
/// gives model errors, while the controller design keeps the nominal model.
pub struct ScaledMagnet {
    nominal: Box<dyn MagnetModel>,
    errors: MagnetErrors,
}

impl ScaledMagnet {
    /// `nominal` with `errors` applied.
    pub fn new(nominal: Box<dyn MagnetModel>, errors: MagnetErrors) -> ScaledMagnet {
        ScaledMagnet { nominal, errors }
    }
}

impl MagnetModel for ScaledMagnet {
    fn evaluate(&self, input: MagnetInput) -> Result<MagnetOutput, OutOfRange> {
        let mut o = self.nominal.evaluate(input)?;
        let (f, p) = (self.errors.force_scale, self.errors.flux_linkage_scale);
        o.lift_force *= f;
        o.guidance_force *= f;
        o.dforce_dcurrent_linkage *= f;
        o.dforce_dair_gap *= f;
        o.dforce_dlateral_offset *= f;
        o.dguidance_dcurrent_linkage *= f;
        o.dguidance_dair_gap *= f;
        o.dguidance_dlateral_offset *= f;
        o.flux_linkage *= p;
        o.dflux_dcurrent_linkage *= p;
        o.dflux_dair_gap *= p;
        o.dflux_dlateral_offset *= p;
        Ok(o)
    }

    fn evaluate_for_plant(
        &self,
        inputs: &[MagnetInput],
        outputs: &mut [PlantMagnetOutput],
    ) -> Result<(), (usize, OutOfRange)> {
        let result = self.nominal.evaluate_for_plant(inputs, outputs);
        let (f, p) = (self.errors.force_scale, self.errors.flux_linkage_scale);
        for o in outputs.iter_mut() {
            o.lift_force *= f;
            o.guidance_force *= f;
            o.dflux_dcurrent_linkage *= p;
            o.dflux_dair_gap *= p;
            o.dflux_dlateral_offset *= p;
        }
        result
    }

    fn flux_second_derivatives(
        &self,
        input: MagnetInput,
    ) -> Result<FluxSecondDerivatives, OutOfRange> {
        Ok(self.nominal.flux_second_derivatives(input)?.scaled(self.errors.flux_linkage_scale))
    }

    fn turns(&self) -> f64 {
        self.nominal.turns()
    }

    fn resistance(&self) -> f64 {
        self.nominal.resistance() * self.errors.resistance_scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::magnet::Electromagnet;

    #[test]
    fn scales_what_it_says_and_nothing_else() {
        let nominal = Electromagnet::default();
        let errors =
            MagnetErrors { force_scale: 1.1, flux_linkage_scale: 0.9, resistance_scale: 1.2 };
        let scaled = ScaledMagnet::new(Box::new(nominal), errors);
        let input = MagnetInput { current_linkage: 1500.0, air_gap: 2.5e-3, lateral_offset: 1e-3 };
        let (a, b) = (nominal.evaluate(input).unwrap(), scaled.evaluate(input).unwrap());
        assert!((b.lift_force / a.lift_force - 1.1).abs() < 1e-15);
        assert!((b.guidance_force / a.guidance_force - 1.1).abs() < 1e-15);
        assert!((b.flux_linkage / a.flux_linkage - 0.9).abs() < 1e-15);
        assert!((b.dflux_dcurrent_linkage / a.dflux_dcurrent_linkage - 0.9).abs() < 1e-15);
        assert!((scaled.resistance() / nominal.resistance() - 1.2).abs() < 1e-15);
        assert_eq!(scaled.turns(), nominal.turns());
        // The plant's fast path gives the same fields.
        let mut fast = [PlantMagnetOutput::default()];
        scaled.evaluate_for_plant(&[input], &mut fast).unwrap();
        assert_eq!(fast[0], PlantMagnetOutput::from(&b));
    }
}

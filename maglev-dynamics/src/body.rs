//! Inertial parameters of vehicle plus load (docs/formats.md).

use nalgebra::{Matrix3, Vector3};

/// The ten numbers that determine M and k completely: total mass m, first moment h about O,
/// and inertia I_O about O, all in body axes. Changing the load changes these, not the code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialParameters {
    /// Total mass m = m_v + m_L \[kg\].
    pub mass: f64,
    /// First moment h = m_L p_L about O \[kg m\]; the mass centre is c = h / m.
    pub first_moment: Vector3<f64>,
    /// Inertia tensor about O, body axes \[kg m^2\].
    pub inertia: Matrix3<f64>,
}

/// A rigid load carried by the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    /// m_L \[kg\], >= 0.
    pub mass: f64,
    /// Body-frame position of the load's mass centre p_L \[m\].
    pub position: Vector3<f64>,
    /// Inertia of the load about its own mass centre, body axes, I_L \[kg m^2\].
    pub inertia: Matrix3<f64>,
}

impl InertialParameters {
    /// The unloaded vehicle: m = m_v, h = 0 (O is its mass centre), I_O = I_v.
    pub fn vehicle(mass: f64, inertia: Matrix3<f64>) -> Self {
        InertialParameters { mass, first_moment: Vector3::zeros(), inertia }
    }

    /// The unloaded vehicle of a geometry.
    pub fn of_geometry(geometry: &crate::Geometry) -> Self {
        Self::vehicle(geometry.mass(), Matrix3::from_fn(|i, j| geometry.inertia()[i][j]))
    }

    /// Adds a load: m += m_L, h += m_L p_L, I_O += I_L + m_L (|p_L|^2 E - p_L p_L^T)
    /// (parallel-axis theorem).
    pub fn with_load(&self, load: &Load) -> Self {
        let p = load.position;
        let steiner = (Matrix3::identity() * p.norm_squared() - p * p.transpose()) * load.mass;
        InertialParameters {
            mass: self.mass + load.mass,
            first_moment: self.first_moment + p * load.mass,
            inertia: self.inertia + load.inertia + steiner,
        }
    }

    /// Mass centre c = h / m in body coordinates \[m\].
    pub fn mass_centre(&self) -> Vector3<f64> {
        self.first_moment / self.mass
    }
}

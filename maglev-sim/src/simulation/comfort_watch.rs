//! The ride comfort of a run ([`crate::comfort`]) from the carriage's accelerations at the
//! recorded rows: ISO 2631-1's weighted RMS, filtered row by row, and Sperling's W_z over
//! stretches of [`SPERLING_STRETCH`], so that a run of any length keeps a bounded buffer.

use maglev_dynamics::{Vector3, Vector6};

use crate::comfort::{sperling_index, WeightedRms, Weighting};

/// Length of the stretches Sperling's index is taken over \[s\] (the largest is reported): the
/// 5 s of EN 12299's evaluation intervals.
pub const SPERLING_STRETCH: f64 = 5.0;

/// How the carriage rode: the vertical and lateral accelerations of the vehicle body's origin O
/// (for a multibody vehicle, of the carriage), lateral along body axis 2, weighted for comfort.
/// NaN where a run had too few rows for one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RideComfort {
    /// ISO 2631-1 weighted RMS of the vertical acceleration z'' (W_k) over the run \[m/s^2\].
    pub vertical_weighted_rms: f64,
    /// ISO 2631-1 weighted RMS of the lateral acceleration (W_d) over the run \[m/s^2\].
    pub lateral_weighted_rms: f64,
    /// Sperling's ride index W_z of the vertical acceleration, the largest over the run's
    /// stretches of 5 s \[-\].
    pub vertical_sperling: f64,
    /// Sperling's W_z of the lateral acceleration, likewise \[-\].
    pub lateral_sperling: f64,
}

impl Default for RideComfort {
    fn default() -> RideComfort {
        RideComfort {
            vertical_weighted_rms: f64::NAN,
            lateral_weighted_rms: f64::NAN,
            vertical_sperling: f64::NAN,
            lateral_sperling: f64::NAN,
        }
    }
}

/// Gathers [`RideComfort`] row by row.
#[derive(Debug, Clone)]
pub(super) struct ComfortWatch {
    row_rate: f64,
    vertical: WeightedRms,
    lateral: WeightedRms,
    /// The current stretch's accelerations (vertical, lateral).
    stretch: Vec<(f64, f64)>,
    stretch_rows: usize,
    sperling: (f64, f64),
}

impl ComfortWatch {
    /// A watch of rows at `row_rate` \[Hz\].
    pub(super) fn new(row_rate: f64) -> ComfortWatch {
        let stretch_rows = ((SPERLING_STRETCH * row_rate).round() as usize).max(2);
        ComfortWatch {
            row_rate,
            vertical: WeightedRms::new(Weighting::Vertical, row_rate),
            lateral: WeightedRms::new(Weighting::Horizontal, row_rate),
            stretch: Vec::with_capacity(stretch_rows),
            stretch_rows,
            sperling: (f64::NAN, f64::NAN),
        }
    }

    /// The row at coordinates `y` with the inertial acceleration `acceleration` of O \[m/s^2\].
    pub(super) fn observe(&mut self, y: &Vector6<f64>, acceleration: &Vector3<f64>) {
        let lateral_axis = maglev_dynamics::rotation(y).column(1).into_owned();
        let (vertical, lateral) = (acceleration.z, acceleration.dot(&lateral_axis));
        self.vertical.push(vertical);
        self.lateral.push(lateral);
        self.stretch.push((vertical, lateral));
        if self.stretch.len() == self.stretch_rows {
            self.close_stretch();
        }
    }

    fn close_stretch(&mut self) {
        // A stretch shorter than a second (the end of a run) has no spectrum in Sperling's band
        // worth the name; the first one counts whatever its length.
        let seconds = self.stretch.len() as f64 / self.row_rate;
        if self.stretch.len() >= 2 && (seconds >= 1.0 || self.sperling.0.is_nan()) {
            let of = |pick: fn(&(f64, f64)) -> f64, weighting| {
                let a: Vec<f64> = self.stretch.iter().map(pick).collect();
                sperling_index(weighting, &a, self.row_rate)
            };
            let vertical = of(|a| a.0, Weighting::Vertical);
            let lateral = of(|a| a.1, Weighting::Horizontal);
            self.sperling = (max_of(self.sperling.0, vertical), max_of(self.sperling.1, lateral));
        }
        self.stretch.clear();
    }

    /// The comfort of the rows so far, with the stretch under way counted.
    pub(super) fn comfort(&self) -> RideComfort {
        let mut closing = self.clone();
        if !closing.stretch.is_empty() {
            closing.close_stretch();
        }
        RideComfort {
            vertical_weighted_rms: self.vertical.value(),
            lateral_weighted_rms: self.lateral.value(),
            vertical_sperling: closing.sperling.0,
            lateral_sperling: closing.sperling.1,
        }
    }
}

/// The larger of two values, NaN only if both are.
fn max_of(a: f64, b: f64) -> f64 {
    if a.is_nan() {
        b
    } else {
        a.max(b)
    }
}

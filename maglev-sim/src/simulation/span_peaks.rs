//! The spans' peaks over a run, what a guideway engineer sizes a span by: at every recorded row,
//! each span's midspan deflection, the deflection the same forces would give at rest (the
//! quasi-static one, whose peak the dynamic amplification divides by) and the midspan
//! acceleration; on rails that bend sideways, the sideways deflection and acceleration too.

use maglev_plant::track::{FlexibleRails, Rail};

/// The peaks of one span's midspan over a run's rows (flexible rails only).
#[derive(Debug, Clone, PartialEq)]
pub struct SpanPeaks {
    /// `RAIL.SPAN`: `inner.3` is the third span under the inner rail, counted from 1 along it.
    pub name: String,
    /// Largest downward deflection at midspan \[m\] (0 for a span nothing loaded).
    pub deflection: f64,
    /// When it was reached \[s\].
    pub time: f64,
    /// Largest quasi-static deflection at midspan \[m\]: the static deflection under the forces
    /// of the same rows, q_n = Q_n / (M omega_n^2) mode by mode.
    pub static_deflection: f64,
    /// Largest magnitude of the midspan's acceleration \[m/s^2\] (a deck acceleration limit's
    /// quantity: EN 1990 A2 allows 3.5 m/s^2 on ballasted railway bridges).
    pub acceleration: f64,
    /// Largest magnitude of the midspan's sideways deflection \[m\] and of its sideways
    /// acceleration \[m/s^2\], on rails that bend sideways (`None` on rails that do not).
    pub lateral: Option<LateralPeaks>,
    /// The span's critical speed 2 f_1 L = omega_1 L / pi \[m/s\]: a single load crossing it
    /// this fast drives its first mode at resonance (Fryba's speed parameter
    /// alpha = v / (2 f_1 L) = 1).
    pub critical_speed: f64,
}

/// The peaks of one span's sideways bending at midspan over a run's rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralPeaks {
    /// Largest magnitude of the sideways deflection \[m\] (0 for a span nothing pulled).
    pub deflection: f64,
    /// When it was reached \[s\] (NaN for a span nothing pulled).
    pub time: f64,
    /// Largest magnitude of the sideways acceleration \[m/s^2\].
    pub acceleration: f64,
}

impl SpanPeaks {
    /// Dynamic amplification: the peak deflection over the peak quasi-static one \[-\] (NaN
    /// for a span nothing loaded).
    pub fn dynamic_amplification(&self) -> f64 {
        if self.static_deflection > 0.0 {
            self.deflection / self.static_deflection
        } else {
            f64::NAN
        }
    }
}

/// Gathers [`SpanPeaks`] row by row.
#[derive(Debug, Clone)]
pub(super) struct SpanWatch {
    peaks: Vec<SpanPeaks>,
    /// The static coordinates under the current row's forces (a buffer).
    static_coordinates: Vec<f64>,
    /// The midspans' deflections, quasi-static deflections and accelerations of the current
    /// row, span by span, then their sideways deflections and accelerations (buffers).
    midspans: [Vec<f64>; 5],
}

impl SpanWatch {
    pub(super) fn new(rails: &FlexibleRails) -> SpanWatch {
        let peaks = [("inner", Rail::Inner), ("outer", Rail::Outer)]
            .iter()
            .flat_map(|(name, _)| {
                (1..=rails.span_count()).map(move |k| SpanPeaks {
                    name: format!("{name}.{k}"),
                    critical_speed: {
                        let span = rails.span(k - 1);
                        span.natural_frequency(1) * span.length() / std::f64::consts::PI
                    },
                    deflection: 0.0,
                    time: f64::NAN,
                    static_deflection: 0.0,
                    acceleration: 0.0,
                    lateral: rails.bends_sideways().then_some(LateralPeaks {
                        deflection: 0.0,
                        time: f64::NAN,
                        acceleration: 0.0,
                    }),
                })
            })
            .collect();
        let spans = 2 * rails.span_count();
        SpanWatch {
            peaks,
            static_coordinates: vec![0.0; rails.modal_coordinates()],
            midspans: std::array::from_fn(|_| vec![0.0; spans]),
        }
    }

    /// The row at time `t` \[s\]: modal coordinates `q` \[m\], their accelerations `qdd`
    /// \[m/s^2\] and the modal forces `modal_forces` \[N\] there.
    pub(super) fn observe(
        &mut self,
        rails: &FlexibleRails,
        t: f64,
        q: &[f64],
        qdd: &[f64],
        modal_forces: &[f64],
    ) {
        rails.static_coordinates(modal_forces, &mut self.static_coordinates);
        let [deflections, quasi_static, accelerations, sideways, sideways_accelerations] =
            &mut self.midspans;
        rails.midspan_deflections(q, deflections);
        rails.midspan_deflections(&self.static_coordinates, quasi_static);
        rails.midspan_deflections(qdd, accelerations);
        if rails.bends_sideways() {
            // The sideways coordinates follow the vertical ones, with the same shapes.
            let vertical = rails.vertical_coordinates();
            rails.midspan_deflections(&q[vertical..], sideways);
            rails.midspan_deflections(&qdd[vertical..], sideways_accelerations);
        }
        for (i, peak) in self.peaks.iter_mut().enumerate() {
            let w = deflections[i];
            if w > peak.deflection {
                peak.deflection = w;
                peak.time = t;
            }
            peak.static_deflection = peak.static_deflection.max(quasi_static[i]);
            peak.acceleration = peak.acceleration.max(accelerations[i].abs());
            if let Some(lateral) = &mut peak.lateral {
                let v = sideways[i].abs();
                if v > lateral.deflection {
                    lateral.deflection = v;
                    lateral.time = t;
                }
                lateral.acceleration = lateral.acceleration.max(sideways_accelerations[i].abs());
            }
        }
    }

    pub(super) fn peaks(&self) -> &[SpanPeaks] {
        &self.peaks
    }
}

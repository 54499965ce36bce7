//! Mechanical stops at every head (the default design): an upper stop that keeps the magnet
//! off the rail and a lower stop on which the vehicle rests when not levitating.
//!
//! A stop is a stiff spring-damper acting along body axis 3 at the magnet's working point,
//! active only in contact. Contact starts when the gap passes the stop and ends when the
//! contact force would pull; both are state events that the simulation locates, so the force
//! is smooth inside every integration step.

use maglev_geometry::{Field, InputError, Num};

/// Stop geometry and contact law.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct Stops {
    /// Gap at the upper stop \[m\] (the default design: 1.5 mm).
    pub upper_gap: f64,
    /// Gap at the lower stop \[m\] (4.0 mm; the vehicle rests there).
    pub lower_gap: f64,
    /// Contact stiffness per head \[N/m\].
    pub stiffness: f64,
    /// Contact damping per head \[N s/m\].
    pub damping: f64,
}

impl Default for Stops {
    /// Stiffness 2e7 N/m per head (a steel stop with a polymer pad; 10 um under a quarter of
    /// the vehicle) and damping for a contact damping ratio of about 0.5 with 20 kg.
    fn default() -> Self {
        Stops { upper_gap: 1.5e-3, lower_gap: 4.0e-3, stiffness: 2e7, damping: 2.0e4 }
    }
}

/// Which stop a head touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Contact {
    /// Free.
    #[default]
    None,
    /// On the lower stop.
    Lower,
    /// On the upper stop.
    Upper,
}

impl Stops {
    /// Contact force along body axis 3 \[N\] (positive up, toward the rail) for gap `gap` \[m\]
    /// and gap rate `gap_rate` \[m/s\] in contact state `contact`.
    pub fn force(&self, contact: Contact, gap: f64, gap_rate: f64) -> f64 {
        match contact {
            Contact::None => 0.0,
            Contact::Lower => self.stiffness * (gap - self.lower_gap) + self.damping * gap_rate,
            Contact::Upper => self.stiffness * (gap - self.upper_gap) + self.damping * gap_rate,
        }
    }

    /// The derivatives of [`force`](Self::force) in contact state `contact` by the gap
    /// \[N/m\] and by the gap rate \[N s/m\]: the stiffness and the damping in contact, zero
    /// out of it (a change of contact is a state event, not part of the derivative).
    pub fn force_derivatives(&self, contact: Contact) -> (f64, f64) {
        match contact {
            Contact::None => (0.0, 0.0),
            Contact::Lower | Contact::Upper => (self.stiffness, self.damping),
        }
    }

    /// The contact state after an event: entering a stop when the gap passes it, leaving when
    /// the contact force changes sign.
    pub fn next_contact(&self, contact: Contact, gap: f64, gap_rate: f64) -> Contact {
        // A contact begins only where it would push (not where the damper would pull a
        // separating head back), so that leaving and re-entering cannot chatter.
        match contact {
            Contact::None
                if gap > self.lower_gap && self.force(Contact::Lower, gap, gap_rate) > 0.0 =>
            {
                Contact::Lower
            }
            Contact::None
                if gap < self.upper_gap && self.force(Contact::Upper, gap, gap_rate) < 0.0 =>
            {
                Contact::Upper
            }
            Contact::Lower if self.force(contact, gap, gap_rate) <= 0.0 => Contact::None,
            Contact::Upper if self.force(contact, gap, gap_rate) >= 0.0 => Contact::None,
            other => other,
        }
    }

    /// True if `contact` is no longer the right state for (gap, gap rate): an event.
    pub fn changes(&self, contact: Contact, gap: f64, gap_rate: f64) -> bool {
        self.next_contact(contact, gap, gap_rate) != contact
    }

    /// Checks the values read from a file (`at` is where they are): positive gaps and
    /// stiffness, damping >= 0, the upper stop's gap below the lower one's.
    pub fn check(&self, at: &Field<'_>) -> Result<(), InputError> {
        at.child("upper_gap").positive(self.upper_gap)?;
        at.child("lower_gap").positive(self.lower_gap)?;
        at.child("stiffness").positive(self.stiffness)?;
        at.child("damping").non_negative(self.damping)?;
        if self.upper_gap >= self.lower_gap {
            return Err(at.error(format!(
                "upper_gap ({} m) must be smaller than lower_gap ({} m)",
                Num(self.upper_gap),
                Num(self.lower_gap)
            )));
        }
        Ok(())
    }
}

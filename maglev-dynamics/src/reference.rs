//! Hand-written Newton-Euler dynamics with nalgebra (to be written).

//! The generator's straight-line program evaluated at run time (to be written).

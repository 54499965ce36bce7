//! The C functions of FMI 2.0 and 3.0 for maglev's FMUs, around [`maglev_fmu::Model`].
//!
//! This crate is the one place of `unsafe` for the FMUs: the standard's interface is C, so
//! every function receives raw pointers from the importer. Each function checks them (a null
//! instance or array is refused with `fmi2Error`), catches any panic (reported as
//! `fmi2Fatal`, never unwinding into the host), and reports every failure through the
//! importer's logger with the reason. Every function of the standard is exported, also those
//! this model does not need (FMPy refuses an FMU that misses one); those report `fmi2Error`.
//! Several instances may live in one process: an instance is its own heap object; the library
//! keeps only the addresses of the live instances and saved states it made, and follows no
//! other pointer (a null, freed or foreign one gets an error status).
#![deny(unsafe_op_in_unsafe_fn, clippy::undocumented_unsafe_blocks)]

mod common;
mod fmi2;
mod fmi3;

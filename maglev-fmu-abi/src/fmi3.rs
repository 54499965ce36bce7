//! FMI 3.0: `fmi3Functions.h` of the standard, Model Exchange and Co-Simulation (Scheduled
//! Execution is not offered: its instantiation returns null).
#![allow(non_snake_case, non_camel_case_types)]

use std::ffi::{c_char, c_int, c_void, CString};

use maglev_fmu::{FmuError, Interface, Mode};

use crate::common::{
    self, deserialise_into, free_state, none_of, slice, slice_mut, state, store_state, string,
    with, Fmi3Logger, Logger, Status,
};

type fmi3Instance = *mut c_void;
type fmi3InstanceEnvironment = *mut c_void;
type fmi3FMUState = *mut c_void;
type fmi3ValueReference = u32;
type fmi3Float64 = f64;
type fmi3String = *const c_char;
type fmi3Byte = u8;
type fmi3Status = Status;
/// C's `bool` (`fmi3Boolean`, `fmi3Clock`).
type fmi3Boolean = bool;

/// Writes `value` through a non-null out-pointer of the importer.
///
/// # Safety
/// `p` is null or points to a writable `T`.
unsafe fn put<T>(p: *mut T, value: T, what: &str) -> Result<(), FmuError> {
    // SAFETY: the caller's promise.
    let out = unsafe { slice_mut(p, 1, what)? };
    out[0] = value;
    Ok(())
}

fn lengths_match(n_refs: usize, n_values: usize) -> Result<(), FmuError> {
    if n_refs == n_values {
        Ok(())
    } else {
        Err(FmuError::error(format!(
            "{n_refs} value references but {n_values} values (every variable here is a scalar)"
        )))
    }
}

// ---------------------------------------------------------------------------------------------
// Common functions.

#[unsafe(no_mangle)]
extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    logging_on: fmi3Boolean,
    _n_categories: usize,
    _categories: *const fmi3String,
) -> fmi3Status {
    with(instance, "fmi3SetDebugLogging", |c| {
        c.logging_on = logging_on;
        Ok(())
    })
}

/// # Safety
/// The standard's strings are NUL-terminated or null; `log` is the importer's or null.
unsafe fn instantiate(
    interface: Interface,
    instance_name: fmi3String,
    token: fmi3String,
    resource_path: fmi3String,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log: Option<Fmi3Logger>,
) -> fmi3Instance {
    // SAFETY: the caller's promise.
    let name = unsafe { string(instance_name) }.unwrap_or("maglev");
    let name = CString::new(name).unwrap_or_default();
    let logger = log.map_or(Logger::None, |l| Logger::Fmi3(l, environment));
    // SAFETY: the caller's promise.
    let (path, token) = unsafe { (string(resource_path), string(token)) };
    common::instantiate(name, logger, logging_on, || {
        let path = path.ok_or_else(|| FmuError::error("no resource path"))?;
        maglev_fmu::instantiate(path, token.unwrap_or(""), interface)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: Option<Fmi3Logger>,
) -> fmi3Instance {
    // SAFETY: the importer's arguments, as the standard defines them.
    unsafe {
        instantiate(
            Interface::ModelExchange,
            instance_name,
            instantiation_token,
            resource_path,
            logging_on,
            environment,
            log_message,
        )
    }
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    _early_return_allowed: fmi3Boolean,
    _required_intermediate_variables: *const fmi3ValueReference,
    _n_required_intermediate_variables: usize,
    environment: fmi3InstanceEnvironment,
    log_message: Option<Fmi3Logger>,
    _intermediate_update: *const c_void,
) -> fmi3Instance {
    let logger = log_message.map_or(Logger::None, |l| Logger::Fmi3(l, environment));
    if event_mode_used {
        // The model description says hasEventMode = false.
        logger.log(c"maglev", common::ERROR, "fmi3InstantiateCoSimulation: no event mode here");
        return std::ptr::null_mut();
    }
    // SAFETY: the importer's arguments, as the standard defines them.
    unsafe {
        instantiate(
            Interface::CoSimulation,
            instance_name,
            instantiation_token,
            resource_path,
            logging_on,
            environment,
            log_message,
        )
    }
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: fmi3String,
    _instantiation_token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    _logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: Option<Fmi3Logger>,
    _clock_update: *const c_void,
    _lock_preemption: *const c_void,
    _unlock_preemption: *const c_void,
) -> fmi3Instance {
    let logger = log_message.map_or(Logger::None, |l| Logger::Fmi3(l, environment));
    logger.log(c"maglev", common::ERROR, "Scheduled Execution is not offered by this FMU");
    std::ptr::null_mut()
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    common::Component::free(instance)
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _tolerance_defined: fmi3Boolean,
    _tolerance: fmi3Float64,
    start_time: fmi3Float64,
    _stop_time_defined: fmi3Boolean,
    _stop_time: fmi3Float64,
) -> fmi3Status {
    with(instance, "fmi3EnterInitializationMode", |c| {
        c.instance.setup_experiment(start_time)?;
        c.instance.enter_initialization()
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3ExitInitializationMode", |c| c.instance.exit_initialization())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3EnterEventMode", |c| c.instance.enter_event_mode())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3Terminate", |c| c.instance.terminate())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3Reset", |c| c.instance.reset())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *mut fmi3Float64,
    n_values: usize,
) -> fmi3Status {
    with(instance, "fmi3GetFloat64", |c| {
        lengths_match(n_value_references, n_values)?;
        // SAFETY: the standard's arrays of the lengths given.
        let (refs, values) = unsafe {
            (
                slice(value_references, n_value_references, "valueReferences")?,
                slice_mut(values, n_values, "values")?,
            )
        };
        for (r, v) in refs.iter().zip(values) {
            *v = c.instance.get_real(*r)?;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *const fmi3Float64,
    n_values: usize,
) -> fmi3Status {
    with(instance, "fmi3SetFloat64", |c| {
        lengths_match(n_value_references, n_values)?;
        // SAFETY: the standard's arrays of the lengths given.
        let (refs, values) = unsafe {
            (
                slice(value_references, n_value_references, "valueReferences")?,
                slice(values, n_values, "values")?,
            )
        };
        for (r, v) in refs.iter().zip(values) {
            c.instance.set_real(*r, *v)?;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetInt64(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *mut i64,
    n_values: usize,
) -> fmi3Status {
    with(instance, "fmi3GetInt64", |c| {
        lengths_match(n_value_references, n_values)?;
        // SAFETY: the standard's arrays of the lengths given.
        let (refs, values) = unsafe {
            (
                slice(value_references, n_value_references, "valueReferences")?,
                slice_mut(values, n_values, "values")?,
            )
        };
        for (r, v) in refs.iter().zip(values) {
            *v = c.instance.get_integer(*r)?;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SetInt64(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *const i64,
    n_values: usize,
) -> fmi3Status {
    with(instance, "fmi3SetInt64", |c| {
        lengths_match(n_value_references, n_values)?;
        // SAFETY: the standard's arrays of the lengths given.
        let (refs, values) = unsafe {
            (
                slice(value_references, n_value_references, "valueReferences")?,
                slice(values, n_values, "values")?,
            )
        };
        for (r, v) in refs.iter().zip(values) {
            c.instance.set_integer(*r, *v)?;
        }
        Ok(())
    })
}

/// The getters and setters of the types this model has no variables of: an error unless the
/// call names no variable.
macro_rules! no_variables_of {
    ($($get:ident, $set:ident, $t:ty, $kind:literal;)*) => {$(
        #[unsafe(no_mangle)]
        unsafe extern "C" fn $get(
            instance: fmi3Instance,
            _value_references: *const fmi3ValueReference,
            n_value_references: usize,
            _values: *mut $t,
            _n_values: usize,
        ) -> fmi3Status {
            with(instance, stringify!($get), |_| none_of($kind, n_value_references))
        }

        #[unsafe(no_mangle)]
        unsafe extern "C" fn $set(
            instance: fmi3Instance,
            _value_references: *const fmi3ValueReference,
            n_value_references: usize,
            _values: *const $t,
            _n_values: usize,
        ) -> fmi3Status {
            with(instance, stringify!($set), |_| none_of($kind, n_value_references))
        }
    )*};
}

no_variables_of! {
    fmi3GetFloat32, fmi3SetFloat32, f32, "Float32";
    fmi3GetInt8, fmi3SetInt8, i8, "Int8";
    fmi3GetUInt8, fmi3SetUInt8, u8, "UInt8";
    fmi3GetInt16, fmi3SetInt16, i16, "Int16";
    fmi3GetUInt16, fmi3SetUInt16, u16, "UInt16";
    fmi3GetInt32, fmi3SetInt32, i32, "Int32";
    fmi3GetUInt32, fmi3SetUInt32, u32, "UInt32";
    fmi3GetUInt64, fmi3SetUInt64, u64, "UInt64";
    fmi3GetBoolean, fmi3SetBoolean, fmi3Boolean, "Boolean";
    fmi3GetString, fmi3SetString, fmi3String, "String";
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    _value_references: *const fmi3ValueReference,
    n_value_references: usize,
    _value_sizes: *mut usize,
    _values: *mut *const fmi3Byte,
    _n_values: usize,
) -> fmi3Status {
    with(instance, "fmi3GetBinary", |_| none_of("Binary", n_value_references))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    _value_references: *const fmi3ValueReference,
    n_value_references: usize,
    _value_sizes: *const usize,
    _values: *const *const fmi3Byte,
    _n_values: usize,
) -> fmi3Status {
    with(instance, "fmi3SetBinary", |_| none_of("Binary", n_value_references))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    _value_references: *const fmi3ValueReference,
    n_value_references: usize,
    _values: *mut fmi3Boolean,
) -> fmi3Status {
    with(instance, "fmi3GetClock", |_| none_of("Clock", n_value_references))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    _value_references: *const fmi3ValueReference,
    n_value_references: usize,
    _values: *const fmi3Boolean,
) -> fmi3Status {
    with(instance, "fmi3SetClock", |_| none_of("Clock", n_value_references))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    instance: fmi3Instance,
    _value_reference: fmi3ValueReference,
    _n_dependencies: *mut usize,
) -> fmi3Status {
    with(instance, "fmi3GetNumberOfVariableDependencies", |_| {
        Err(FmuError::error("the dependencies are in the model description's ModelStructure"))
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetVariableDependencies(
    instance: fmi3Instance,
    _dependent: fmi3ValueReference,
    _element_indices_of_dependent: *mut usize,
    _independents: *mut fmi3ValueReference,
    _element_indices_of_independents: *mut usize,
    _dependency_kinds: *mut c_int,
    _n_dependencies: usize,
) -> fmi3Status {
    with(instance, "fmi3GetVariableDependencies", |_| {
        Err(FmuError::error("the dependencies are in the model description's ModelStructure"))
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetFMUState(instance: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
    with(instance, "fmi3GetFMUState", |c| {
        let snapshot = c.instance.snapshot()?;
        // SAFETY: `s` points to an fmi3FMUState: null, or one this library made.
        unsafe { store_state(s, snapshot) }
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SetFMUState(instance: fmi3Instance, s: fmi3FMUState) -> fmi3Status {
    with(instance, "fmi3SetFMUState", |c| c.instance.restore(state(s)?))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3FreeFMUState(instance: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
    // The state is freed whatever the instance (a null one included): nothing leaks.
    // SAFETY: `s` points to null or a state this library made, freed once here.
    unsafe { free_state(s) };
    with(instance, "fmi3FreeFMUState", |_| Ok(()))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    s: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    with(instance, "fmi3SerializedFMUStateSize", |_| {
        let bytes = state(s)?.to_bytes().len();
        // SAFETY: the importer's size.
        unsafe { put(size, bytes, "size") }
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    s: fmi3FMUState,
    serialized: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    with(instance, "fmi3SerializeFMUState", |_| {
        let bytes = state(s)?.to_bytes();
        if bytes.len() != size {
            return Err(FmuError::error(format!(
                "the serialised state has {} bytes, the buffer {size}",
                bytes.len()
            )));
        }
        // SAFETY: the importer's buffer of `size` bytes.
        unsafe { slice_mut(serialized, size, "serializedState")? }.copy_from_slice(&bytes);
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serialized: *const fmi3Byte,
    size: usize,
    s: *mut fmi3FMUState,
) -> fmi3Status {
    with(instance, "fmi3DeserializeFMUState", |c| {
        // SAFETY: the importer's buffer of `size` bytes; `s` points to its state pointer.
        unsafe { deserialise_into(c, slice(serialized, size, "serializedState")?, s) }
    })
}

/// Unknowns, knowns, seed and sensitivity.
type DerivativeArguments<'a> = (&'a [u32], &'a [u32], &'a [f64], &'a mut [f64]);

/// The arguments of fmi3GetDirectionalDerivative and fmi3GetAdjointDerivative as slices.
///
/// # Safety
/// The arrays hold the lengths given.
#[allow(clippy::too_many_arguments)]
unsafe fn derivative_arguments<'a>(
    unknowns: *const fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const fmi3ValueReference,
    n_knowns: usize,
    seed: *const fmi3Float64,
    n_seed: usize,
    sensitivity: *mut fmi3Float64,
    n_sensitivity: usize,
) -> Result<DerivativeArguments<'a>, FmuError> {
    // SAFETY: the caller's promise.
    unsafe {
        Ok((
            slice(unknowns, n_unknowns, "unknowns")?,
            slice(knowns, n_knowns, "knowns")?,
            slice(seed, n_seed, "seed")?,
            slice_mut(sensitivity, n_sensitivity, "sensitivity")?,
        ))
    }
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetDirectionalDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const fmi3ValueReference,
    n_knowns: usize,
    seed: *const fmi3Float64,
    n_seed: usize,
    sensitivity: *mut fmi3Float64,
    n_sensitivity: usize,
) -> fmi3Status {
    with(instance, "fmi3GetDirectionalDerivative", |c| {
        // SAFETY: the standard's arrays of the lengths given.
        let (unknowns, knowns, seed, out) = unsafe {
            derivative_arguments(
                unknowns,
                n_unknowns,
                knowns,
                n_knowns,
                seed,
                n_seed,
                sensitivity,
                n_sensitivity,
            )?
        };
        c.instance.directional_derivative(unknowns, knowns, seed, out)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetAdjointDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const fmi3ValueReference,
    n_knowns: usize,
    seed: *const fmi3Float64,
    n_seed: usize,
    sensitivity: *mut fmi3Float64,
    n_sensitivity: usize,
) -> fmi3Status {
    with(instance, "fmi3GetAdjointDerivative", |c| {
        // SAFETY: the standard's arrays of the lengths given.
        let (unknowns, knowns, seed, out) = unsafe {
            derivative_arguments(
                unknowns,
                n_unknowns,
                knowns,
                n_knowns,
                seed,
                n_seed,
                sensitivity,
                n_sensitivity,
            )?
        };
        c.instance.adjoint_derivative(unknowns, knowns, seed, out)
    })
}

/// The functions of clocks and configuration mode, which this model has none of.
macro_rules! not_offered {
    ($($name:ident($($arg:ident: $t:ty),*);)*) => {$(
        #[unsafe(no_mangle)]
        unsafe extern "C" fn $name(instance: fmi3Instance, $($arg: $t),*) -> fmi3Status {
            $(let _ = $arg;)*
            with(instance, stringify!($name), |_| {
                Err(FmuError::error("this model has no clocks, structural parameters or partitions"))
            })
        }
    )*};
}

not_offered! {
    fmi3EnterConfigurationMode();
    fmi3ExitConfigurationMode();
    fmi3GetIntervalDecimal(r: *const u32, n: usize, intervals: *mut f64, qualifiers: *mut c_int);
    fmi3GetIntervalFraction(r: *const u32, n: usize, counters: *mut u64, resolutions: *mut u64, qualifiers: *mut c_int);
    fmi3GetShiftDecimal(r: *const u32, n: usize, shifts: *mut f64);
    fmi3GetShiftFraction(r: *const u32, n: usize, counters: *mut u64, resolutions: *mut u64);
    fmi3SetIntervalDecimal(r: *const u32, n: usize, intervals: *const f64);
    fmi3SetIntervalFraction(r: *const u32, n: usize, counters: *const u64, resolutions: *const u64);
    fmi3SetShiftDecimal(r: *const u32, n: usize, shifts: *const f64);
    fmi3SetShiftFraction(r: *const u32, n: usize, counters: *const u64, resolutions: *const u64);
    fmi3ActivateModelPartition(clock: u32, activation_time: f64);
    fmi3GetOutputDerivatives(r: *const u32, n: usize, orders: *const i32, values: *mut f64, n_values: usize);
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3EvaluateDiscreteStates(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3EvaluateDiscreteStates", |_| Ok(()))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    discrete_states_need_update: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    nominals_changed: *mut fmi3Boolean,
    values_changed: *mut fmi3Boolean,
    next_event_time_defined: *mut fmi3Boolean,
    next_event_time: *mut fmi3Float64,
) -> fmi3Status {
    with(instance, "fmi3UpdateDiscreteStates", |c| {
        // Every switch the state calls for is made at once: nothing more to iterate.
        c.instance.new_discrete_states()?;
        // SAFETY: the importer's out-pointers.
        unsafe {
            put(discrete_states_need_update, false, "discreteStatesNeedUpdate")?;
            put(terminate_simulation, false, "terminateSimulation")?;
            put(nominals_changed, false, "nominalsOfContinuousStatesChanged")?;
            put(values_changed, false, "valuesOfContinuousStatesChanged")?;
            put(next_event_time_defined, false, "nextEventTimeDefined")?;
            put(next_event_time, 0.0, "nextEventTime")?;
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Model Exchange.

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3EnterContinuousTimeMode(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3EnterContinuousTimeMode", |c| c.instance.enter_continuous_time_mode())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    _no_set_prior: fmi3Boolean,
    enter_event_mode: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
) -> fmi3Status {
    with(instance, "fmi3CompletedIntegratorStep", |_| {
        // SAFETY: the importer's out-pointers.
        unsafe {
            put(enter_event_mode, false, "enterEventMode")?;
            put(terminate_simulation, false, "terminateSimulation")
        }
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    with(instance, "fmi3SetTime", |c| c.instance.set_time(time))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    x: *const fmi3Float64,
    nx: usize,
) -> fmi3Status {
    with(instance, "fmi3SetContinuousStates", |c| {
        // SAFETY: the importer's array of nx values.
        c.instance.set_continuous_states(unsafe { slice(x, nx, "continuousStates")? })
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nx: usize,
) -> fmi3Status {
    with(instance, "fmi3GetContinuousStateDerivatives", |c| {
        // SAFETY: the importer's array of nx values.
        c.instance.derivatives(unsafe { slice_mut(derivatives, nx, "derivatives")? })
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetEventIndicators(
    instance: fmi3Instance,
    indicators: *mut fmi3Float64,
    ni: usize,
) -> fmi3Status {
    with(instance, "fmi3GetEventIndicators", |c| {
        // SAFETY: the importer's array of ni values.
        c.instance.event_indicators(unsafe { slice_mut(indicators, ni, "eventIndicators")? })
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetContinuousStates(
    instance: fmi3Instance,
    x: *mut fmi3Float64,
    nx: usize,
) -> fmi3Status {
    with(instance, "fmi3GetContinuousStates", |c| {
        // SAFETY: the importer's array of nx values.
        c.instance.continuous_states(unsafe { slice_mut(x, nx, "continuousStates")? })
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: fmi3Instance,
    nominals: *mut fmi3Float64,
    nx: usize,
) -> fmi3Status {
    with(instance, "fmi3GetNominalsOfContinuousStates", |c| {
        // SAFETY: the importer's array of nx values.
        c.instance.nominals(unsafe { slice_mut(nominals, nx, "nominals")? })
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    n: *mut usize,
) -> fmi3Status {
    with(instance, "fmi3GetNumberOfEventIndicators", |c| {
        // SAFETY: the importer's out-pointer.
        unsafe { put(n, c.instance.event_indicator_count(), "nEventIndicators") }
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    n: *mut usize,
) -> fmi3Status {
    with(instance, "fmi3GetNumberOfContinuousStates", |c| {
        // SAFETY: the importer's out-pointer.
        unsafe { put(n, c.instance.state_count(), "nContinuousStates") }
    })
}

// ---------------------------------------------------------------------------------------------
// Co-Simulation.

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3EnterStepMode(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3EnterStepMode", |c| {
        if c.instance.mode() == Mode::Step {
            Ok(())
        } else {
            Err(FmuError::error("step mode follows initialisation here (no event mode)"))
        }
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    current_communication_point: fmi3Float64,
    communication_step_size: fmi3Float64,
    _no_set_prior: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut fmi3Float64,
) -> fmi3Status {
    with(instance, "fmi3DoStep", |c| {
        let result = c.instance.do_step(current_communication_point, communication_step_size);
        // SAFETY: the importer's out-pointers.
        unsafe {
            put(event_handling_needed, false, "eventHandlingNeeded")?;
            put(terminate_simulation, c.instance.finished(), "terminateSimulation")?;
            put(early_return, false, "earlyReturn")?;
            put(last_successful_time, c.instance.time(), "lastSuccessfulTime")?;
        }
        result
    })
}

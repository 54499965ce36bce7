//! FMI 2.0: `fmi2Functions.h` of the standard, Model Exchange and Co-Simulation.
#![allow(non_snake_case, non_camel_case_types)]

use std::ffi::{c_char, c_int, c_uint, c_void, CString};

use maglev_fmu::{FmuError, Interface};

use crate::common::{
    self, deserialise_into, free_state, none_of, slice, slice_mut, state, store_state, string,
    with, Fmi2Logger, Logger, Status, OK,
};

type fmi2Component = *mut c_void;
type fmi2ComponentEnvironment = *mut c_void;
type fmi2FMUstate = *mut c_void;
type fmi2ValueReference = c_uint;
type fmi2Real = f64;
type fmi2Integer = c_int;
type fmi2Boolean = c_int;
type fmi2String = *const c_char;
type fmi2Byte = c_char;
type fmi2Status = Status;

const TRUE: fmi2Boolean = 1;
const FALSE: fmi2Boolean = 0;

#[repr(C)]
struct fmi2CallbackFunctions {
    logger: Option<Fmi2Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>,
    component_environment: fmi2ComponentEnvironment,
}

#[repr(C)]
struct fmi2EventInfo {
    new_discrete_states_needed: fmi2Boolean,
    terminate_simulation: fmi2Boolean,
    nominals_of_continuous_states_changed: fmi2Boolean,
    values_of_continuous_states_changed: fmi2Boolean,
    next_event_time_defined: fmi2Boolean,
    next_event_time: fmi2Real,
}

// ---------------------------------------------------------------------------------------------
// Common functions.

#[unsafe(no_mangle)]
extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    _n_categories: usize,
    _categories: *const fmi2String,
) -> fmi2Status {
    with(c, "fmi2SetDebugLogging", |c| {
        c.logging_on = logging_on != FALSE;
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2Instantiate(
    instance_name: fmi2String,
    fmu_type: c_int,
    fmu_guid: fmi2String,
    fmu_resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    // SAFETY: the standard's strings are NUL-terminated or null.
    let name = unsafe { string(instance_name) }.unwrap_or("maglev");
    let name = CString::new(name).unwrap_or_default();
    let logger = if functions.is_null() {
        Logger::None
    } else {
        // SAFETY: a non-null callback structure is the importer's, valid for this call.
        let f = unsafe { &*functions };
        f.logger.map_or(Logger::None, |l| Logger::Fmi2(l, f.component_environment))
    };
    // SAFETY: as above.
    let (location, guid) = unsafe { (string(fmu_resource_location), string(fmu_guid)) };
    common::instantiate(name, logger, logging_on != FALSE, || {
        let interface = match fmu_type {
            0 => Interface::ModelExchange,
            1 => Interface::CoSimulation,
            other => return Err(FmuError::error(format!("unknown fmuType {other}"))),
        };
        let location = location.ok_or_else(|| FmuError::error("no resource location"))?;
        maglev_fmu::instantiate(location, guid.unwrap_or(""), interface)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    common::Component::free(c)
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    _stop_time_defined: fmi2Boolean,
    _stop_time: fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetupExperiment", |c| c.instance.setup_experiment(start_time))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterInitializationMode", |c| c.instance.enter_initialization())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2ExitInitializationMode", |c| c.instance.exit_initialization())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Terminate", |c| c.instance.terminate())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Reset", |c| c.instance.reset())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with(c, "fmi2GetReal", |c| {
        // SAFETY: the standard's arrays hold `nvr` values.
        let (vr, value) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        for (r, v) in vr.iter().zip(value) {
            *v = c.instance.get_real(*r)?;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with(c, "fmi2GetInteger", |c| {
        // SAFETY: the standard's arrays hold `nvr` values.
        let (vr, value) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        for (r, v) in vr.iter().zip(value) {
            let wide = c.instance.get_integer(*r)?;
            *v = fmi2Integer::try_from(wide)
                .map_err(|_| FmuError::error(format!("{wide} does not fit an fmi2Integer")))?;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2GetBoolean", |_| none_of("Boolean", nvr))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    with(c, "fmi2GetString", |_| none_of("String", nvr))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetReal", |c| {
        // SAFETY: the standard's arrays hold `nvr` values.
        let (vr, value) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        for (r, v) in vr.iter().zip(value) {
            c.instance.set_real(*r, *v)?;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with(c, "fmi2SetInteger", |c| {
        // SAFETY: the standard's arrays hold `nvr` values.
        let (vr, value) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        for (r, v) in vr.iter().zip(value) {
            c.instance.set_integer(*r, i64::from(*v))?;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2SetBoolean", |_| none_of("Boolean", nvr))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    with(c, "fmi2SetString", |_| none_of("String", nvr))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2GetFMUstate", |c| {
        let snapshot = c.instance.snapshot()?;
        // SAFETY: `s` points to an fmi2FMUstate: null, or one this library made.
        unsafe { store_state(s, snapshot) }
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2SetFMUstate", |c| c.instance.restore(state(s)?))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
    // The state is freed whatever the instance (a null one included): nothing leaks.
    // SAFETY: `s` points to null or a state this library made, freed once here.
    unsafe { free_state(s) };
    with(c, "fmi2FreeFMUstate", |_| Ok(()))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    s: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with(c, "fmi2SerializedFMUstateSize", |_| {
        let bytes = state(s)?.to_bytes();
        // SAFETY: the importer's size.
        let size = unsafe { slice_mut(size, 1, "size")? };
        size[0] = bytes.len();
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    s: fmi2FMUstate,
    serialized: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with(c, "fmi2SerializeFMUstate", |_| {
        let bytes = state(s)?.to_bytes();
        if bytes.len() != size {
            return Err(FmuError::error(format!(
                "the serialised state has {} bytes, the buffer {size}",
                bytes.len()
            )));
        }
        // SAFETY: the importer's buffer of `size` bytes.
        let out = unsafe { slice_mut(serialized as *mut u8, size, "serializedState")? };
        out.copy_from_slice(&bytes);
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serialized: *const fmi2Byte,
    size: usize,
    s: *mut fmi2FMUstate,
) -> fmi2Status {
    with(c, "fmi2DeSerializeFMUstate", |c| {
        // SAFETY: the importer's buffer of `size` bytes; `s` points to its state pointer.
        unsafe {
            let bytes = slice(serialized as *const u8, size, "serializedState")?;
            deserialise_into(c, bytes, s)
        }
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    unknowns: *const fmi2ValueReference,
    n_unknown: usize,
    knowns: *const fmi2ValueReference,
    n_known: usize,
    dv_known: *const fmi2Real,
    dv_unknown: *mut fmi2Real,
) -> fmi2Status {
    with(c, "fmi2GetDirectionalDerivative", |c| {
        // SAFETY: the standard's arrays hold n_unknown and n_known values.
        let (unknowns, knowns, seed, out) = unsafe {
            (
                slice(unknowns, n_unknown, "vUnknown_ref")?,
                slice(knowns, n_known, "vKnown_ref")?,
                slice(dv_known, n_known, "dvKnown")?,
                slice_mut(dv_unknown, n_unknown, "dvUnknown")?,
            )
        };
        c.instance.directional_derivative(unknowns, knowns, seed, out)
    })
}

// ---------------------------------------------------------------------------------------------
// Model Exchange.

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterEventMode", |c| c.instance.enter_event_mode())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2NewDiscreteStates(
    c: fmi2Component,
    info: *mut fmi2EventInfo,
) -> fmi2Status {
    with(c, "fmi2NewDiscreteStates", |c| {
        if info.is_null() {
            return Err(FmuError::error("a null event info"));
        }
        // Every switch the state calls for is made at once: nothing more to iterate.
        c.instance.new_discrete_states()?;
        // SAFETY: the importer's structure.
        unsafe {
            *info = fmi2EventInfo {
                new_discrete_states_needed: FALSE,
                terminate_simulation: FALSE,
                nominals_of_continuous_states_changed: FALSE,
                values_of_continuous_states_changed: FALSE,
                next_event_time_defined: FALSE,
                next_event_time: 0.0,
            }
        };
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterContinuousTimeMode", |c| c.instance.enter_continuous_time_mode())
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    _no_set_prior: fmi2Boolean,
    enter_event_mode: *mut fmi2Boolean,
    terminate_simulation: *mut fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2CompletedIntegratorStep", |_| {
        if enter_event_mode.is_null() || terminate_simulation.is_null() {
            return Err(FmuError::error("a null pointer for the results"));
        }
        // SAFETY: the importer's booleans.
        unsafe {
            *enter_event_mode = FALSE;
            *terminate_simulation = FALSE;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    with(c, "fmi2SetTime", |c| c.instance.set_time(time))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetContinuousStates(
    c: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    with(c, "fmi2SetContinuousStates", |c| {
        // SAFETY: the importer's array of nx values.
        let x = unsafe { slice(x, nx, "x")? };
        c.instance.set_continuous_states(x)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    with(c, "fmi2GetDerivatives", |c| {
        // SAFETY: the importer's array of nx values.
        let out = unsafe { slice_mut(derivatives, nx, "derivatives")? };
        c.instance.derivatives(out)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    indicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    with(c, "fmi2GetEventIndicators", |c| {
        // SAFETY: the importer's array of ni values.
        let out = unsafe { slice_mut(indicators, ni, "eventIndicators")? };
        c.instance.event_indicators(out)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    with(c, "fmi2GetContinuousStates", |c| {
        // SAFETY: the importer's array of nx values.
        let out = unsafe { slice_mut(x, nx, "x")? };
        c.instance.continuous_states(out)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    with(c, "fmi2GetNominalsOfContinuousStates", |c| {
        // SAFETY: the importer's array of nx values.
        let out = unsafe { slice_mut(x_nominal, nx, "x_nominal")? };
        c.instance.nominals(out)
    })
}

// ---------------------------------------------------------------------------------------------
// Co-Simulation.

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetRealInputDerivatives", |_| {
        none_of("interpolated input (canInterpolateInputs is false)", nvr)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    with(c, "fmi2GetRealOutputDerivatives", |_| {
        none_of("output derivative (maxOutputDerivativeOrder is 0)", nvr)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    current_communication_point: fmi2Real,
    communication_step_size: fmi2Real,
    _no_set_prior: fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2DoStep", |c| {
        c.instance.do_step(current_communication_point, communication_step_size)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2CancelStep", |_| {
        Err(FmuError::error("fmi2DoStep never returns fmi2Pending here: nothing to cancel"))
    })
}

/// fmi2StatusKind: fmi2DoStepStatus 0, fmi2PendingStatus 1, fmi2LastSuccessfulTime 2,
/// fmi2Terminated 3.
#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    kind: c_int,
    value: *mut fmi2Status,
) -> fmi2Status {
    with(c, "fmi2GetStatus", |_| {
        if value.is_null() || kind != 0 {
            return Err(FmuError::discard("only fmi2DoStepStatus is known"));
        }
        // SAFETY: the importer's status.
        unsafe { *value = OK };
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    kind: c_int,
    value: *mut fmi2Real,
) -> fmi2Status {
    with(c, "fmi2GetRealStatus", |c| {
        if value.is_null() || kind != 2 {
            return Err(FmuError::discard("only fmi2LastSuccessfulTime is known"));
        }
        // SAFETY: the importer's real.
        unsafe { *value = c.instance.time() };
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    _kind: c_int,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    with(c, "fmi2GetIntegerStatus", |_| Err(FmuError::discard("no integer status")))
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    kind: c_int,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2GetBooleanStatus", |c| {
        if value.is_null() || kind != 3 {
            return Err(FmuError::discard("only fmi2Terminated is known"));
        }
        let terminated = c.instance.finished() || c.instance.mode() == maglev_fmu::Mode::Terminated;
        // SAFETY: the importer's boolean.
        unsafe { *value = if terminated { TRUE } else { FALSE } };
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    _kind: c_int,
    _value: *mut fmi2String,
) -> fmi2Status {
    with(c, "fmi2GetStringStatus", |_| Err(FmuError::discard("no string status")))
}

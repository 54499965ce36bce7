//! FMI 2.0: `fmi2Functions.h` of the standard, Model Exchange and Co-Simulation.
#![allow(non_snake_case, non_camel_case_types)]

use maglev_fmu::{FmuError, Interface, Model, Severity, Snapshot};
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type fmi2Component = *mut c_void;
type fmi2ComponentEnvironment = *mut c_void;
type fmi2FMUstate = *mut c_void;
type fmi2ValueReference = c_uint;
type fmi2Real = f64;
type fmi2Integer = c_int;
type fmi2Boolean = c_int;
type fmi2String = *const c_char;
type fmi2Byte = c_char;
type fmi2Status = c_int;

const OK: fmi2Status = 0;
const DISCARD: fmi2Status = 2;
const ERROR: fmi2Status = 3;
const FATAL: fmi2Status = 4;

const TRUE: fmi2Boolean = 1;
const FALSE: fmi2Boolean = 0;

/// The importer's logger: printf-like (its format string is a message with no conversions).
type Logger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);

#[repr(C)]
struct fmi2CallbackFunctions {
    logger: Option<Logger>,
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

/// What an `fmi2Component` points to.
struct Component {
    instance: Box<dyn Model>,
    name: CString,
    logger: Option<Logger>,
    environment: fmi2ComponentEnvironment,
    logging_on: bool,
}

impl Component {
    /// Passes `message` to the importer's logger.
    fn log(&self, status: fmi2Status, message: &str) {
        log_to(self.logger, self.environment, &self.name, status, message);
    }
}

fn log_to(
    logger: Option<Logger>,
    environment: fmi2ComponentEnvironment,
    name: &CStr,
    status: fmi2Status,
    message: &str,
) {
    let Some(logger) = logger else { return };
    let category = match status {
        OK => c"logAll",
        DISCARD => c"logStatusDiscard",
        _ => c"logStatusError",
    };
    // The message is the format string itself, its '%' doubled: printf-like importers print
    // it as is, and those that take it as text (FMPy's Python callbacks) read it whole.
    let text = CString::new(message.replace('\0', " ").replace('%', "%%")).unwrap_or_default();
    // SAFETY: the importer gave this function for exactly this call; every string passed is
    // NUL-terminated and lives until it returns, and the format has no conversions.
    unsafe { logger(environment, name.as_ptr(), status, category.as_ptr(), text.as_ptr()) };
}

fn status_of(e: &FmuError) -> fmi2Status {
    match e.severity {
        Severity::Discard => DISCARD,
        Severity::Error => ERROR,
    }
}

/// Runs `f` on the instance behind `c`: null refused, failures logged, panics caught.
fn with(
    c: fmi2Component,
    call: &str,
    f: impl FnOnce(&mut Component) -> Result<(), FmuError>,
) -> fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: a non-null component is one `fmi2Instantiate` made with `Box::into_raw` and
    // `fmi2FreeInstance` has not freed (the standard forbids calls after that); the importer
    // makes no two calls on one instance at once.
    let component = unsafe { &mut *(c as *mut Component) };
    match catch_unwind(AssertUnwindSafe(|| f(component))) {
        Ok(Ok(())) => OK,
        Ok(Err(e)) => {
            let status = status_of(&e);
            component.log(status, &format!("{call}: {}", e.message));
            status
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("a panic");
            component.log(FATAL, &format!("{call}: internal error: {what}"));
            FATAL
        }
    }
}

/// The slice of `n` values at `p` (empty for n = 0, whatever `p`).
///
/// # Safety
/// `p` must point to `n` initialised values that outlive the returned slice.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], FmuError> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(FmuError::error(format!("{what}: a null pointer for {n} values")));
    }
    // SAFETY: the caller's promise.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// As [`slice`], writable.
///
/// # Safety
/// `p` must point to room for `n` values, not otherwise referenced while the slice lives.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], FmuError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(FmuError::error(format!("{what}: a null pointer for {n} values")));
    }
    // SAFETY: the caller's promise.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The string at `s`, if not null.
///
/// # Safety
/// A non-null `s` must be NUL-terminated.
unsafe fn string<'a>(s: fmi2String) -> Option<&'a str> {
    if s.is_null() {
        None
    } else {
        // SAFETY: the caller's promise.
        unsafe { CStr::from_ptr(s) }.to_str().ok()
    }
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
    let (logger, environment) = if functions.is_null() {
        (None, std::ptr::null_mut())
    } else {
        // SAFETY: a non-null callback structure is the importer's, valid for this call.
        let f = unsafe { &*functions };
        (f.logger, f.component_environment)
    };
    let fail = |message: String| {
        log_to(logger, environment, &name, ERROR, &format!("fmi2Instantiate: {message}"));
        std::ptr::null_mut()
    };
    let made = catch_unwind(AssertUnwindSafe(|| {
        let interface = match fmu_type {
            0 => Interface::ModelExchange,
            1 => Interface::CoSimulation,
            other => return Err(FmuError::error(format!("unknown fmuType {other}"))),
        };
        // SAFETY: as above.
        let location = unsafe { string(fmu_resource_location) }
            .ok_or_else(|| FmuError::error("no resource location"))?;
        // SAFETY: as above.
        let guid = unsafe { string(fmu_guid) }.unwrap_or("");
        maglev_fmu::instantiate(location, guid, interface)
    }));
    match made {
        Ok(Ok(instance)) => {
            let component = Component {
                instance,
                name: name.clone(),
                logger,
                environment,
                logging_on: logging_on != FALSE,
            };
            Box::into_raw(Box::new(component)) as fmi2Component
        }
        Ok(Err(e)) => fail(e.message),
        Err(_) => fail("internal error".to_string()),
    }
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: made by `fmi2Instantiate` with `Box::into_raw`, freed only here, once.
    let component = unsafe { Box::from_raw(c as *mut Component) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(component)));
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

fn none_of(kind: &str, n: usize) -> Result<(), FmuError> {
    if n == 0 {
        Ok(())
    } else {
        Err(FmuError::error(format!("this model has no {kind} variables")))
    }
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
unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2GetFMUstate", |c| {
        if state.is_null() {
            return Err(FmuError::error("a null pointer for the state"));
        }
        let snapshot = c.instance.snapshot()?;
        // SAFETY: `state` points to an fmi2FMUstate: null, or one this library made.
        unsafe {
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(snapshot)) as fmi2FMUstate;
            } else {
                *((*state) as *mut Snapshot) = snapshot;
            }
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2SetFMUstate", |c| {
        if state.is_null() {
            return Err(FmuError::error("a null state"));
        }
        // SAFETY: a state this library made by fmi2GetFMUstate or fmi2DeSerializeFMUstate.
        let snapshot = unsafe { &*(state as *const Snapshot) };
        c.instance.restore(snapshot)
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2FreeFMUstate", |_| {
        if state.is_null() {
            return Ok(());
        }
        // SAFETY: `state` points to null or a state this library made, freed once here.
        unsafe {
            if !(*state).is_null() {
                drop(Box::from_raw((*state) as *mut Snapshot));
                *state = std::ptr::null_mut();
            }
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with(c, "fmi2SerializedFMUstateSize", |_| {
        if state.is_null() || size.is_null() {
            return Err(FmuError::error("a null state or size"));
        }
        // SAFETY: a state this library made; `size` is the importer's.
        unsafe { *size = (*(state as *const Snapshot)).to_bytes().len() };
        Ok(())
    })
}

#[unsafe(no_mangle)]
unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    serialized: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with(c, "fmi2SerializeFMUstate", |_| {
        if state.is_null() {
            return Err(FmuError::error("a null state"));
        }
        // SAFETY: a state this library made.
        let bytes = unsafe { (*(state as *const Snapshot)).to_bytes() };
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
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    with(c, "fmi2DeSerializeFMUstate", |c| {
        if state.is_null() {
            return Err(FmuError::error("a null pointer for the state"));
        }
        // SAFETY: the importer's buffer of `size` bytes.
        let bytes = unsafe { slice(serialized as *const u8, size, "serializedState")? };
        let snapshot = Snapshot::from_bytes(bytes)?;
        // A state of another model is refused here, not when it is set.
        let current = c.instance.snapshot()?;
        c.instance.restore(&snapshot)?;
        c.instance.restore(&current)?;
        // SAFETY: `state` points to an fmi2FMUstate the importer owns.
        unsafe {
            if !(*state).is_null() {
                drop(Box::from_raw((*state) as *mut Snapshot));
            }
            *state = Box::into_raw(Box::new(snapshot)) as fmi2FMUstate;
        }
        Ok(())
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

//! What the functions of both versions share: the instance behind the importer's pointer,
//! the logger, and the checked views of the importer's arrays and strings.

use std::collections::BTreeSet;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;

use maglev_fmu::{FmuError, Model, Severity};

/// A status of either version (`fmi2Status` and `fmi3Status` number alike).
pub type Status = c_int;
pub const OK: Status = 0;
pub const DISCARD: Status = 2;
pub const ERROR: Status = 3;
pub const FATAL: Status = 4;

/// FMI 2's logger: printf-like (its format string is a message with no conversions).
pub type Fmi2Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...);

/// FMI 3's logger: the message as text.
pub type Fmi3Logger = unsafe extern "C" fn(*mut c_void, Status, *const c_char, *const c_char);

/// Where an instance's messages go.
#[derive(Clone, Copy)]
pub enum Logger {
    /// None given.
    None,
    /// FMI 2's callback and its component environment.
    Fmi2(Fmi2Logger, *mut c_void),
    /// FMI 3's callback and its instance environment.
    Fmi3(Fmi3Logger, *mut c_void),
}

impl Logger {
    /// Passes `message` with `status` to the importer.
    pub fn log(self, name: &CStr, status: Status, message: &str) {
        let category = match status {
            OK => c"logAll",
            DISCARD => c"logStatusDiscard",
            FATAL => c"logStatusFatal",
            _ => c"logStatusError",
        };
        // FMI 2's message is a format string: its '%' doubled, printf-like importers print it
        // as is, and those that take it as text (FMPy's Python callbacks) read it whole.
        let text = |m: &str| CString::new(m.replace('\0', " ")).unwrap_or_default();
        match self {
            Logger::None => {}
            Logger::Fmi2(logger, environment) => {
                let text = text(&message.replace('%', "%%"));
                // SAFETY: the importer gave this function for exactly this call; every string
                // passed is NUL-terminated and lives until it returns, and the format has no
                // conversions.
                unsafe {
                    logger(environment, name.as_ptr(), status, category.as_ptr(), text.as_ptr())
                };
            }
            Logger::Fmi3(logger, environment) => {
                let text = text(message);
                // SAFETY: as above.
                unsafe { logger(environment, status, category.as_ptr(), text.as_ptr()) };
            }
        }
    }
}

/// The addresses of the live instances and FMU states this library made: a pointer is
/// followed only if it is one of them, so a foreign, freed or forged pointer gets an error
/// status, not undefined behaviour. (The one state shared by the instances of a process; it
/// holds addresses, nothing of a model.)
static LIVE_INSTANCES: Mutex<BTreeSet<usize>> = Mutex::new(BTreeSet::new());
static LIVE_STATES: Mutex<BTreeSet<usize>> = Mutex::new(BTreeSet::new());

fn registry(set: &Mutex<BTreeSet<usize>>) -> std::sync::MutexGuard<'_, BTreeSet<usize>> {
    // A panic while the lock was held cannot leave the set half-changed (one insert or
    // remove), so a poisoned lock is still a good set.
    set.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn is_live(set: &Mutex<BTreeSet<usize>>, p: *const c_void) -> bool {
    registry(set).contains(&(p as usize))
}

/// What an `fmi2Component` or `fmi3Instance` points to.
pub struct Component {
    pub instance: Box<dyn Model>,
    pub name: CString,
    pub logger: Logger,
    pub logging_on: bool,
}

impl Component {
    /// The component on the heap, as the importer's pointer.
    pub fn into_raw(self) -> *mut c_void {
        let p = Box::into_raw(Box::new(self)) as *mut c_void;
        registry(&LIVE_INSTANCES).insert(p as usize);
        p
    }

    /// Frees a component made by [`Component::into_raw`]; any other pointer (null, foreign,
    /// freed before) is left alone.
    pub fn free(c: *mut c_void) {
        if !registry(&LIVE_INSTANCES).remove(&(c as usize)) {
            return;
        }
        // SAFETY: `c` was live: made by `into_raw` and not freed since (just unregistered, so
        // freed once).
        let component = unsafe { Box::from_raw(c as *mut Component) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(component)));
    }
}

fn status_of(e: &FmuError) -> Status {
    match e.severity {
        Severity::Discard => DISCARD,
        Severity::Error => ERROR,
    }
}

/// Makes an instance, logging why it could not be made (and catching a panic).
pub fn instantiate(
    name: CString,
    logger: Logger,
    logging_on: bool,
    make: impl FnOnce() -> Result<Box<dyn Model>, FmuError>,
) -> *mut c_void {
    match catch_unwind(AssertUnwindSafe(make)) {
        Ok(Ok(instance)) => Component { instance, name, logger, logging_on }.into_raw(),
        Ok(Err(e)) => {
            logger.log(&name, ERROR, &format!("instantiate: {}", e.message));
            std::ptr::null_mut()
        }
        Err(_) => {
            logger.log(&name, FATAL, "instantiate: internal error");
            std::ptr::null_mut()
        }
    }
}

/// Runs `f` on the instance behind `c`: null refused, failures logged, panics caught.
pub fn with(
    c: *mut c_void,
    call: &str,
    f: impl FnOnce(&mut Component) -> Result<(), FmuError>,
) -> Status {
    if !is_live(&LIVE_INSTANCES, c) {
        return ERROR;
    }
    // SAFETY: a live instance is one `instantiate` made with `Box::into_raw` and not freed;
    // the importer makes no two calls on one instance at once (the standard's rule), so no
    // other reference to it exists during this call.
    let component = unsafe { &mut *(c as *mut Component) };
    match catch_unwind(AssertUnwindSafe(|| f(component))) {
        Ok(Ok(())) => OK,
        Ok(Err(e)) => {
            let status = status_of(&e);
            component.logger.log(&component.name, status, &format!("{call}: {}", e.message));
            status
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("a panic");
            let message = format!("{call}: internal error: {what}");
            component.logger.log(&component.name, FATAL, &message);
            FATAL
        }
    }
}

/// The slice of `n` values at `p` (empty for n = 0, whatever `p`).
///
/// # Safety
/// `p` must point to `n` initialised values that outlive the returned slice.
pub unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], FmuError> {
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
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], FmuError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(FmuError::error(format!("{what}: a null pointer for {n} values")));
    }
    // SAFETY: the caller's promise.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The string at `s`, if not null and UTF-8.
///
/// # Safety
/// A non-null `s` must be NUL-terminated.
pub unsafe fn string<'a>(s: *const c_char) -> Option<&'a str> {
    if s.is_null() {
        None
    } else {
        // SAFETY: the caller's promise.
        unsafe { CStr::from_ptr(s) }.to_str().ok()
    }
}

/// Ok for none of them, else the error that the model has no variables of `kind`.
pub fn none_of(kind: &str, n: usize) -> Result<(), FmuError> {
    if n == 0 {
        Ok(())
    } else {
        Err(FmuError::error(format!("this model has no {kind} variables")))
    }
}

/// The snapshot behind an FMU state pointer, kept in a box.
pub type Snapshot = maglev_fmu::Snapshot;

/// Stores `snapshot` at `*state`: in the box already there (if it is a live state of this
/// library), or a new one.
///
/// # Safety
/// `state` is null or points to a writable state pointer.
pub unsafe fn store_state(state: *mut *mut c_void, snapshot: Snapshot) -> Result<(), FmuError> {
    if state.is_null() {
        return Err(FmuError::error("a null pointer for the state"));
    }
    // SAFETY: the caller's promise.
    let slot = unsafe { &mut *state };
    if is_live(&LIVE_STATES, *slot) {
        // SAFETY: a live state is a box this library made and has not freed.
        unsafe { *(*slot as *mut Snapshot) = snapshot };
    } else {
        let p = Box::into_raw(Box::new(snapshot)) as *mut c_void;
        registry(&LIVE_STATES).insert(p as usize);
        *slot = p;
    }
    Ok(())
}

/// The snapshot behind a state pointer, if it is a live state of this library.
pub fn state<'a>(state: *mut c_void) -> Result<&'a Snapshot, FmuError> {
    if !is_live(&LIVE_STATES, state) {
        return Err(FmuError::error("not a state of this FMU (null, freed or foreign)"));
    }
    // SAFETY: a live state is a box this library made and has not freed; the importer does
    // not free it during the call that reads it.
    Ok(unsafe { &*(state as *const Snapshot) })
}

/// Frees the live state at `*state` and nulls it; anything else is left alone.
///
/// # Safety
/// `state` is null or points to a readable and writable state pointer.
pub unsafe fn free_state(state: *mut *mut c_void) {
    if state.is_null() {
        return;
    }
    // SAFETY: the caller's promise.
    let slot = unsafe { &mut *state };
    if registry(&LIVE_STATES).remove(&(*slot as usize)) {
        // SAFETY: it was live (made here, not freed), and is freed once: just unregistered.
        drop(unsafe { Box::from_raw(*slot as *mut Snapshot) });
        *slot = std::ptr::null_mut();
    }
}

/// A state from serialised bytes, stored at `*state` (checked against the instance first).
///
/// # Safety
/// As [`store_state`].
pub unsafe fn deserialise_into(
    c: &mut Component,
    bytes: &[u8],
    state: *mut *mut c_void,
) -> Result<(), FmuError> {
    let snapshot = Snapshot::from_bytes(bytes)?;
    // A state of another model is refused here, not when it is set.
    c.instance.check_snapshot(&snapshot)?;
    // SAFETY: the caller's promise.
    unsafe { store_state(state, snapshot) }
}

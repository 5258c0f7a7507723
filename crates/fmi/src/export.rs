//! The C boundary: one generic function per FMI 2.0 entry point, instantiated for a unit
//! by [`export_fmu!`](crate::export_fmu). Each checks its pointers, catches every panic
//! (FMI-NOTES.md: a panic across `extern "C"` aborts the host) and turns failures into a
//! status plus a message through the host's logger.
#![allow(clippy::missing_safety_doc)] // The safety contract of every function is the FMI 2.0 standard's.

use std::ffi::CStr;
use std::os::raw::{c_char, c_int};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::ffi::*;
use crate::instance::{panic_message, CallResult, HostLogger, Instance};
use crate::state::Snapshot;
use crate::unit::{CoSimUnit, InstanceContext};

/// What an `fmi2Component` points to. The magic number catches a pointer that is not one
/// of ours (another FMU's, or a freed one still holding our pattern is not caught).
struct Component<U: CoSimUnit> {
    magic: u64,
    instance: Instance<U>,
}

const COMPONENT_MAGIC: u64 = 0x5642_5757_434f_4d50; // "VBWWCOMP"

/// Reads a C string argument that may be NULL.
unsafe fn opt_str<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        // SAFETY: FMI requires string arguments to be NUL-terminated; the pointer is non-NULL.
        unsafe { CStr::from_ptr(p) }.to_str().ok()
    }
}

/// Decodes the `file:` URI of the resources folder (FMI 2.0 §2.1.5, fmi2Instantiate:
/// `fmuResourceLocation` is an RFC 3986 URI; RFC 8089 file URIs): `file:///abs/path`,
/// `file://localhost/abs/path` or `file:/abs/path`, with %-escapes. The error says why the
/// text is not such a URI.
pub fn resources_path(uri: &str) -> Result<PathBuf, String> {
    let rest = if let Some(rest) = uri.strip_prefix("file://") {
        // An authority follows "//": empty or "localhost" is this machine (RFC 8089 §2).
        let rest = rest.strip_prefix("localhost").unwrap_or(rest);
        if !rest.starts_with('/') {
            let host = rest.split('/').next().unwrap_or(rest);
            return Err(format!(
                "names the host '{host}'; only a local file: URI (file:///path) can be read"
            ));
        }
        rest
    } else if let Some(rest) = uri.strip_prefix("file:") {
        if !rest.starts_with('/') {
            return Err(
                "is a relative file: URI; an absolute path is needed (file:///path)".into(),
            );
        }
        rest
    } else {
        return Err("is not a file: URI (expected file:///absolute/path/to/resources)".into());
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let digits = bytes
                .get(i + 1..i + 3)
                .filter(|d| d.iter().all(u8::is_ascii_hexdigit))
                .and_then(|d| std::str::from_utf8(d).ok());
            let Some(byte) = digits.and_then(|d| u8::from_str_radix(d, 16).ok()) else {
                return Err(format!(
                    "has a bad %-escape at byte {i} (a '%' must be followed by two hex digits)"
                ));
            };
            out.push(byte);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    if out.contains(&0) {
        return Err("decodes to a path with a NUL byte".into());
    }
    use std::os::unix::ffi::OsStringExt;
    Ok(PathBuf::from(std::ffi::OsString::from_vec(out)))
}

/// The resources folder an instance reads, from `fmi2Instantiate`'s `fmuResourceLocation`.
/// Every vbww FMU is packed with a `resources/` folder, so a location that is given must
/// name a readable folder: a wrong one would silently replace the packed configuration by
/// the built-in defaults. NULL is allowed (some hosts pass it for an FMU they believe has
/// no resources) and means the defaults, with a warning through the host's logger.
///
/// SAFETY: `location` is NULL or a NUL-terminated string (FMI 2.0 §2.1.5).
unsafe fn resources_folder(
    location: fmi2String,
    logger: &HostLogger,
) -> Result<Option<PathBuf>, String> {
    if location.is_null() {
        logger.log(
            fmi2Status::fmi2Warning,
            "logStatusWarning",
            "fmi2Instantiate: fmuResourceLocation is NULL, so no resources/ configuration is \
             read: the unit runs with its built-in defaults",
        );
        return Ok(None);
    }
    // SAFETY: non-NULL and NUL-terminated (the caller's contract).
    let raw = unsafe { CStr::from_ptr(location) };
    let Ok(uri) = raw.to_str() else {
        return Err(format!(
            "fmuResourceLocation {raw:?} is not UTF-8 text (a URI is ASCII; escape other bytes as %XX)"
        ));
    };
    let path = resources_path(uri).map_err(|why| format!("fmuResourceLocation '{uri}' {why}"))?;
    match std::fs::read_dir(&path) {
        Ok(_) => Ok(Some(path)),
        Err(e) => Err(format!(
            "fmuResourceLocation '{uri}' names {}, which is not a readable folder ({e}); this \
             FMU's configuration lives in its resources/ folder, so it refuses to run on \
             built-in defaults",
            path.display()
        )),
    }
}

/// Runs `f` on the instance behind `c`; logs and returns the failure status if it fails.
unsafe fn with_instance<U: CoSimUnit>(
    c: fmi2Component,
    f: impl FnOnce(&mut Instance<U>) -> CallResult,
) -> fmi2Status {
    if c.is_null() {
        return fmi2Status::fmi2Error;
    }
    // SAFETY: a non-NULL fmi2Component comes from our fmi2Instantiate (FMI 2.0 contract);
    // we check the magic before touching anything else.
    let component = unsafe { &mut *(c as *mut Component<U>) };
    if component.magic != COMPONENT_MAGIC {
        return fmi2Status::fmi2Error;
    }
    let instance = &mut component.instance;
    match catch_unwind(AssertUnwindSafe(|| f(instance))) {
        Ok(Ok(status)) => status,
        Ok(Err(failure)) => {
            let category = if failure.status == fmi2Status::fmi2Fatal {
                "logStatusFatal"
            } else {
                "logStatusError"
            };
            instance
                .logger
                .log(failure.status, category, &failure.message);
            instance.fail(&failure);
            failure.status
        }
        Err(payload) => {
            let message = format!(
                "internal error (panic in the FMI glue): {}",
                panic_message(&payload)
            );
            instance
                .logger
                .log(fmi2Status::fmi2Fatal, "logStatusFatal", &message);
            fmi2Status::fmi2Fatal
        }
    }
}

/// Checks an (array, length) argument pair and makes a slice of it.
unsafe fn slice<'a, T>(
    p: *const T,
    n: usize,
    what: &str,
) -> Result<&'a [T], crate::instance::Failure> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(crate::instance::Failure::refused(format!(
            "NULL pointer passed for {what} (with {n} elements)"
        )));
    }
    // SAFETY: the FMI caller guarantees `p` points to `n` elements; checked non-NULL.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

unsafe fn slice_mut<'a, T>(
    p: *mut T,
    n: usize,
    what: &str,
) -> Result<&'a mut [T], crate::instance::Failure> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(crate::instance::Failure::refused(format!(
            "NULL pointer passed for {what} (with {n} elements)"
        )));
    }
    // SAFETY: the FMI caller guarantees `p` points to `n` writable elements; non-NULL.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

fn null_failure(what: &str) -> crate::instance::Failure {
    crate::instance::Failure::refused(format!("NULL pointer passed for {what}"))
}

pub fn types_platform() -> *const c_char {
    TYPES_PLATFORM.as_ptr() as *const c_char
}

pub fn version() -> *const c_char {
    VERSION.as_ptr() as *const c_char
}

pub unsafe fn instantiate<U: CoSimUnit>(
    instance_name: fmi2String,
    // The C enum arrives as an int: any value can (FMI 2.0 §2.1.5, fmi2Instantiate).
    fmu_type: c_int,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `functions` is either NULL or points to the host's callback struct.
        let callbacks = if functions.is_null() {
            None
        } else {
            // SAFETY: `functions` is non-NULL here and points to the host's callback struct.
            Some(unsafe { *functions })
        };
        let (logger_fn, env) = callbacks.map_or((None, std::ptr::null_mut()), |f| {
            (f.logger, f.componentEnvironment)
        });
        // SAFETY: string arguments are NUL-terminated or NULL (FMI 2.0 section 2.1.5).
        let name = unsafe { opt_str(instance_name) }.unwrap_or("").to_string();
        let logger = HostLogger::new(logger_fn, env, &name, logging_on != fmi2False);
        let fail = |logger: HostLogger, message: String| {
            logger.log(
                fmi2Status::fmi2Error,
                "logStatusError",
                &format!("fmi2Instantiate: {message}"),
            );
            std::ptr::null_mut()
        };
        if instance_name.is_null() || name.is_empty() {
            return fail(logger, "instanceName is NULL or empty".into());
        }
        match fmi2Type::from_c(fmu_type) {
            Some(fmi2Type::fmi2CoSimulation) => {}
            Some(fmi2Type::fmi2ModelExchange) => {
                return fail(
                    logger,
                    "this FMU implements Co-Simulation only (fmuType = fmi2ModelExchange)".into(),
                )
            }
            None => {
                return fail(
                    logger,
                    format!(
                        "fmuType = {fmu_type} is not an fmi2Type (allowed: 0 fmi2ModelExchange, \
                         1 fmi2CoSimulation)"
                    ),
                )
            }
        }
        // SAFETY: as above.
        let Some(guid) = (unsafe { opt_str(guid) }) else {
            return fail(logger, "fmuGUID is NULL".into());
        };
        // SAFETY: as above.
        let resources = match unsafe { resources_folder(resource_location, &logger) } {
            Ok(resources) => resources,
            Err(message) => return fail(logger, message),
        };
        let context = InstanceContext {
            instance_name: name,
            resources,
        };
        match Instance::<U>::new(logger, context, guid) {
            Ok(instance) => {
                instance
                    .logger
                    .log(fmi2Status::fmi2OK, "logEvents", "instantiated");
                Box::into_raw(Box::new(Component {
                    magic: COMPONENT_MAGIC,
                    instance,
                })) as fmi2Component
            }
            Err((logger, message)) => fail(logger, message),
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

pub unsafe fn free_instance<U: CoSimUnit>(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: non-NULL components come from fmi2Instantiate's Box::into_raw.
        let component = unsafe { &mut *(c as *mut Component<U>) };
        if component.magic != COMPONENT_MAGIC {
            return;
        }
        component.magic = 0;
        // SAFETY: the pointer is ours (magic checked) and the host frees it once.
        drop(unsafe { Box::from_raw(c as *mut Component<U>) });
    }));
}

pub unsafe fn set_debug_logging<U: CoSimUnit>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            let list = slice(categories, n, "categories")?;
            let mut names = Vec::with_capacity(n);
            for &p in list {
                names.push(opt_str(p).ok_or_else(|| null_failure("a category name"))?);
            }
            inst.logger
                .set_debug_logging(logging_on != fmi2False, &names)
                .map(|_| fmi2Status::fmi2OK)
                .map_err(|m| crate::instance::Failure::refused(format!("fmi2SetDebugLogging: {m}")))
        })
    }
}

pub unsafe fn setup_experiment<U: CoSimUnit>(
    c: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: fmi2Real,
    start: fmi2Real,
    stop_defined: fmi2Boolean,
    stop: fmi2Real,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            inst.setup_experiment(
                (tolerance_defined != fmi2False).then_some(tolerance),
                start,
                (stop_defined != fmi2False).then_some(stop),
            )
        })
    }
}

pub unsafe fn enter_initialization_mode<U: CoSimUnit>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe { with_instance::<U>(c, |inst| inst.enter_initialization_mode()) }
}

pub unsafe fn exit_initialization_mode<U: CoSimUnit>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe { with_instance::<U>(c, |inst| inst.exit_initialization_mode()) }
}

pub unsafe fn terminate<U: CoSimUnit>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe { with_instance::<U>(c, |inst| inst.terminate()) }
}

pub unsafe fn reset<U: CoSimUnit>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe { with_instance::<U>(c, |inst| inst.reset()) }
}

pub unsafe fn get_real<U: CoSimUnit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            inst.get_real(slice(vr, n, "vr")?, slice_mut(value, n, "value")?)
        })
    }
}

pub unsafe fn get_integer<U: CoSimUnit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            inst.get_integer(slice(vr, n, "vr")?, slice_mut(value, n, "value")?)
        })
    }
}

pub unsafe fn get_boolean<U: CoSimUnit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            let out = slice_mut(value, n, "value")?;
            let mut tmp = vec![false; n];
            let status = inst.get_boolean(slice(vr, n, "vr")?, &mut tmp)?;
            for (o, b) in out.iter_mut().zip(tmp) {
                *o = b as fmi2Boolean;
            }
            Ok(status)
        })
    }
}

pub unsafe fn get_string<U: CoSimUnit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            inst.get_string(slice(vr, n, "vr")?, slice_mut(value, n, "value")?)
        })
    }
}

pub unsafe fn set_real<U: CoSimUnit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            inst.set_real(slice(vr, n, "vr")?, slice(value, n, "value")?)
        })
    }
}

pub unsafe fn set_integer<U: CoSimUnit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            inst.set_integer(slice(vr, n, "vr")?, slice(value, n, "value")?)
        })
    }
}

pub unsafe fn set_boolean<U: CoSimUnit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            let values: Vec<bool> = slice(value, n, "value")?
                .iter()
                .map(|&b| b != fmi2False)
                .collect();
            inst.set_boolean(slice(vr, n, "vr")?, &values)
        })
    }
}

pub unsafe fn set_string<U: CoSimUnit>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            let mut values = Vec::with_capacity(n);
            for &p in slice(value, n, "value")? {
                let s = opt_str(p)
                    .ok_or_else(|| null_failure("a String value (or it is not UTF-8)"))?;
                values.push(s.to_string());
            }
            inst.set_string(slice(vr, n, "vr")?, &values)
        })
    }
}

pub unsafe fn get_fmu_state<U: CoSimUnit>(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            if state.is_null() {
                return Err(null_failure("FMUstate"));
            }
            let existing = *state as *mut Snapshot;
            if existing.is_null() {
                let snapshot = inst.get_state(None)?.expect("a new snapshot");
                *state = Box::into_raw(snapshot) as fmi2FMUstate;
            } else {
                // SAFETY: a non-NULL handle comes from our fmi2GetFMUstate/fmi2DeSerializeFMUstate.
                inst.get_state(Some(&mut *existing))?;
            }
            Ok(fmi2Status::fmi2OK)
        })
    }
}

pub unsafe fn set_fmu_state<U: CoSimUnit>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            if state.is_null() {
                return Err(null_failure("FMUstate"));
            }
            // SAFETY: the handle comes from our fmi2GetFMUstate/fmi2DeSerializeFMUstate.
            inst.set_state(&*(state as *const Snapshot))
        })
    }
}

pub unsafe fn free_fmu_state<U: CoSimUnit>(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |_inst| {
            if state.is_null() {
                return Err(null_failure("FMUstate"));
            }
            let p = *state as *mut Snapshot;
            if !p.is_null() {
                // SAFETY: our handles are Box<Snapshot>; the host frees each once.
                drop(Box::from_raw(p));
                *state = std::ptr::null_mut();
            }
            Ok(fmi2Status::fmi2OK)
        })
    }
}

pub unsafe fn serialized_fmu_state_size<U: CoSimUnit>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            if state.is_null() || size.is_null() {
                return Err(null_failure("FMUstate or size"));
            }
            // SAFETY: see set_fmu_state.
            *size = inst.serialized_size(&*(state as *const Snapshot));
            Ok(fmi2Status::fmi2OK)
        })
    }
}

pub unsafe fn serialize_fmu_state<U: CoSimUnit>(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            if state.is_null() {
                return Err(null_failure("FMUstate"));
            }
            let out = slice_mut(bytes as *mut u8, size, "serializedState")?;
            // SAFETY: see set_fmu_state.
            inst.serialize(&*(state as *const Snapshot), out)
        })
    }
}

pub unsafe fn deserialize_fmu_state<U: CoSimUnit>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            if state.is_null() {
                return Err(null_failure("FMUstate"));
            }
            let blob = slice(bytes as *const u8, size, "serializedState")?;
            let snapshot = inst.deserialize(blob)?;
            let old = *state as *mut Snapshot;
            if !old.is_null() {
                // SAFETY: a non-NULL handle passed in is one of ours; FMI lets us reuse it.
                drop(Box::from_raw(old));
            }
            *state = Box::into_raw(snapshot) as fmi2FMUstate;
            Ok(fmi2Status::fmi2OK)
        })
    }
}

/// An entry point this FMU does not support: `fmi2Error` with a message naming it.
pub unsafe fn unsupported<U: CoSimUnit>(c: fmi2Component, function: &str, why: &str) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |_| {
            Err(crate::instance::Failure::refused(format!(
                "{function} is not supported: {why}"
            )))
        })
    }
}

pub unsafe fn do_step<U: CoSimUnit>(
    c: fmi2Component,
    current: fmi2Real,
    step: fmi2Real,
    _no_prior: fmi2Boolean,
) -> fmi2Status {
    // noSetFMUStatePriorToCurrentPoint is ignored: we keep no history beyond the handles
    // the master owns, so there is nothing to drop.
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe { with_instance::<U>(c, |inst| inst.do_step(current, step)) }
}

pub unsafe fn get_status<U: CoSimUnit>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |_| {
            if value.is_null() {
                return Err(null_failure("value"));
            }
            if kind == fmi2DoStepStatus {
                // doStep is synchronous: it never stays pending.
                *value = fmi2Status::fmi2OK;
                return Ok(fmi2Status::fmi2OK);
            }
            Err(crate::instance::Failure {
                status: fmi2Status::fmi2Discard,
                message: format!(
                    "fmi2GetStatus: status kind {kind} is not provided (doStep is synchronous)"
                ),
                unit_failed: false,
            })
        })
    }
}

pub unsafe fn get_real_status<U: CoSimUnit>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            if value.is_null() {
                return Err(null_failure("value"));
            }
            if kind == fmi2LastSuccessfulTime {
                *value = inst.time();
                return Ok(fmi2Status::fmi2OK);
            }
            Err(crate::instance::Failure {
                status: fmi2Status::fmi2Discard,
                message: format!("fmi2GetRealStatus: status kind {kind} is not provided"),
                unit_failed: false,
            })
        })
    }
}

pub unsafe fn get_boolean_status<U: CoSimUnit>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
    unsafe {
        with_instance::<U>(c, |inst| {
            if value.is_null() {
                return Err(null_failure("value"));
            }
            if kind == fmi2Terminated {
                // The units never ask the master to stop early.
                *value = (inst.phase() == crate::state::Phase::Terminated) as fmi2Boolean;
                return Ok(fmi2Status::fmi2OK);
            }
            Err(crate::instance::Failure {
                status: fmi2Status::fmi2Discard,
                message: format!("fmi2GetBooleanStatus: status kind {kind} is not provided"),
                unit_failed: false,
            })
        })
    }
}

/// Extra, non-FMI entry point used by `vbww pack`: writes this binary's own
/// modelDescription.xml for the given resources folder into `buffer`, so the XML always
/// comes from the same variable table the get/set code uses. Returns the XML length (the
/// buffer receives it NUL-terminated when `capacity` > length); on error returns minus
/// the message length and writes the message instead.
pub unsafe fn model_description<U: CoSimUnit>(
    resources_dir: *const c_char,
    buffer: *mut c_char,
    capacity: usize,
) -> isize {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: NUL-terminated or NULL, by this function's contract.
        let dir = unsafe { opt_str(resources_dir) }.map(PathBuf::from);
        U::describe(dir.as_deref())
            .map(|m| m.model_description_xml())
            .map_err(|e| e.message)
    }))
    .unwrap_or_else(|p| {
        Err(format!(
            "panic while describing the unit: {}",
            panic_message(&p)
        ))
    });
    let (text, sign) = match &result {
        Ok(xml) => (xml.as_str(), 1),
        Err(message) => (message.as_str(), -1),
    };
    if !buffer.is_null() && capacity > text.len() {
        // SAFETY: the caller provides `capacity` writable bytes at `buffer`.
        unsafe {
            std::ptr::copy_nonoverlapping(text.as_ptr(), buffer as *mut u8, text.len());
            *buffer.add(text.len()) = 0;
        }
    }
    sign * text.len() as isize
}

/// Forgets what this library's memos remember ([`vbww_memo::forget_all`]); called by
/// [`export_fmu!`]'s unload hook. Nothing may unwind into the dynamic linker.
pub fn forget_remembered() {
    let _ = std::panic::catch_unwind(vbww_memo::forget_all);
}

/// Exports all 34 FMI 2.0 common and co-simulation functions for a [`CoSimUnit`], plus
/// `vbwwModelDescription` for the packer. Use once, in the unit's `cdylib` crate:
/// `vbww_fmi::export_fmu!(MyUnit);`
#[macro_export]
macro_rules! export_fmu {
    ($unit:ty) => {
        pub mod __vbww_fmi_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use super::*;
            use ::std::os::raw::c_char;
            use $crate::export as e;
            use $crate::ffi::*;
            type U = $unit;

            // Run by the dynamic linker when this library is unloaded (dlclose) and at
            // process exit: frees what the unit's memos remember, which as statics would
            // otherwise stay allocated in the host after the code is gone, once per load.
            #[used]
            #[link_section = ".fini_array"]
            static __VBWW_FORGET_AT_UNLOAD: extern "C" fn() = __vbww_forget_at_unload;
            extern "C" fn __vbww_forget_at_unload() {
                e::forget_remembered();
            }

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                e::types_platform()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                e::version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: usize,
                cats: *const fmi2String,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::set_debug_logging::<U>(c, on, n, cats) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: fmi2String,
                ty: ::std::os::raw::c_int,
                guid: fmi2String,
                res: fmi2String,
                f: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging: fmi2Boolean,
            ) -> fmi2Component {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::instantiate::<U>(name, ty, guid, res, f, visible, logging) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::free_instance::<U>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                td: fmi2Boolean,
                tol: fmi2Real,
                start: fmi2Real,
                sd: fmi2Boolean,
                stop: fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::setup_experiment::<U>(c, td, tol, start, sd, stop) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::enter_initialization_mode::<U>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::exit_initialization_mode::<U>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::terminate::<U>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::reset::<U>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::get_real::<U>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::get_integer::<U>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::get_boolean::<U>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2String,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::get_string::<U>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::set_real::<U>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Integer,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::set_integer::<U>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::set_boolean::<U>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2String,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::set_string::<U>(c, vr, n, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::get_fmu_state::<U>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::set_fmu_state::<U>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::free_fmu_state::<U>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                s: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::serialized_fmu_state_size::<U>(c, s, size) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
                b: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::serialize_fmu_state::<U>(c, s, b, size) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                b: *const fmi2Byte,
                size: usize,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::deserialize_fmu_state::<U>(c, b, size, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                _u: *const fmi2ValueReference,
                _nu: usize,
                _k: *const fmi2ValueReference,
                _nk: usize,
                _dk: *const fmi2Real,
                _du: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe {
                    e::unsupported::<U>(
                        c,
                        "fmi2GetDirectionalDerivative",
                        "providesDirectionalDerivative is false",
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _o: *const fmi2Integer,
                _v: *const fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe {
                    e::unsupported::<U>(
                        c,
                        "fmi2SetRealInputDerivatives",
                        "canInterpolateInputs is false",
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _o: *const fmi2Integer,
                _v: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe {
                    e::unsupported::<U>(
                        c,
                        "fmi2GetRealOutputDerivatives",
                        "maxOutputDerivativeOrder is 0",
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                t: fmi2Real,
                h: fmi2Real,
                no_prior: fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::do_step::<U>(c, t, h, no_prior) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe {
                    e::unsupported::<U>(
                        c,
                        "fmi2CancelStep",
                        "doStep is synchronous and never pending",
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                k: fmi2StatusKind,
                v: *mut fmi2Status,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::get_status::<U>(c, k, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                k: fmi2StatusKind,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::get_real_status::<U>(c, k, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                _k: fmi2StatusKind,
                _v: *mut fmi2Integer,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe {
                    e::unsupported::<U>(
                        c,
                        "fmi2GetIntegerStatus",
                        "no Integer status is defined for co-simulation",
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                k: fmi2StatusKind,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::get_boolean_status::<U>(c, k, v) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                _k: fmi2StatusKind,
                _v: *mut fmi2String,
            ) -> fmi2Status {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe {
                    e::unsupported::<U>(
                        c,
                        "fmi2GetStringStatus",
                        "doStep is synchronous, so there is no pending status text",
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn vbwwModelDescription(
                res: *const c_char,
                buf: *mut c_char,
                cap: usize,
            ) -> isize {
                // SAFETY: the caller upholds the FMI 2.0 contract for the component and array arguments.
                unsafe { e::model_description::<U>(res, buf, cap) }
            }
        }
    };
}

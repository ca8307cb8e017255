//! The FMI 2.0 C functions. Every one is here, Model Exchange's included: those this
//! co-simulation FMU does not support log why and return `fmi2Error`. Each entry checks its
//! pointers, runs its body under `catch_unwind` (a panic becomes `fmi2Fatal` with a logged
//! message; none crosses the C boundary) and reports through the importer's logger.

use crate::instance::{Instance, Outcome, Saved};
use crate::model::{self, Kind};
use std::collections::HashSet;
use std::ffi::{c_char, c_double, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

type Status = c_int;
const OK: Status = 0;
const WARNING: Status = 1;
const DISCARD: Status = 2;
const ERROR: Status = 3;
const FATAL: Status = 4;

type Component = *mut c_void;
type ValueReference = c_uint;

/// `fmi2CallbackLogger`: printf-like (the message is a format; ours escape `%`).
type Logger = Option<
    unsafe extern "C" fn(
        env: *mut c_void,
        instance: *const c_char,
        status: Status,
        category: *const c_char,
        message: *const c_char,
        ...
    ),
>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    logger: Logger,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

/// `fmi2EventInfo` (Model Exchange only).
#[repr(C)]
pub struct EventInfo {
    new_discrete_states_needed: c_int,
    terminate_simulation: c_int,
    nominals_changed: c_int,
    values_changed: c_int,
    next_event_time_defined: c_int,
    next_event_time: c_double,
}

const MAGIC: u64 = 0x7063_7369_6d5f_666d; // "pcsim_fm"

/// What `fmi2Component` points to.
struct Component_ {
    magic: u64,
    inst: Instance,
    name: CString,
    logger: Logger,
    env: *mut c_void,
    logging_on: bool,
    /// The FMU states this instance handed out and has not freed.
    states: HashSet<usize>,
}

impl Component_ {
    fn log(&self, status: Status, category: &str, message: &str) {
        // Errors and warnings are always reported; the rest only with logging on.
        if status == OK && !self.logging_on {
            return;
        }
        log_to(self.logger, self.env, &self.name, status, category, message);
    }

    fn report(&self, call: &str, o: Outcome) -> Status {
        match o {
            Outcome::Ok => OK,
            Outcome::Warning(m) => {
                self.log(WARNING, "logStatusWarning", &m);
                WARNING
            }
            Outcome::Discard(m) => {
                self.log(DISCARD, "logStatusDiscard", &m);
                DISCARD
            }
            Outcome::Error(m) => {
                let m = if m.starts_with("fmi2") {
                    m
                } else {
                    format!("{call}: {m}")
                };
                self.log(ERROR, "logStatusError", &m);
                ERROR
            }
        }
    }
}

fn log_to(
    logger: Logger,
    env: *mut c_void,
    name: &CStr,
    status: Status,
    category: &str,
    message: &str,
) {
    let Some(f) = logger else { return };
    let cat = CString::new(category).unwrap_or_default();
    // The message is a printf format: a literal percent is doubled; NULs cannot pass.
    let text = message.replace('%', "%%").replace('\0', " ");
    let msg = CString::new(text).unwrap_or_default();
    // SAFETY: the importer's logger, called with valid NUL-terminated strings and no
    // variadic arguments (the message holds no conversion).
    unsafe { f(env, name.as_ptr(), status, cat.as_ptr(), msg.as_ptr()) };
}

fn cstr(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: the importer passes NUL-terminated strings (FMI 2.0 §2.1.2).
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

/// The component behind `c`, or `None` for a null or foreign pointer.
///
/// # Safety
/// `c` is null or a pointer returned by [`fmi2Instantiate`] and not yet freed.
unsafe fn component<'a>(c: Component) -> Option<&'a mut Component_> {
    let p = c as *mut Component_;
    if p.is_null() {
        return None;
    }
    // SAFETY: per the contract above.
    let comp = unsafe { &mut *p };
    (comp.magic == MAGIC).then_some(comp)
}

/// Runs `body` on the component with `catch_unwind`: a null or foreign component is
/// `fmi2Error` (nothing to log to), a panic `fmi2Fatal` with the panic's message logged.
fn guard(c: Component, call: &str, body: impl FnOnce(&mut Component_) -> Status) -> Status {
    // SAFETY: `c` comes from the importer, who got it from fmi2Instantiate.
    let Some(comp) = (unsafe { component(c) }) else {
        return ERROR;
    };
    // Nothing is allocated on the way in or out: a step and its getters stay allocation-free.
    match catch_unwind(AssertUnwindSafe(|| body(&mut *comp))) {
        Ok(s) => s,
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            comp.log(
                FATAL,
                "logStatusError",
                &format!("{call}: internal error ({what}); the instance must be freed"),
            );
            FATAL
        }
    }
}

/// The `resources` folder from `fmuResourceLocation` (a `file:` URI, percent-encoded).
fn resource_dir(uri: &str) -> Option<PathBuf> {
    let rest = uri
        .strip_prefix("file://localhost/")
        .map(|r| format!("/{r}"))
        .or_else(|| uri.strip_prefix("file:///").map(|r| format!("/{r}")))
        .or_else(|| uri.strip_prefix("file:/").map(|r| format!("/{r}")))?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(PathBuf::from(String::from_utf8(out).ok()?))
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
/// `categories` holds `n` NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: c_int,
    n: usize,
    categories: *const *const c_char,
) -> Status {
    guard(c, "fmi2SetDebugLogging", |comp| {
        let mut names = Vec::new();
        if n > 0 {
            if categories.is_null() {
                comp.log(
                    ERROR,
                    "logStatusError",
                    "fmi2SetDebugLogging: categories is null",
                );
                return ERROR;
            }
            for i in 0..n {
                // SAFETY: the importer passes n strings.
                names.push(cstr(unsafe { *categories.add(i) }).unwrap_or_default());
            }
        }
        for name in &names {
            if !model::LOG_CATEGORIES.iter().any(|(c, _)| c == name) {
                let known: Vec<&str> = model::LOG_CATEGORIES.iter().map(|(c, _)| *c).collect();
                comp.log(
                    ERROR,
                    "logStatusError",
                    &format!(
                        "fmi2SetDebugLogging: unknown log category `{name}` (known: {})",
                        known.join(", ")
                    ),
                );
                return ERROR;
            }
        }
        comp.logging_on = logging_on != 0;
        OK
    })
}

/// # Safety
/// The strings are NUL-terminated or null; `functions` is null or valid for the instance's
/// life.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> Component {
    let r = catch_unwind(|| {
        let (logger, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            // SAFETY: a valid callback struct (FMI 2.0 §2.1.5).
            let f = unsafe { &*functions };
            (f.logger, f.component_environment)
        };
        let name_s = cstr(instance_name).unwrap_or_default();
        let name = CString::new(name_s.clone()).unwrap_or_default();
        let fail = |m: String| {
            log_to(
                logger,
                env,
                &name,
                ERROR,
                "logStatusError",
                &format!("fmi2Instantiate: {m}"),
            );
            std::ptr::null_mut()
        };
        if name_s.is_empty() {
            return fail("instanceName is empty or null".into());
        }
        if fmu_type != 1 {
            return fail(format!(
                "fmuType = {fmu_type}: this FMU supports Co-Simulation (1) only, not Model \
                 Exchange"
            ));
        }
        let want = model::guid();
        match cstr(guid) {
            Some(g) if g == want => {}
            g => {
                return fail(format!(
                    "fmuGUID = {:?} does not match this binary's {want}: the model description \
                     and the binary come from different pcsim builds",
                    g.unwrap_or_default()
                ))
            }
        }
        let resources = cstr(resource_location)
            .filter(|s| !s.is_empty())
            .and_then(|u| resource_dir(&u));
        match Instance::new(&name_s, resources) {
            Ok(inst) => {
                let comp = Box::new(Component_ {
                    magic: MAGIC,
                    inst,
                    name,
                    logger,
                    env,
                    logging_on: logging_on != 0,
                    states: HashSet::new(),
                });
                comp.log(OK, "logEvents", "instantiated");
                Box::into_raw(comp) as Component
            }
            Err(m) => fail(m),
        }
    });
    r.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` is null or from [`fmi2Instantiate`] and not freed yet; it is invalid afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    let _ = catch_unwind(|| {
        // SAFETY: per the contract.
        if let Some(comp) = unsafe { component(c) } {
            comp.magic = 0;
            let states: Vec<usize> = comp.states.drain().collect();
            for s in states {
                // SAFETY: each was made by Box::into_raw in fmi2GetFMUstate.
                drop(unsafe { Box::from_raw(s as *mut Saved) });
            }
            // SAFETY: made by Box::into_raw in fmi2Instantiate.
            drop(unsafe { Box::from_raw(c as *mut Component_) });
        }
    });
}

#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: c_int,
    _tolerance: c_double,
    start_time: c_double,
    _stop_time_defined: c_int,
    _stop_time: c_double,
) -> Status {
    guard(c, "fmi2SetupExperiment", |comp| {
        let o = comp.inst.setup_experiment(start_time);
        comp.report("fmi2SetupExperiment", o)
    })
}

/// An entry point that only moves the instance to its next state: the instance's method, its
/// outcome reported under the entry point's name.
macro_rules! transition {
    ($fname:ident, $method:ident) => {
        #[no_mangle]
        pub extern "C" fn $fname(c: Component) -> Status {
            guard(c, stringify!($fname), |comp| {
                let o = comp.inst.$method();
                comp.report(stringify!($fname), o)
            })
        }
    };
}

transition!(fmi2EnterInitializationMode, enter_initialization);

#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    guard(c, "fmi2ExitInitializationMode", |comp| {
        let o = comp.inst.exit_initialization();
        let s = comp.report("fmi2ExitInitializationMode", o);
        if s == OK {
            comp.log(OK, "logEvents", "plant built; stepping");
        }
        s
    })
}

transition!(fmi2Terminate, terminate);

#[no_mangle]
pub extern "C" fn fmi2Reset(c: Component) -> Status {
    guard(c, "fmi2Reset", |comp| {
        let o = comp.inst.reset();
        comp.log(OK, "logEvents", "reset");
        comp.report("fmi2Reset", o)
    })
}

/// Checks the array arguments of a getter or setter.
fn arrays_ok(comp: &Component_, call: &str, nvr: usize, vr: *const c_uint, v: bool) -> bool {
    if nvr > 0 && (vr.is_null() || !v) {
        comp.log(
            ERROR,
            "logStatusError",
            &format!("{call}: a null array for {nvr} value references"),
        );
        return false;
    }
    true
}

/// The array convention of the getters and setters: after [`arrays_ok`], `each` is called on
/// every value reference with its index, in order; the first error is logged as
/// `call: message` and ends the call with `fmi2Error`.
///
/// # Safety
/// `vr` is null only when `nvr` is 0, else it holds `nvr` elements.
unsafe fn each_reference(
    comp: &mut Component_,
    call: &str,
    nvr: usize,
    vr: *const ValueReference,
    values: bool,
    mut each: impl FnMut(&mut Component_, usize, ValueReference) -> Result<(), String>,
) -> Status {
    if !arrays_ok(comp, call, nvr, vr, values) {
        return ERROR;
    }
    for i in 0..nvr {
        // SAFETY: nvr elements.
        let r = unsafe { *vr.add(i) };
        if let Err(m) = each(comp, i, r) {
            comp.log(ERROR, "logStatusError", &format!("{call}: {m}"));
            return ERROR;
        }
    }
    OK
}

/// A getter or setter call `call` on `c`: [`guard`], then `each` on every value reference
/// ([`each_reference`]; `values`: the array of values is not null).
///
/// # Safety
/// As [`each_reference`].
unsafe fn on_references(
    c: Component,
    call: &str,
    nvr: usize,
    vr: *const ValueReference,
    values: bool,
    each: impl FnMut(&mut Component_, usize, ValueReference) -> Result<(), String>,
) -> Status {
    // SAFETY: as the caller guarantees.
    guard(c, call, |comp| unsafe {
        each_reference(comp, call, nvr, vr, values, each)
    })
}

macro_rules! getter {
    ($fname:ident, $ty:ty, $method:ident, $conv:expr) => {
        /// # Safety
        /// `vr` and `value` hold `nvr` elements.
        #[no_mangle]
        pub unsafe extern "C" fn $fname(
            c: Component,
            vr: *const ValueReference,
            nvr: usize,
            value: *mut $ty,
        ) -> Status {
            let name = stringify!($fname);
            on_references(c, name, nvr, vr, !value.is_null(), |comp, i, r| {
                let x = comp.inst.$method(r)?;
                // SAFETY: nvr elements.
                unsafe { *value.add(i) = $conv(x) };
                Ok(())
            })
        }
    };
}

getter!(fmi2GetReal, c_double, get_real, |x: f64| x);
getter!(fmi2GetInteger, c_int, get_integer, |x: i32| x);
getter!(fmi2GetBoolean, c_int, get_boolean, |x: bool| x as c_int);

/// # Safety
/// `vr` and `value` hold `nvr` elements; the strings returned live until the next call on
/// this instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut *const c_char,
) -> Status {
    guard(c, "fmi2GetString", |comp| {
        comp.inst.strings.clear();
        let got = each_reference(
            comp,
            "fmi2GetString",
            nvr,
            vr,
            !value.is_null(),
            |comp, _, r| {
                let s = comp.inst.get_string(r)?;
                let s = CString::new(s.replace('\0', " ")).unwrap_or_default();
                comp.inst.strings.push(s);
                Ok(())
            },
        );
        if got != OK {
            return got;
        }
        for (i, s) in comp.inst.strings.iter().enumerate() {
            // SAFETY: nvr elements.
            unsafe { *value.add(i) = s.as_ptr() };
        }
        OK
    })
}

/// # Safety
/// `vr` and `value` hold `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const c_double,
) -> Status {
    on_references(c, "fmi2SetReal", nvr, vr, !value.is_null(), |comp, i, r| {
        // SAFETY: nvr elements.
        comp.inst.set_real(r, unsafe { *value.add(i) })
    })
}

macro_rules! setter_none {
    ($fname:ident, $ty:ty, $kind:expr) => {
        /// # Safety
        /// `vr` and `value` hold `nvr` elements.
        #[no_mangle]
        pub unsafe extern "C" fn $fname(
            c: Component,
            vr: *const ValueReference,
            nvr: usize,
            value: *const $ty,
        ) -> Status {
            let name = stringify!($fname);
            on_references(c, name, nvr, vr, !value.is_null(), |comp, _, r| {
                comp.inst.set_other(r, $kind)
            })
        }
    };
}

setter_none!(fmi2SetInteger, c_int, Kind::Integer);
setter_none!(fmi2SetBoolean, c_int, Kind::Boolean);

/// # Safety
/// `vr` and `value` hold `nvr` elements; the strings are NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const *const c_char,
) -> Status {
    on_references(
        c,
        "fmi2SetString",
        nvr,
        vr,
        !value.is_null(),
        |comp, i, r| {
            // SAFETY: nvr elements.
            let s = cstr(unsafe { *value.add(i) }).ok_or("a null string")?;
            comp.inst.set_string(r, &s)
        },
    )
}

/// # Safety
/// `state` points to writable storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, state: *mut *mut c_void) -> Status {
    guard(c, "fmi2GetFMUstate", |comp| {
        if state.is_null() {
            comp.log(ERROR, "logStatusError", "fmi2GetFMUstate: FMUstate is null");
            return ERROR;
        }
        match comp.inst.save() {
            Ok(saved) => {
                // SAFETY: `state` is valid; a non-null value is a state of ours to overwrite.
                let old = unsafe { *state } as usize;
                if old != 0 && comp.states.contains(&old) {
                    // SAFETY: ours, made by Box::into_raw.
                    unsafe { *(old as *mut Saved) = saved };
                } else {
                    let p = Box::into_raw(Box::new(saved));
                    comp.states.insert(p as usize);
                    // SAFETY: see above.
                    unsafe { *state = p as *mut c_void };
                }
                OK
            }
            Err(m) => {
                comp.log(ERROR, "logStatusError", &m);
                ERROR
            }
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: Component, state: *mut c_void) -> Status {
    guard(c, "fmi2SetFMUstate", |comp| {
        if !comp.states.contains(&(state as usize)) {
            comp.log(
                ERROR,
                "logStatusError",
                "fmi2SetFMUstate: the FMUstate was not made by fmi2GetFMUstate of this \
                 instance (or was freed)",
            );
            return ERROR;
        }
        // SAFETY: ours and alive (in `states`).
        let saved = unsafe { &*(state as *const Saved) };
        match comp.inst.restore(saved) {
            Ok(()) => OK,
            Err(m) => {
                comp.log(ERROR, "logStatusError", &m);
                ERROR
            }
        }
    })
}

/// # Safety
/// `state` points to a pointer from [`fmi2GetFMUstate`] (or null).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, state: *mut *mut c_void) -> Status {
    guard(c, "fmi2FreeFMUstate", |comp| {
        if state.is_null() {
            return OK;
        }
        // SAFETY: valid per the contract.
        let p = unsafe { *state } as usize;
        if p == 0 {
            return OK;
        }
        if !comp.states.remove(&p) {
            comp.log(
                ERROR,
                "logStatusError",
                "fmi2FreeFMUstate: the FMUstate was not made by this instance (or was freed)",
            );
            return ERROR;
        }
        // SAFETY: ours, made by Box::into_raw, removed from the set just now.
        drop(unsafe { Box::from_raw(p as *mut Saved) });
        // SAFETY: valid per the contract.
        unsafe { *state = std::ptr::null_mut() };
        OK
    })
}

fn unsupported(c: Component, call: &str, why: &str) -> Status {
    guard(c, call, |comp| {
        comp.log(
            ERROR,
            "logStatusError",
            &format!("{call} is not supported: {why}"),
        );
        ERROR
    })
}

const NO_SERIAL: &str = "the FMU state can be copied (fmi2GetFMUstate) but not serialized \
                         (canSerializeFMUstate = false)";
const NO_ME: &str = "this FMU is for Co-Simulation only";

/// Each entry point of the standard this FMU does not provide: it logs `NAME is not supported:
/// WHY` on the instance and returns fmi2Error.
macro_rules! unsupported_calls {
    ($($name:ident($($arg:ident: $ty:ty),* $(,)?) => $why:expr;)+) => {
        $(
            #[no_mangle]
            pub extern "C" fn $name(c: Component, $($arg: $ty),*) -> Status {
                unsupported(c, stringify!($name), $why)
            }
        )+
    };
}

unsupported_calls! {
    fmi2SerializedFMUstateSize(_state: *mut c_void, _size: *mut usize) => NO_SERIAL;
    fmi2SerializeFMUstate(_state: *mut c_void, _bytes: *mut c_char, _size: usize) => NO_SERIAL;
    fmi2DeSerializeFMUstate(_bytes: *const c_char, _size: usize, _state: *mut *mut c_void) =>
        NO_SERIAL;
    fmi2GetDirectionalDerivative(
        _unknown: *const ValueReference,
        _n_unknown: usize,
        _known: *const ValueReference,
        _n_known: usize,
        _dv_known: *const c_double,
        _dv_unknown: *mut c_double,
    ) => "no directional derivatives (providesDirectionalDerivative = false)";
    fmi2EnterEventMode() => NO_ME;
    fmi2NewDiscreteStates(_info: *mut EventInfo) => NO_ME;
    fmi2EnterContinuousTimeMode() => NO_ME;
    fmi2CompletedIntegratorStep(
        _no_set_prior: c_int,
        _enter_event_mode: *mut c_int,
        _terminate: *mut c_int,
    ) => NO_ME;
    fmi2SetTime(_time: c_double) => NO_ME;
    fmi2SetContinuousStates(_x: *const c_double, _nx: usize) => NO_ME;
    fmi2GetDerivatives(_dx: *mut c_double, _nx: usize) => NO_ME;
    fmi2GetEventIndicators(_z: *mut c_double, _ni: usize) => NO_ME;
    fmi2GetContinuousStates(_x: *mut c_double, _nx: usize) => NO_ME;
    fmi2GetNominalsOfContinuousStates(_x: *mut c_double, _nx: usize) => NO_ME;
    fmi2SetRealInputDerivatives(
        _vr: *const ValueReference,
        _nvr: usize,
        _order: *const c_int,
        _value: *const c_double,
    ) => "the input torque is held over a step (canInterpolateInputs = false)";
    fmi2GetRealOutputDerivatives(
        _vr: *const ValueReference,
        _nvr: usize,
        _order: *const c_int,
        _value: *mut c_double,
    ) => "no output derivatives (maxOutputDerivativeOrder = 0)";
}

#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: Component,
    current: c_double,
    step: c_double,
    _no_set_prior: c_int,
) -> Status {
    guard(c, "fmi2DoStep", |comp| {
        let o = comp.inst.do_step(current, step);
        if let Outcome::Discard(_) = &o {
            comp.log(OK, "logEvents", "end of the line");
        }
        comp.report("fmi2DoStep", o)
    })
}

#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: Component) -> Status {
    unsupported(
        c,
        "fmi2CancelStep",
        "fmi2DoStep runs synchronously (canRunAsynchronuously = false)",
    )
}

const DO_STEP_STATUS: c_int = 0;
const PENDING_STATUS: c_int = 1;
const LAST_SUCCESSFUL_TIME: c_int = 2;
const TERMINATED: c_int = 3;

/// # Safety
/// `value` points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, kind: c_int, value: *mut Status) -> Status {
    let _ = (kind, value);
    unsupported(
        c,
        "fmi2GetStatus",
        "fmi2DoStep never returns fmi2Pending (it runs synchronously)",
    )
}

/// # Safety
/// `value` points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Component,
    kind: c_int,
    value: *mut c_double,
) -> Status {
    let only = (LAST_SUCCESSFUL_TIME, "fmi2LastSuccessfulTime");
    // SAFETY: per the contract.
    unsafe { one_status(c, "fmi2GetRealStatus", kind, only, value, |i| i.time_s()) }
}

/// A status getter that answers the one kind `only` (its value and name): `get` of the
/// instance written to `value`; another kind or a null `value` is an error naming both.
///
/// # Safety
/// `value` is null or points to writable storage.
unsafe fn one_status<T>(
    c: Component,
    call: &str,
    kind: c_int,
    only: (c_int, &str),
    value: *mut T,
    get: impl FnOnce(&Instance) -> T,
) -> Status {
    guard(c, call, |comp| {
        if kind != only.0 || value.is_null() {
            let (k, name) = only;
            comp.log(
                ERROR,
                "logStatusError",
                &format!(
                    "{call}: kind {kind} is not supported (only {name} = {k}) or value is null"
                ),
            );
            return ERROR;
        }
        // SAFETY: non-null, writable per the contract.
        unsafe { *value = get(&comp.inst) };
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(c: Component, _kind: c_int, _value: *mut c_int) -> Status {
    unsupported(c, "fmi2GetIntegerStatus", "there is no integer status")
}

/// # Safety
/// `value` points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Component,
    kind: c_int,
    value: *mut c_int,
) -> Status {
    let only = (TERMINATED, "fmi2Terminated");
    // SAFETY: per the contract.
    unsafe {
        one_status(c, "fmi2GetBooleanStatus", kind, only, value, |i| {
            i.end_reached() as c_int
        })
    }
}

#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: Component,
    kind: c_int,
    _value: *mut *const c_char,
) -> Status {
    let _ = (DO_STEP_STATUS, PENDING_STATUS);
    unsupported(
        c,
        "fmi2GetStringStatus",
        if kind == PENDING_STATUS {
            "fmi2DoStep never returns fmi2Pending"
        } else {
            "there is no string status"
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_uris_become_paths() {
        let p = |u| resource_dir(u).map(|p| p.display().to_string());
        assert_eq!(
            p("file:///tmp/a%20b/resources").as_deref(),
            Some("/tmp/a b/resources")
        );
        assert_eq!(
            p("file:/tmp/x/resources/").as_deref(),
            Some("/tmp/x/resources/")
        );
        assert_eq!(p("file://localhost/tmp/x").as_deref(), Some("/tmp/x"));
        assert_eq!(p("http://x/y"), None);
        assert_eq!(p("file:///bad%zz"), None);
    }
}

#[cfg(test)]
mod c_tests {
    use super::*;

    #[test]
    fn a_null_component_is_an_error_never_a_crash() {
        let n = std::ptr::null_mut();
        assert_eq!(fmi2EnterInitializationMode(n), ERROR);
        assert_eq!(fmi2DoStep(n, 0.0, 1e-3, 1), ERROR);
        assert_eq!(fmi2Reset(n), ERROR);
        assert_eq!(fmi2SetFMUstate(n, n), ERROR);
        assert_eq!(fmi2EnterEventMode(n), ERROR);
        let mut x = 0.0;
        let r = 1u32;
        // SAFETY: valid arrays of one element.
        assert_eq!(unsafe { fmi2GetReal(n, &r, 1, &mut x) }, ERROR);
        // SAFETY: null is allowed.
        unsafe { fmi2FreeInstance(n) };
    }

    #[test]
    fn instantiate_refuses_a_wrong_guid_and_model_exchange() {
        let name = c"x";
        let guid = CString::new(model::guid()).unwrap();
        // SAFETY: valid strings, no callbacks.
        unsafe {
            let c = fmi2Instantiate(
                name.as_ptr(),
                1,
                c"{0}".as_ptr(),
                c"file:///nowhere".as_ptr(),
                std::ptr::null(),
                0,
                0,
            );
            assert!(c.is_null());
            let c = fmi2Instantiate(
                name.as_ptr(),
                0,
                guid.as_ptr(),
                c"file:///nowhere".as_ptr(),
                std::ptr::null(),
                0,
                0,
            );
            assert!(c.is_null());
        }
    }

    #[test]
    fn a_panic_becomes_fatal_and_stays_inside() {
        let mut comp = Box::new(Component_ {
            magic: MAGIC,
            inst: test_instance(),
            name: CString::new("p").unwrap(),
            logger: None,
            env: std::ptr::null_mut(),
            logging_on: false,
            states: HashSet::new(),
        });
        let c = &mut *comp as *mut Component_ as Component;
        let s = guard(c, "test", |_| panic!("boom"));
        assert_eq!(s, FATAL);
    }

    /// An instance on the default scenario written to a temporary resources folder.
    fn test_instance() -> Instance {
        let dir = std::env::temp_dir().join(format!("pcsim-fmu-ffi-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join(model::SCENARIO_FILE),
            pcs_sim::scenario::Scenario::default().to_commented_toml(),
        )
        .unwrap();
        Instance::new("p", Some(dir)).unwrap()
    }
}

//! The Embree device: its configuration, its error callback and the error slot it fills.

#![allow(unsafe_code)]

use super::*;

/// The error slot the device's error callback writes into.
#[derive(Default)]
struct ErrorSlot {
    last: Mutex<Option<(sys::RTCError, String)>>,
}

/// Embree's error callback. Never unwinds into C: everything runs under `catch_unwind`.
unsafe extern "C" fn error_callback(
    user: *mut c_void,
    code: sys::RTCError,
    message: *const c_char,
) {
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let text = if message.is_null() {
            String::new()
        } else {
            // SAFETY: Embree passes a NUL-terminated C string valid for this call.
            unsafe { CStr::from_ptr(message) }
                .to_string_lossy()
                .into_owned()
        };
        let name = ErrorCode::from_raw(code).map_or("RTC_ERROR_NONE", ErrorCode::name);
        log::error!("Embree error {name}: {text}");
        if user.is_null() {
            return;
        }
        // SAFETY: `user` is the address of the `ErrorSlot` boxed in `DeviceInner`, registered
        // with this callback; the box outlives the device (it is dropped only after
        // `rtcReleaseDevice` in `DeviceInner::drop`), and the slot is only read through `&`.
        let slot = unsafe { &*(user as *const ErrorSlot) };
        let mut last = slot.last.lock().unwrap_or_else(|e| e.into_inner());
        *last = Some((code, text));
    }));
}

pub(super) struct DeviceInner {
    pub(super) raw: sys::RTCDevice,
    /// Boxed so that its address, given to Embree as the callback's user pointer, is stable.
    errors: Box<ErrorSlot>,
}

// SAFETY: Embree devices are thread-safe: the API may be called on one device from any number
// of threads (Embree's own documentation; the device's state is internally synchronised, and
// errors are kept per thread). The only Rust state beside the handle is the Mutex-protected
// error slot.
unsafe impl Send for DeviceInner {}
// SAFETY: see `Send` above; nothing in `DeviceInner` is mutated through `&` except via the
// Mutex and Embree's own synchronisation.
unsafe impl Sync for DeviceInner {}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: `raw` is a valid device handle owned by this struct (one reference). Scenes
        // hold an `Arc<DeviceInner>`, so none is alive here. The error slot is freed only
        // after this call (fields drop after `drop` returns).
        unsafe { sys::rtcReleaseDevice(self.raw) };
    }
}

impl DeviceInner {
    /// Turns the device's pending error, if any, into `Err`.
    pub(super) fn check(&self, call: &'static str) -> Result<(), EmbreeError> {
        // SAFETY: `raw` is a valid device handle.
        let raw_code = unsafe { sys::rtcGetDeviceError(self.raw) };
        let Some(code) = ErrorCode::from_raw(raw_code) else {
            return Ok(());
        };
        let recorded = self
            .errors
            .last
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        let message = match recorded {
            Some((c, m)) if c == raw_code => m,
            _ => "(no message recorded)".to_string(),
        };
        Err(EmbreeError::Device {
            call,
            code,
            message,
        })
    }
}

/// The environment variable whose value [`Device::new`] passes to `rtcNewDevice`: Embree's
/// configuration string (`isa=sse4.2`, `threads=2`, `verbose=1`, comma-separated).
pub const CONFIG_ENV: &str = "PENUMBRA_EMBREE_CONFIG";

/// An Embree device. Cheap to clone (reference-counted); released when the last clone and the
/// last [`Scene`] made from it are dropped. `Send + Sync`.
#[derive(Clone)]
pub struct Device {
    pub(super) inner: Arc<DeviceInner>,
}

impl fmt::Debug for Device {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Device")
            .field("raw", &self.inner.raw)
            .finish()
    }
}

impl Device {
    /// A device with Embree's default configuration, or with the configuration string in
    /// the environment variable [`CONFIG_ENV`] where it is set (for instance `isa=sse4.2`
    /// to pin the ISA Embree would otherwise pick at run time from the CPU; Debian's Embree
    /// 3.13.5 reads no `~/.embree3` file).
    pub fn new() -> Result<Device, EmbreeError> {
        match std::env::var(CONFIG_ENV) {
            Ok(config) => Device::with_config(&config),
            Err(std::env::VarError::NotPresent) => Device::with_config(""),
            Err(std::env::VarError::NotUnicode(_)) => Err(EmbreeError::InvalidInput(format!(
                "{CONFIG_ENV} is not valid UTF-8: expected an Embree configuration string \
                 such as isa=sse4.2"
            ))),
        }
    }

    /// A device with an Embree configuration string, e.g. `"threads=4,verbose=1"`.
    pub fn with_config(config: &str) -> Result<Device, EmbreeError> {
        let c_config = CString::new(config)
            .map_err(|_| EmbreeError::InvalidInput("device config contains a NUL byte".into()))?;
        // SAFETY: `c_config` is a valid NUL-terminated string for the duration of the call.
        let raw = unsafe { sys::rtcNewDevice(c_config.as_ptr()) };
        if raw.is_null() {
            // SAFETY: with a NULL device, rtcGetDeviceError reads the thread-local error of
            // device creation; always allowed.
            let code = unsafe { sys::rtcGetDeviceError(std::ptr::null_mut()) };
            return Err(EmbreeError::DeviceCreation {
                code: ErrorCode::from_raw(code).unwrap_or(ErrorCode::Unknown),
                config: config.to_string(),
            });
        }
        let inner = DeviceInner {
            raw,
            errors: Box::default(),
        };
        let user = &*inner.errors as *const ErrorSlot as *mut c_void;
        // SAFETY: `raw` is valid; the callback never unwinds and only reads `user` as an
        // `&ErrorSlot`, which lives as long as the device (see `DeviceInner::drop`).
        unsafe { sys::rtcSetDeviceErrorFunction(raw, Some(error_callback), user) };
        inner.check("rtcSetDeviceErrorFunction")?;
        Ok(Device {
            inner: Arc::new(inner),
        })
    }

    /// Starts a new, empty scene on this device.
    pub fn scene_builder(&self) -> Result<SceneBuilder, EmbreeError> {
        SceneBuilder::new(self)
    }
}

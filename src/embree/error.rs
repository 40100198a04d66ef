//! Embree's error codes and the wrapper's error type.

#![allow(unsafe_code)]

use super::*;

/// An Embree error code (`RTC_ERROR_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorCode {
    /// `RTC_ERROR_UNKNOWN`.
    Unknown,
    /// `RTC_ERROR_INVALID_ARGUMENT`.
    InvalidArgument,
    /// `RTC_ERROR_INVALID_OPERATION`.
    InvalidOperation,
    /// `RTC_ERROR_OUT_OF_MEMORY`.
    OutOfMemory,
    /// `RTC_ERROR_UNSUPPORTED_CPU`.
    UnsupportedCpu,
    /// `RTC_ERROR_CANCELLED`.
    Cancelled,
    /// A code this wrapper does not know.
    Other(u32),
}

impl ErrorCode {
    /// Maps a raw `RTCError`; `None` for `RTC_ERROR_NONE`.
    pub(super) fn from_raw(code: sys::RTCError) -> Option<ErrorCode> {
        Some(match code {
            sys::RTC_ERROR_NONE => return None,
            sys::RTC_ERROR_UNKNOWN => ErrorCode::Unknown,
            sys::RTC_ERROR_INVALID_ARGUMENT => ErrorCode::InvalidArgument,
            sys::RTC_ERROR_INVALID_OPERATION => ErrorCode::InvalidOperation,
            sys::RTC_ERROR_OUT_OF_MEMORY => ErrorCode::OutOfMemory,
            sys::RTC_ERROR_UNSUPPORTED_CPU => ErrorCode::UnsupportedCpu,
            sys::RTC_ERROR_CANCELLED => ErrorCode::Cancelled,
            other => ErrorCode::Other(other),
        })
    }

    /// The C name of the code, e.g. `"RTC_ERROR_INVALID_ARGUMENT"`.
    pub fn name(self) -> &'static str {
        match self {
            ErrorCode::Unknown => "RTC_ERROR_UNKNOWN",
            ErrorCode::InvalidArgument => "RTC_ERROR_INVALID_ARGUMENT",
            ErrorCode::InvalidOperation => "RTC_ERROR_INVALID_OPERATION",
            ErrorCode::OutOfMemory => "RTC_ERROR_OUT_OF_MEMORY",
            ErrorCode::UnsupportedCpu => "RTC_ERROR_UNSUPPORTED_CPU",
            ErrorCode::Cancelled => "RTC_ERROR_CANCELLED",
            ErrorCode::Other(_) => "RTC_ERROR_<unknown code>",
        }
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ErrorCode::Other(c) => write!(f, "unknown Embree error code {c}"),
            known => f.write_str(known.name()),
        }
    }
}

/// Everything that can go wrong in this module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EmbreeError {
    /// `rtcNewDevice` returned NULL.
    #[error("Embree device creation failed ({code}) with config {config:?}")]
    DeviceCreation {
        /// The code `rtcGetDeviceError(NULL)` reported.
        code: ErrorCode,
        /// The configuration string passed to `rtcNewDevice`.
        config: String,
    },
    /// An Embree call reported an error through the device.
    #[error("Embree {call} failed: {code}: {message}")]
    Device {
        /// The failing call, e.g. `"rtcCommitScene"`.
        call: &'static str,
        /// The error code.
        code: ErrorCode,
        /// The message Embree gave to the error callback (or a generic one).
        message: String,
    },
    /// A vertex position has a NaN or infinite coordinate.
    #[error("vertex {index} is not finite: {position:?}")]
    NonFiniteVertex {
        /// Index of the vertex in the `positions` slice.
        index: usize,
        /// Its value.
        position: [f32; 3],
    },
    /// A triangle refers to a vertex that does not exist.
    #[error(
        "triangle {triangle} refers to vertex {index}, but there are only {vertex_count} vertices"
    )]
    IndexOutOfRange {
        /// Index of the triangle in the `indices` slice.
        triangle: usize,
        /// The offending vertex index.
        index: u32,
        /// `positions.len()`.
        vertex_count: usize,
    },
    /// A ray failed validation (see the module documentation).
    #[error("invalid ray: {0}")]
    InvalidRay(&'static str),
    /// Some other input the wrapper refuses (empty mesh, oversize buffer, NUL in config...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

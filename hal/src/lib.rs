#![doc = include_str!("../README.md")]
#![no_std]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented,
        clippy::indexing_slicing,
        clippy::arithmetic_side_effects
    )
)]

/// The embedded-hal error scaffold every trait module shares: a per-module
/// `Error` trait with `kind()`, impls for `Infallible` and for the module's
/// own `ErrorKind` (so a simple implementation can use the kind as its
/// error), and the `ErrorType` supertrait with its `&mut T` impl.
macro_rules! error_scaffold {
    ($what:literal) => {
        #[doc = concat!("A ", $what, " error.")]
        pub trait Error: core::fmt::Debug {
            /// The generic kind of the error.
            fn kind(&self) -> ErrorKind;
        }

        impl Error for core::convert::Infallible {
            fn kind(&self) -> ErrorKind {
                match *self {}
            }
        }

        impl Error for ErrorKind {
            fn kind(&self) -> ErrorKind {
                *self
            }
        }

        #[doc = concat!("The error type of a ", $what, ".")]
        pub trait ErrorType {
            /// The error.
            type Error: Error;
        }

        impl<T: ErrorType + ?Sized> ErrorType for &mut T {
            type Error = T::Error;
        }
    };
}
pub(crate) use error_scaffold;

pub mod calibration;
pub mod clock;
pub mod encoder;
pub mod flash;
pub mod orientation;
pub mod parallel_bus;
pub mod shared;
pub mod track_drive;

pub use crosstrack_core::time;

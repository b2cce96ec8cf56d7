//! Statistics: Welch PSD, its expectation for a known process, confidence bands.

pub mod ensemble;
pub mod psd;

pub use psd::{Welch, WelchConfig};
pub mod response;

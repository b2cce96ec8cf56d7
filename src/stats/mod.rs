//! Statistics: the acceptance rule of the ensemble tests, the distributions behind it,
//! the linear response prediction. (The Welch estimator is [`crate::welch`].)

pub mod distribution;
pub mod ensemble;
pub mod response;

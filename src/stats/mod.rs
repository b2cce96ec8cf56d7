//! Statistics: the acceptance rule of the ensemble tests, the distributions behind it,
//! the linear response prediction, the level-crossing and Gaussianity theory. (The Welch estimator is [`crate::welch`].)

pub mod crossings;
pub mod distribution;
pub mod ensemble;
pub mod response;

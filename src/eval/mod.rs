//! The paper's evaluation: reconstruction error, control effort and smoothness of decoded
//! trajectories (`metrics`, with the UKF and smoother in `ukf`), run over many windows and
//! models (`suite`), what the models generate (`generation`: draws, slider moves), drawn (`plots`) and written as a report (`report`).

pub mod generation;
pub mod metrics;
pub mod plan;
pub mod plots;
pub mod report;
pub mod suite;
pub mod ukf;

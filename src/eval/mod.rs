//! The paper's evaluation: reconstruction error, control effort and smoothness of decoded
//! trajectories. `ukf` holds the filter and smoother behind the smoothness metric.

pub mod metrics;
pub mod ukf;

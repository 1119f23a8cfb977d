//! Stand design studies: Monte Carlo sweeps (physics or fast), the error
//! budget, the design check, and their plots.

pub mod fast;
pub mod overrides;
pub mod plot;
pub mod sweep;
pub mod budget;
pub mod design;

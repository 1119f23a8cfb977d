//! Stand design studies: Monte Carlo sweeps (physics or fast), the error
//! budget, the design check, contact planning, and their plots.

pub mod budget;
pub mod design;
pub mod fast;
pub mod overrides;
pub mod plan;
pub mod plot;
pub mod sweep;

//! Design studies on a working model: parameter sweeps with their limits' verdicts.

mod sweep;
mod values;

pub use sweep::{sweep, Axis, Plan, Statistic, Summarised, SweepRow, Wanted};
pub use values::{parse_values, MAX_RUNS};

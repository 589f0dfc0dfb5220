//! Design studies on a working model: parameter sweeps with their limits' verdicts.

mod sample;
mod statistics;
mod sweep;
mod values;

pub use sample::{draw, Law};
pub use statistics::{percentile, spread, Spread};
pub use sweep::{sweep, Axis, Plan, Sampled, Spec, Statistic, Summarised, SweepRow, Wanted};
pub use values::{parse_values, MAX_RUNS};

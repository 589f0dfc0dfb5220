//! Design studies on a working model: parameter sweeps with their limits' verdicts,
//! sensitivities and fitting to measurements.

mod fit;
mod sample;
mod sensitivity;
mod statistics;
mod sweep;
mod values;

pub use fit::{fit, levenberg_marquardt, Fit, Fitted, Measurements, Unknown};
pub use sample::{draw, Law};
pub use sensitivity::{sensitivities, Scale, Sensitivities, MAX_VALUES};
pub use statistics::{percentile, spread, Spread};
pub use sweep::{
    sweep, wanted, Axis, Plan, Sampled, Spec, Statistic, Summarised, SweepRow, Wanted,
};
pub use values::{parse_values, MAX_RUNS};

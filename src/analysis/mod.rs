//! Linear analysis of a model's state equations: state-space matrices (symbolic and at an
//! operating point), transfer functions, poles and zeros, modes and frequency response.

mod frequency;
mod linear;
mod step;
mod transfer;

pub use crate::solve::eigenvalues;
pub use frequency::{
    bode, default_range, first_non_finite, responds, Band, BodePoint, MAX_BODE_WORK,
};
pub use linear::{
    finite, linearize, operating_point, rough_outputs, symbolic_form, Eliminated, Linear, Needs,
    Numeric, OperatingPoint,
};
pub use step::step_response;
pub use transfer::{
    inaccurate, modal_limit, modes, symbolic_limit, transfer_function, unconverged, Mode,
    TransferFunction, MAX_MODAL_STATES, MAX_SYMBOLIC_STATES,
};

//! What many random runs say together: the mean, the spread and percentiles of each
//! summary, and how often each limit held.

/// The distribution of one summary over the runs that gave it.
#[derive(Clone, Debug, PartialEq)]
pub struct Spread {
    pub count: usize,
    pub mean: f64,
    /// The sample standard deviation (n - 1).
    pub sd: f64,
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
}

/// The spread of `values` (the finite ones), or `None` if there are none.
pub fn spread(values: &[f64]) -> Option<Spread> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let mean = sorted.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (sorted.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    Some(Spread {
        count: n,
        mean,
        sd,
        p5: percentile(&sorted, 0.05),
        p50: percentile(&sorted, 0.5),
        p95: percentile(&sorted, 0.95),
    })
}

/// The `p`-quantile of sorted values, interpolated between the two nearest (numpy's
/// default, Hyndman and Fan's type 7).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    let at = p * (sorted.len() - 1) as f64;
    let (low, high) = (at.floor() as usize, at.ceil() as usize);
    sorted[low] + (at - low as f64) * (sorted[high] - sorted[low])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against numpy's `percentile` and `std(ddof=1)` for 1…10: 1.45, 5.5, 9.55, 3.02765.
    #[test]
    fn percentiles_are_numpys() {
        let values: Vec<f64> = (1..=10).rev().map(f64::from).collect();
        let s = spread(&values).expect("a spread");
        assert_eq!(s.count, 10);
        assert!((s.mean - 5.5).abs() < 1e-12);
        assert!((s.p5 - 1.45).abs() < 1e-12 && (s.p50 - 5.5).abs() < 1e-12);
        assert!((s.p95 - 9.55).abs() < 1e-12);
        assert!((s.sd - 3.0276503540974917).abs() < 1e-12);
        assert_eq!(spread(&[f64::NAN]), None);
    }
}

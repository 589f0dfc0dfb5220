use crate::pipeline::Trajectory;

/// A value with 12 significant digits, as `%.12g` would print it.
pub fn format_value(v: f64) -> String {
    // Zero has no sign worth printing (`-0` from a product with a negative factor).
    if v == 0.0 {
        return "0".to_string();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let exponent = v.abs().log10().floor() as i32;
    if (-5..12).contains(&exponent) {
        let decimals = (11 - exponent).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.')
        } else {
            &s
        };
        s.to_string()
    } else {
        let s = format!("{v:.11e}");
        match s.split_once('e') {
            Some((mantissa, exp)) => {
                let m = if mantissa.contains('.') {
                    mantissa.trim_end_matches('0').trim_end_matches('.')
                } else {
                    mantissa
                };
                format!("{m}e{exp}")
            }
            None => s,
        }
    }
}

/// `time,<names…>` then one row per output time.
pub fn trajectory_csv(t: &Trajectory) -> String {
    let mut out = String::from("time");
    for n in &t.names {
        out.push(',');
        out.push_str(n);
    }
    out.push('\n');
    for (time, row) in t.times.iter().zip(&t.rows) {
        out.push_str(&format_value(*time));
        for v in row {
            out.push(',');
            out.push_str(&format_value(*v));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twelve_significant_digits() {
        assert_eq!(format_value(0.030000000000000002), "0.03");
        assert_eq!(format_value(-24.467_796_672_291_23), "-24.4677966723");
        assert_eq!(format_value(5.000065189250e-04), "0.000500006518925");
        assert_eq!(format_value(1.5e-9), "1.5e-9");
        assert_eq!(format_value(0.0), "0");
        assert_eq!(format_value(2.0e13), "2e13");
    }
}

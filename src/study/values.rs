//! The values a sweep gives a parameter: a list (`200,250,300`), a range of COUNT points
//! with both ends (`120:240:7`, as `linspace`) or a logarithmic one (`1e3:1e5:5:log`).

/// The most runs one sweep may ask for (a shard of it runs fewer).
pub const MAX_RUNS: usize = 10_000_000;

/// The values `spec` names, or what is wrong with it.
pub fn parse_values(spec: &str) -> Result<Vec<f64>, String> {
    let spec = spec.trim();
    if spec.is_empty() {
        return Err("no values".into());
    }
    let number = |text: &str| -> Result<f64, String> {
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|_| format!("`{}` is not a number", text.trim()))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{}` is not a finite number", text.trim()))
        }
    };
    if !spec.contains(':') {
        return spec.split(',').map(number).collect();
    }
    let parts: Vec<&str> = spec.split(':').collect();
    let (start, stop, count, log) = match parts[..] {
        [a, b, n] => (number(a)?, number(b)?, n, false),
        [a, b, n, "log"] => (number(a)?, number(b)?, n, true),
        _ => {
            return Err(format!(
                "`{spec}`: a range is START:STOP:COUNT or START:STOP:COUNT:log"
            ))
        }
    };
    let count: usize = count
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a count of points", count.trim()))?;
    if count == 0 {
        return Err(format!("`{spec}` has no points: COUNT is at least 1"));
    }
    if count > MAX_RUNS {
        return Err(format!("`{spec}`: at most {MAX_RUNS} points"));
    }
    if log && (start <= 0.0 || stop <= 0.0) {
        return Err(format!("`{spec}`: a logarithmic range needs positive ends"));
    }
    let at = |k: usize| {
        // The ends exactly as written.
        if k == 0 || count == 1 {
            return start;
        }
        if k + 1 == count {
            return stop;
        }
        let s = k as f64 / (count - 1) as f64;
        if log {
            (start.ln() + s * (stop.ln() - start.ln())).exp()
        } else {
            start + s * (stop - start)
        }
    };
    Ok((0..count).map(at).collect())
}

#[cfg(test)]
mod tests {
    use super::parse_values;

    #[test]
    fn lists_ranges_and_logarithmic_ranges() {
        assert_eq!(parse_values("200,250,300"), Ok(vec![200.0, 250.0, 300.0]));
        assert_eq!(
            parse_values("120:240:7"),
            Ok(vec![120.0, 140.0, 160.0, 180.0, 200.0, 220.0, 240.0])
        );
        assert_eq!(parse_values("5:9:1"), Ok(vec![5.0]));
        let log = parse_values("1e3:1e5:3:log").expect("a range");
        assert!(
            (log[1] - 1e4).abs() < 1e-9 && log[0] == 1e3 && log[2] == 1e5,
            "{log:?}"
        );
        for bad in [
            "",
            "1,x",
            "1:2:0",
            "1:2",
            "1:2:3:lin",
            "0:10:3:log",
            "1:2:-1",
            "inf,1",
        ] {
            assert!(parse_values(bad).is_err(), "{bad}");
        }
    }
}

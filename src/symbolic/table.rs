//! Tables of (x, y) points, interpolated linearly inside and held at the end values outside.

/// How values between the points are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Interpolation {
    /// Straight lines between points.
    Linear,
    /// Constant from each point up to the next: the slopes of a linear table.
    Steps,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub name: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub interpolation: Interpolation,
}

impl Table {
    /// A linear table; `xs` must be increasing with at least two points, and a value
    /// given twice is a step (the value at it is the one after).
    pub fn linear(name: impl Into<String>, xs: Vec<f64>, ys: Vec<f64>) -> Table {
        Table {
            name: name.into(),
            xs,
            ys,
            interpolation: Interpolation::Linear,
        }
    }

    /// What orders two tables in canonical expressions.
    pub fn key(&self) -> (&str, Interpolation) {
        (&self.name, self.interpolation)
    }

    /// The segment holding `x`: the index `i` with xs[i] ≤ x < xs[i+1], clamped.
    fn segment(&self, x: f64) -> usize {
        let last = self.xs.len() - 2;
        match self.xs.partition_point(|&p| p <= x) {
            0 => 0,
            i => (i - 1).min(last),
        }
    }

    pub fn at(&self, x: f64) -> f64 {
        let n = self.xs.len();
        if x.is_nan() {
            return f64::NAN;
        }
        match self.interpolation {
            Interpolation::Linear => {
                if x <= self.xs[0] {
                    return self.ys[0];
                }
                if x >= self.xs[n - 1] {
                    return self.ys[n - 1];
                }
                let i = self.segment(x);
                let w = (x - self.xs[i]) / (self.xs[i + 1] - self.xs[i]);
                self.ys[i] + w * (self.ys[i + 1] - self.ys[i])
            }
            Interpolation::Steps => {
                if x < self.xs[0] || x >= self.xs[n - 1] {
                    return 0.0;
                }
                self.ys[self.segment(x)]
            }
        }
    }

    /// The name of the table the model declares: a table of slopes is named after it
    /// (see [`Table::slopes`]).
    pub fn declared_name(&self) -> &str {
        match self.interpolation {
            Interpolation::Linear => &self.name,
            Interpolation::Steps => self.name.strip_prefix('d').unwrap_or(&self.name),
        }
    }

    /// The derivative of a linear table: its slope on each segment, zero outside.
    pub fn slopes(&self) -> Table {
        let mut ys: Vec<f64> = self
            .xs
            .windows(2)
            .zip(self.ys.windows(2))
            // A step (an input given twice) has no slope of its own.
            .map(|(x, y)| {
                if x[1] > x[0] {
                    (y[1] - y[0]) / (x[1] - x[0])
                } else {
                    0.0
                }
            })
            .collect();
        ys.push(0.0);
        Table {
            name: format!("d{}", self.name),
            xs: self.xs.clone(),
            ys,
            interpolation: Interpolation::Steps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_inside_and_flat_outside() {
        let t = Table::linear("t", vec![0.0, 1.0, 3.0], vec![1.0, 3.0, 2.0]);
        assert_eq!(t.at(-5.0), 1.0);
        assert_eq!(t.at(0.5), 2.0);
        assert_eq!(t.at(2.0), 2.5);
        assert_eq!(t.at(3.0), 2.0);
        assert_eq!(t.at(9.0), 2.0);
        let s = t.slopes();
        assert_eq!((t.declared_name(), s.declared_name()), ("t", "t"));
        assert_eq!(
            (s.at(-1.0), s.at(0.5), s.at(2.0), s.at(4.0)),
            (0.0, 2.0, -0.5, 0.0)
        );
    }
}

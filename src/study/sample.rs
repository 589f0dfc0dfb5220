//! Random parameter values for Monte Carlo runs: `normal(4550,200)`, `uniform(150,220)`,
//! `lognormal(MU,SIGMA)` (of the logarithm). Run k's values come from its own stream of
//! one seeded generator (ChaCha8, whose streams are fixed by its specification), so a
//! run draws the same values whatever the number of threads or the shard it is in.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal, Normal, Uniform};

/// A parameter's distribution.
#[derive(Clone, Debug, PartialEq)]
pub enum Law {
    Normal(Normal<f64>),
    Uniform(Uniform<f64>),
    LogNormal(LogNormal<f64>),
}

impl Law {
    /// `normal(4550, 200)`, or what is wrong with it.
    pub fn parse(spec: &str) -> Result<Law, String> {
        let spec = spec.trim();
        let (name, args) = spec
            .strip_suffix(')')
            .and_then(|s| s.split_once('('))
            .ok_or_else(|| format!("`{spec}` is not NAME(ARGUMENTS)"))?;
        let args: Vec<f64> = args
            .split(',')
            .map(|a| {
                a.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("`{}` is not a finite number", a.trim()))
            })
            .collect::<Result<_, _>>()?;
        let two = |what: &str| match args[..] {
            [a, b] => Ok((a, b)),
            _ => Err(format!("{name} takes two numbers: {what}")),
        };
        match name.trim() {
            "normal" => {
                let (mean, sd) = two("the mean and the standard deviation")?;
                Normal::new(mean, sd)
                    .ok()
                    .filter(|_| sd > 0.0)
                    .map(Law::Normal)
                    .ok_or_else(|| format!("`{spec}`: the standard deviation must be positive"))
            }
            "uniform" => {
                let (low, high) = two("the least and the greatest value")?;
                Uniform::new(low, high)
                    .map(Law::Uniform)
                    .map_err(|_| format!("`{spec}`: the least value must be below the greatest"))
            }
            "lognormal" => {
                let (mu, sigma) = two("the mean and the deviation of the logarithm")?;
                LogNormal::new(mu, sigma)
                    .ok()
                    .filter(|_| sigma > 0.0)
                    .map(Law::LogNormal)
                    .ok_or_else(|| format!("`{spec}`: the deviation must be positive"))
            }
            other => Err(format!(
                "`{other}` is not a distribution: normal(MEAN,SD), uniform(LOW,HIGH) or lognormal(MU,SIGMA)"
            )),
        }
    }

    fn draw(&self, rng: &mut ChaCha8Rng) -> f64 {
        match self {
            Law::Normal(d) => d.sample(rng),
            Law::Uniform(d) => d.sample(rng),
            Law::LogNormal(d) => d.sample(rng),
        }
    }
}

/// The values of run `k` for `laws`, in order.
pub fn draw<'a>(laws: impl IntoIterator<Item = &'a Law>, seed: u64, k: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k as u64);
    laws.into_iter().map(|l| l.draw(&mut rng)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laws_parse_and_bad_ones_say_why() {
        assert!(matches!(
            Law::parse("normal(4550, 200)"),
            Ok(Law::Normal(_))
        ));
        assert!(matches!(
            Law::parse("uniform(150,220)"),
            Ok(Law::Uniform(_))
        ));
        assert!(matches!(
            Law::parse("lognormal(0,0.1)"),
            Ok(Law::LogNormal(_))
        ));
        for bad in [
            "normal(1)",
            "normal(1,-2)",
            "uniform(3,1)",
            "gauss(1,2)",
            "normal 1,2",
            "normal(1,x)",
        ] {
            assert!(Law::parse(bad).is_err(), "{bad}");
        }
    }

    /// The same run draws the same values; other runs draw others.
    #[test]
    fn runs_draw_their_own_reproducible_values() {
        let laws = [
            Law::parse("uniform(0,1)").expect("a law"),
            Law::parse("normal(0,1)").expect("a law"),
        ];
        assert_eq!(draw(&laws, 7, 12), draw(&laws, 7, 12));
        assert_ne!(draw(&laws, 7, 12), draw(&laws, 7, 13));
        assert_ne!(draw(&laws, 7, 12), draw(&laws, 8, 12));
    }
}

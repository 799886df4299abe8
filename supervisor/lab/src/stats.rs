//! The statistics every report of peg uses (`peg sweep --summary`,
//! `peg learn`, docs/experiments.md): mean, sd and Student's t 95 %
//! interval of a column, and rates with the Wilson score interval. One
//! module, so that every command quotes the same interval for the same
//! numbers. Pure functions; no I/O.

use serde::Serialize;

/// Mean, standard deviation and 95 % confidence interval of one numeric
/// column in one group.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stat {
    pub column: String,
    /// Rows with a value (an empty cell, e.g. `capture_tick` without a capture, is none).
    pub n: usize,
    pub mean: Option<f64>,
    /// Sample standard deviation (n - 1); none below 2 values.
    pub sd: Option<f64>,
    /// Student's t interval of the mean; none below 2 values.
    pub ci95: Option<[f64; 2]>,
}

/// A rate (a boolean column, or one outcome) with its Wilson 95 % interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rate {
    /// `evader.reached`, or `outcome=captured`.
    pub column: String,
    pub n: usize,
    /// Rows where it holds.
    pub k: usize,
    pub rate: Option<f64>,
    pub ci95: Option<[f64; 2]>,
}

/// Two-sided 95 % quantile of Student's t with `df` degrees of freedom.
///
/// Written out rather than taken from a statistics crate (statrs would
/// bring a linear-algebra stack for one number): a table to 4 decimals for
/// df 1..30, then the Cornish-Fisher expansion around the normal quantile,
/// within 1e-4 from df 30 on (checked in the tests against the table's
/// last entries).
pub fn t95(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281, 2.2010,
        2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860, 2.0796, 2.0739,
        2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423,
    ];
    if (1..=30).contains(&df) {
        return T[df - 1];
    }
    if df == 0 {
        return f64::NAN;
    }
    let z = 1.959_963_984_540_054_f64;
    let v = df as f64;
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * v)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
}

/// Mean, sd and Student's t interval of `xs`.
pub fn stat(column: &str, xs: &[f64]) -> Stat {
    let n = xs.len();
    if n == 0 {
        return Stat {
            column: column.into(),
            n,
            mean: None,
            sd: None,
            ci95: None,
        };
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Stat {
            column: column.into(),
            n,
            mean: Some(mean),
            sd: None,
            ci95: None,
        };
    }
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    let sd = var.sqrt();
    let half = t95(n - 1) * sd / (n as f64).sqrt();
    Stat {
        column: column.into(),
        n,
        mean: Some(mean),
        sd: Some(sd),
        ci95: Some([mean - half, mean + half]),
    }
}

/// `k` of `n` with the Wilson score 95 % interval (good for small n and
/// rates near 0 or 1, unlike the normal approximation).
pub fn rate(column: &str, k: usize, n: usize) -> Rate {
    if n == 0 {
        return Rate {
            column: column.into(),
            n,
            k,
            rate: None,
            ci95: None,
        };
    }
    let z = 1.959_963_984_540_054_f64;
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    Rate {
        column: column.into(),
        n,
        k,
        rate: Some(p),
        ci95: Some([(centre - half).max(0.0), (centre + half).min(1.0)]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_and_intervals() {
        // The expansion joins the table at its end.
        for df in [29, 30] {
            let v = df as f64;
            let z = 1.959_963_984_540_054_f64;
            let cf = z
                + (z.powi(3) + z) / (4.0 * v)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
                + (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z)
                    / (384.0 * v * v * v);
            assert!((cf - t95(df)).abs() < 1e-4, "df {df}: {cf} vs {}", t95(df));
        }
        assert!((t95(60) - 2.0003).abs() < 1e-4);
        assert!((t95(120) - 1.9799).abs() < 1e-4);
        let s = stat("x", &[1.0, 2.0, 3.0, 6.0]);
        assert_eq!(s.mean, Some(3.0));
        // sd = sqrt(14/3); half = t(3) * sd / 2
        let sd = (14.0f64 / 3.0).sqrt();
        assert!((s.sd.unwrap() - sd).abs() < 1e-12);
        let half = 3.1824 * sd / 2.0;
        let ci = s.ci95.unwrap();
        assert!((ci[0] - (3.0 - half)).abs() < 1e-12 && (ci[1] - (3.0 + half)).abs() < 1e-12);
        assert_eq!(stat("x", &[2.0]).ci95, None);
        // Wilson: 0 of 10 is [0, 0.2775].
        let r = rate("r", 0, 10);
        assert_eq!(r.ci95.unwrap()[0], 0.0);
        assert!((r.ci95.unwrap()[1] - 0.27753).abs() < 1e-4);
        let r = rate("r", 5, 10);
        let ci = r.ci95.unwrap();
        assert!((ci[0] - 0.23659).abs() < 1e-4 && (ci[1] - 0.76341).abs() < 1e-4);
    }
}

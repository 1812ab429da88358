//! Frame-time verdicts for `capture`: a budget (`--budget-p99-ms`, `--budget-median-ms`) that fails
//! a run, and a comparison with a baseline capture (`--baseline OLD.json`) that says whether the
//! difference is beyond run-to-run noise.
//!
//! The comparison is a **bootstrap confidence interval of the ratio of medians** (new / old), as
//! criterion reports its change estimates, with a noise threshold: "slower" when the whole 95 %
//! interval lies above `1 + noise`, "faster" when it lies below `1 − noise`, "no difference"
//! otherwise. Why this and not a rank test such as Mann–Whitney U: frame times are skewed and
//! heavy-tailed (a hitch is ten medians), so the median is the statistic to compare, and the
//! bootstrap needs no assumption about the distribution; but with hundreds of frames a significance
//! test alone flags shifts of 1 % that this host's own phases (two speeds alternating within a
//! process, see `docs/performance.md`) produce between identical runs. An interval of the ratio
//! says how large the change is, and the threshold (default 5 %) says how large a change has to be
//! to count. Resampling uses a fixed seed, so a verdict is reproducible from the two files.
//!
//! When both runs rendered the same views (a replay of one recording or path: same level, path and
//! frame count), frame `i` of one run is paired with frame `i` of the other and the statistic is
//! the median of the per-frame ratios, bootstrapped over frames. Pairing takes out the spread
//! between views, which dominates a path's frame times (a spawn view can cost 3x the median): on
//! `proc:1`'s recorded path, two runs of one build gave an unpaired interval of 0.67-1.46 and a
//! paired one of 0.995-1.084.
//!
//! Everything here is plain arithmetic on `f64` slices, with no terminal or file access, so tests
//! check verdicts on fixed synthetic series.

use crate::procgen::rng::Rng;
use serde_json::{json, Value};

/// Frame-time limits; a run exceeding any fails.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Budget {
    pub p99_ms: Option<f64>,
    pub median_ms: Option<f64>,
}

/// The outcome of a budget check.
#[derive(Clone, Debug, PartialEq)]
pub struct BudgetVerdict {
    pub passed: bool,
    /// One line, e.g. `budget exceeded: p99 23.4 ms > 16.7 ms`.
    pub line: String,
}

impl Budget {
    /// A clear error for a limit that is not a positive finite number.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("p99", self.p99_ms), ("median", self.median_ms)] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!(
                        "--budget-{name}-ms must be a positive number of milliseconds, got {v}"
                    ));
                }
            }
        }
        Ok(())
    }

    pub fn is_set(&self) -> bool {
        self.p99_ms.is_some() || self.median_ms.is_some()
    }

    /// Check a run's p99 and median against the limits set.
    pub fn check(&self, p99_ms: f64, median_ms: f64) -> BudgetVerdict {
        let mut over = Vec::new();
        let mut within = Vec::new();
        for (name, limit, value) in [
            ("p99", self.p99_ms, p99_ms),
            ("median", self.median_ms, median_ms),
        ] {
            if let Some(limit) = limit {
                let v = ms_beside(value, limit);
                if value > limit {
                    over.push(format!("{name} {v} ms > {limit} ms"));
                } else {
                    within.push(format!("{name} {v} ms <= {limit} ms"));
                }
            }
        }
        if over.is_empty() {
            BudgetVerdict {
                passed: true,
                line: format!("within budget: {}", within.join(", ")),
            }
        } else {
            BudgetVerdict {
                passed: false,
                line: format!("budget exceeded: {}", over.join(", ")),
            }
        }
    }

    /// The budget and its verdict for the summary JSON.
    pub fn to_json(&self, v: &BudgetVerdict) -> Value {
        json!({
            "p99_ms": self.p99_ms,
            "median_ms": self.median_ms,
            "passed": v.passed,
            "verdict": v.line,
        })
    }
}

/// `value` with one decimal, or more where one would print it on the wrong side of `limit`
/// (`16.74` beside `16.7`, `0.3` beside `0.01` stay readable and true).
fn ms_beside(value: f64, limit: f64) -> String {
    for d in 1..=4 {
        let s = format!("{value:.d$}");
        let r: f64 = s.parse().unwrap_or(value);
        if (r > limit) == (value > limit) {
            return s;
        }
    }
    format!("{value}")
}

/// What a baseline comparison found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Change {
    Slower,
    Faster,
    NoDifference,
}

impl Change {
    pub fn name(self) -> &'static str {
        match self {
            Change::Slower => "slower",
            Change::Faster => "faster",
            Change::NoDifference => "no difference",
        }
    }
}

/// How a comparison is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompareConfig {
    /// Relative change below which a difference is run-to-run noise (0.05 = 5 %).
    pub noise: f64,
    /// Bootstrap resamples.
    pub resamples: usize,
    /// Confidence level of the interval (0.95).
    pub confidence: f64,
    /// Seed of the resampling.
    pub seed: u64,
    /// Frame `i` of both series shows the same view: compare per-frame ratios.
    pub paired: bool,
}

impl Default for CompareConfig {
    fn default() -> Self {
        CompareConfig {
            noise: 0.05,
            resamples: 2000,
            confidence: 0.95,
            seed: 0x5EED_F4A3,
            paired: false,
        }
    }
}

/// The comparison of a run with its baseline.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    pub change: Change,
    pub old_median_ms: f64,
    pub new_median_ms: f64,
    /// New median over old median (paired: the median of the per-frame ratios).
    pub ratio: f64,
    /// The bootstrap interval of the ratio.
    pub ci: (f64, f64),
    pub config: CompareConfig,
}

impl Comparison {
    /// One line, e.g. `slower than the baseline: median 13.0 ms against 10.0 ms, ratio 1.30 (95 % CI
    /// 1.27-1.33; noise +-5 %)`.
    pub fn line(&self) -> String {
        let what = match self.change {
            Change::Slower => "slower than the baseline",
            Change::Faster => "faster than the baseline",
            Change::NoDifference => "no difference from the baseline",
        };
        format!(
            "{what}: median {:.2} ms against {:.2} ms, ratio {:.3} ({:.0} % CI {:.3}-{:.3}; noise +-{:.0} %)",
            self.new_median_ms,
            self.old_median_ms,
            self.ratio,
            self.config.confidence * 100.0,
            self.ci.0,
            self.ci.1,
            self.config.noise * 100.0
        )
    }

    pub fn to_json(&self, baseline: &str) -> Value {
        json!({
            "file": baseline,
            "verdict": self.change.name(),
            "line": self.line(),
            "old_median_ms": self.old_median_ms,
            "new_median_ms": self.new_median_ms,
            "median_ratio": self.ratio,
            "ci": [self.ci.0, self.ci.1],
            "paired": self.config.paired,
            "statistic": format!(
                "bootstrap {:.0} % confidence interval of the {}, {} resamples, noise threshold {:.0} %",
                self.config.confidence * 100.0,
                if self.config.paired {
                    "median of per-frame ratios (same views)"
                } else {
                    "ratio of medians"
                },
                self.config.resamples,
                self.config.noise * 100.0
            ),
        })
    }
}

fn median_in_place(v: &mut [f64]) -> f64 {
    let n = v.len();
    let mid = n / 2;
    let (_, &mut hi, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    if n % 2 == 1 {
        hi
    } else {
        let lo = v[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + hi)
    }
}

/// The median of `v` (0 for an empty slice).
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    median_in_place(&mut v.to_vec())
}

fn check_series(name: &str, v: &[f64]) -> Result<(), String> {
    if v.len() < 2 {
        return Err(format!(
            "the {name} series has {} frame(s); a comparison needs at least 2",
            v.len()
        ));
    }
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(format!(
            "the {name} series holds {x}, not a positive frame time"
        ));
    }
    Ok(())
}

/// Compare frame times `new` with `old` (milliseconds per frame, in any order).
pub fn compare(old: &[f64], new: &[f64], cfg: &CompareConfig) -> Result<Comparison, String> {
    check_series("baseline", old)?;
    check_series("new", new)?;
    if !(cfg.noise.is_finite() && (0.0..1.0).contains(&cfg.noise)) {
        return Err(format!(
            "the noise threshold must be in [0, 1), got {}",
            cfg.noise
        ));
    }
    if cfg.resamples < 100 || !(0.5..1.0).contains(&cfg.confidence) {
        return Err(
            "a comparison needs at least 100 resamples and a confidence in [0.5, 1)".into(),
        );
    }
    if cfg.paired && old.len() != new.len() {
        return Err(format!(
            "a paired comparison needs series of one length, got {} and {}",
            old.len(),
            new.len()
        ));
    }
    let (old_median_ms, new_median_ms) = (median(old), median(new));
    let mut rng = Rng::new(cfg.seed);
    if cfg.paired {
        let per_frame: Vec<f64> = old.iter().zip(new).map(|(o, n)| n / o).collect();
        let mut buf = Vec::with_capacity(per_frame.len());
        let ratios: Vec<f64> = (0..cfg.resamples)
            .map(|_| {
                buf.clear();
                let n = per_frame.len();
                buf.extend((0..n).map(|_| per_frame[rng.below(n)]));
                median_in_place(&mut buf)
            })
            .collect();
        return Ok(verdict(
            ratios,
            median(&per_frame),
            old_median_ms,
            new_median_ms,
            cfg,
        ));
    }
    let mut draw = |src: &[f64], buf: &mut Vec<f64>| {
        buf.clear();
        let n = src.len();
        buf.extend((0..n).map(|_| src[rng.below(n)]));
        median_in_place(buf)
    };
    let (mut a, mut b) = (Vec::with_capacity(old.len()), Vec::with_capacity(new.len()));
    let ratios: Vec<f64> = (0..cfg.resamples)
        .map(|_| {
            let o = draw(old, &mut a);
            draw(new, &mut b) / o
        })
        .collect();
    Ok(verdict(
        ratios,
        new_median_ms / old_median_ms,
        old_median_ms,
        new_median_ms,
        cfg,
    ))
}

/// The interval of bootstrapped `ratios` and the verdict it gives.
fn verdict(
    mut ratios: Vec<f64>,
    ratio: f64,
    old_median_ms: f64,
    new_median_ms: f64,
    cfg: &CompareConfig,
) -> Comparison {
    ratios.sort_by(f64::total_cmp);
    let tail = (1.0 - cfg.confidence) / 2.0;
    let at =
        |q: f64| ratios[((q * (ratios.len() - 1) as f64).round() as usize).min(ratios.len() - 1)];
    let ci = (at(tail), at(1.0 - tail));
    let change = if ci.0 > 1.0 + cfg.noise {
        Change::Slower
    } else if ci.1 < 1.0 - cfg.noise {
        Change::Faster
    } else {
        Change::NoDifference
    };
    Comparison {
        change,
        old_median_ms,
        new_median_ms,
        ratio,
        ci,
        config: *cfg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budgets_pass_and_fail_with_one_line() {
        let b = Budget {
            p99_ms: Some(16.7),
            median_ms: None,
        };
        let v = b.check(23.4, 10.0);
        assert!(!v.passed);
        assert_eq!(v.line, "budget exceeded: p99 23.4 ms > 16.7 ms");
        let v = b.check(12.0, 10.0);
        assert!(v.passed, "{v:?}");
        assert_eq!(v.line, "within budget: p99 12.0 ms <= 16.7 ms");
        assert_eq!(
            b.check(16.74, 1.0).line,
            "budget exceeded: p99 16.74 ms > 16.7 ms"
        );
        let tiny = Budget {
            p99_ms: Some(0.01),
            median_ms: None,
        };
        assert_eq!(
            tiny.check(0.3, 0.2).line,
            "budget exceeded: p99 0.3 ms > 0.01 ms"
        );
        let both = Budget {
            p99_ms: Some(30.0),
            median_ms: Some(8.0),
        };
        assert_eq!(
            both.check(20.0, 9.5).line,
            "budget exceeded: median 9.5 ms > 8 ms"
        );
        assert!(Budget {
            p99_ms: Some(-1.0),
            median_ms: None
        }
        .validate()
        .is_err());
        assert!(Budget {
            p99_ms: None,
            median_ms: Some(f64::NAN)
        }
        .validate()
        .is_err());
    }

    #[test]
    fn medians_of_odd_and_even_lengths() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&[]), 0.0);
    }

    /// `n` frame times of one fixed distribution: a median of 10 ms, log-normal spread of about
    /// 10 %, and one hitch of 3x in every 50 frames, from a fixed seed.
    fn synthetic(seed: u64, n: usize) -> Vec<f64> {
        let mut r = Rng::new(seed);
        (0..n)
            .map(|i| {
                // Box-Muller: a standard normal from two uniforms.
                let (u, v) = (r.unit().max(1e-12), r.unit());
                let z = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
                let hitch = if i % 50 == 49 { 3.0 } else { 1.0 };
                10.0 * (0.1 * z).exp() * hitch
            })
            .collect()
    }

    #[test]
    fn two_series_of_one_distribution_show_no_difference() {
        let cfg = CompareConfig::default();
        let (a, b) = (synthetic(1, 300), synthetic(2, 300));
        let c = compare(&a, &b, &cfg).unwrap();
        assert_eq!(c.change, Change::NoDifference, "{}", c.line());
        assert!(c.ci.0 < 1.0 && c.ci.1 > 1.0, "{c:?}");
        assert!(c.line().starts_with("no difference"), "{}", c.line());
        // Reproducible: the same files give the same verdict and interval.
        assert_eq!(compare(&a, &b, &cfg).unwrap(), c);
    }

    #[test]
    fn a_series_shifted_by_30_percent_is_slower_and_back_is_faster() {
        let cfg = CompareConfig::default();
        let a = synthetic(1, 300);
        let b: Vec<f64> = synthetic(2, 300).iter().map(|x| x * 1.3).collect();
        let c = compare(&a, &b, &cfg).unwrap();
        assert_eq!(c.change, Change::Slower, "{}", c.line());
        assert!((c.ratio - 1.3).abs() < 0.05, "{c:?}");
        assert!(c.ci.0 <= c.ratio && c.ratio <= c.ci.1, "{c:?}");
        assert!(c.line().starts_with("slower"), "{}", c.line());
        let back = compare(&b, &a, &cfg).unwrap();
        assert_eq!(back.change, Change::Faster, "{}", back.line());
        // A 3 % shift is inside the 5 % noise threshold: no difference.
        let small: Vec<f64> = synthetic(2, 300).iter().map(|x| x * 1.03).collect();
        let c = compare(&a, &small, &cfg).unwrap();
        assert_eq!(c.change, Change::NoDifference, "{}", c.line());
        assert!(c.ratio > 1.0, "{c:?}");
    }

    #[test]
    fn paired_comparisons_of_one_distribution_and_of_a_shift() {
        let cfg = CompareConfig {
            paired: true,
            ..CompareConfig::default()
        };
        let (a, b) = (synthetic(1, 300), synthetic(2, 300));
        let c = compare(&a, &b, &cfg).unwrap();
        assert_eq!(c.change, Change::NoDifference, "{}", c.line());
        let slow: Vec<f64> = b.iter().map(|x| x * 1.3).collect();
        let c = compare(&a, &slow, &cfg).unwrap();
        assert_eq!(c.change, Change::Slower, "{}", c.line());
        // The same views rendered 30 % slower, frame by frame: the interval is tight around 1.3.
        let same: Vec<f64> = a.iter().map(|x| x * 1.3).collect();
        let c = compare(&a, &same, &cfg).unwrap();
        assert!(
            (c.ci.0 - 1.3).abs() < 1e-9 && (c.ci.1 - 1.3).abs() < 1e-9,
            "{c:?}"
        );
        assert!(compare(&a, &b[..10], &cfg).is_err());
    }

    #[test]
    fn comparisons_refuse_short_or_broken_series() {
        let cfg = CompareConfig::default();
        assert!(compare(&[1.0], &[1.0, 2.0], &cfg).is_err());
        assert!(compare(&[1.0, f64::NAN], &[1.0, 2.0], &cfg).is_err());
        assert!(compare(&[1.0, 2.0], &[0.0, 2.0], &cfg).is_err());
    }
}

//! Streaming statistics of one recorded signal: every statistic an `expect` can name
//! (`max`, `min`, `mean`, `rms`, `final`), kept in O(1) memory per signal.

use crate::plan::Statistic;

/// Count, sum, sum of squares, extremes and the last value of a series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    pub count: usize,
    pub sum: f64,
    pub sum_sq: f64,
    pub min: f64,
    pub max: f64,
    pub last: f64,
}

impl Default for Stats {
    fn default() -> Self {
        Stats {
            count: 0,
            sum: 0.0,
            sum_sq: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            // Never read while the series is empty; a number so that equal runs compare equal.
            last: 0.0,
        }
    }
}

impl Stats {
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        self.sum += x;
        self.sum_sq += x * x;
        self.min = self.min.min(x);
        self.max = self.max.max(x);
        self.last = x;
    }

    /// The statistics of `self`'s series followed by `later`'s.
    pub fn merged(&self, later: &Stats) -> Stats {
        if later.count == 0 {
            return *self;
        }
        Stats {
            count: self.count + later.count,
            sum: self.sum + later.sum,
            sum_sq: self.sum_sq + later.sum_sq,
            min: self.min.min(later.min),
            max: self.max.max(later.max),
            last: later.last,
        }
    }

    pub fn mean(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum / self.count as f64)
    }

    pub fn rms(&self) -> Option<f64> {
        (self.count > 0).then(|| (self.sum_sq / self.count as f64).sqrt())
    }

    /// The statistic, or `None` for an empty series.
    pub fn get(&self, s: Statistic) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        Some(match s {
            Statistic::Max => self.max,
            Statistic::Min => self.min,
            Statistic::Mean => self.sum / self.count as f64,
            Statistic::Rms => (self.sum_sq / self.count as f64).sqrt(),
            Statistic::Final => self.last,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn direct(xs: &[f64], s: Statistic) -> f64 {
        let n = xs.len() as f64;
        match s {
            Statistic::Max => xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Statistic::Min => xs.iter().copied().fold(f64::INFINITY, f64::min),
            Statistic::Mean => xs.iter().sum::<f64>() / n,
            Statistic::Rms => (xs.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
            Statistic::Final => xs[xs.len() - 1],
        }
    }

    const ALL: [Statistic; 5] = [
        Statistic::Max,
        Statistic::Min,
        Statistic::Mean,
        Statistic::Rms,
        Statistic::Final,
    ];

    proptest! {
        /// Each streamed statistic equals a direct computation over the recorded series,
        /// also when the series is recorded in two parts and merged (two steps of a run).
        #[test]
        fn streamed_statistics_equal_direct_ones(
            xs in prop::collection::vec(-1e3f64..1e3, 1..200),
            split in 0usize..200,
        ) {
            let mut whole = Stats::default();
            xs.iter().for_each(|x| whole.push(*x));
            let k = split.min(xs.len());
            let (mut a, mut b) = (Stats::default(), Stats::default());
            xs[..k].iter().for_each(|x| a.push(*x));
            xs[k..].iter().for_each(|x| b.push(*x));
            let merged = a.merged(&b);
            for s in ALL {
                let want = direct(&xs, s);
                for got in [whole.get(s), merged.get(s)] {
                    let got = got.unwrap_or(f64::NAN);
                    prop_assert!((got - want).abs() <= 1e-9 * (1.0 + want.abs()), "{s:?}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn an_empty_series_has_no_statistics() {
        for s in ALL {
            assert_eq!(Stats::default().get(s), None);
        }
    }
}

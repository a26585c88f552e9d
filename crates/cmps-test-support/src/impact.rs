//! The measures of an impact-pressure signal, shared by the wall-pressure validations
//! (tests/impact_pressure.rs in 2D, tests/impact_pressure_3d.rs in 3D) and applied alike to a
//! laboratory time series and to a run's probe, both as p/(ρgH) against t√(g/H):
//! - the first impact: the first time p exceeds a threshold, interpolated between samples;
//! - the first peak: the largest mean of p over a short window that starts within a search
//!   interval after the first impact (a particle method's pressure spikes from step to step,
//!   and the data are digitised from plots of filtered signals);
//! - the plateau: the mean of p over a fixed interval after the peak.
//!
//! Time means are over time (trapezoids over the signal's own samples), as a run's steps are
//! not evenly spaced.

/// A sampled signal: times in increasing order and the values at them.
#[derive(Clone, Debug, Default)]
pub struct Signal {
    pub t: Vec<f64>,
    pub p: Vec<f64>,
}

/// Where each measure is taken, in the signal's units (t√(g/H), p/(ρgH)).
#[derive(Clone, Copy, Debug)]
pub struct Windows {
    /// p that marks the first impact.
    pub threshold: f64,
    /// Length of the peak's averaging window.
    pub peak_window: f64,
    /// The peak's window starts within this long after the first impact.
    pub peak_search: f64,
    /// The plateau's interval.
    pub plateau: (f64, f64),
}

/// The three measures of a signal ([`Signal::measures`]).
#[derive(Clone, Copy, Debug)]
pub struct Measures {
    pub impact: f64,
    pub peak: f64,
    pub plateau: f64,
}

/// How far a measure may be from the data's, as a fraction of it, on each side; `None` is a
/// side the scheme under test does not meet (the test says by how much).
#[derive(Clone, Copy, Debug)]
pub struct Band {
    pub below: Option<f64>,
    pub above: Option<f64>,
}

impl Band {
    /// The failure, if the relative error `error` of `what` is outside the band.
    pub fn check(&self, what: &str, error: f64) -> Option<String> {
        let low = self.below.is_some_and(|b| error < -b);
        let high = self.above.is_some_and(|b| error > b);
        let bound = |b: Option<f64>, sign: &str, none: &str| b.map_or(none.to_string(), |b| format!("{sign}{} %", 100.0 * b));
        (low || high).then(|| format!("{what}: {:+.1} % is outside [{}, {}]", 100.0 * error, bound(self.below, "-", "-∞"), bound(self.above, "+", "+∞")))
    }
}

/// Number of window starts tried in the peak's search interval.
const PEAK_STARTS: usize = 200;

impl Signal {
    /// (t, p) of a data file: `#` comment lines, a header, then rows `t,p`, or `sensor,t,p`
    /// when `sensor` names the rows to keep. Sorted by time.
    pub fn read_data(path: &str, sensor: Option<&str>) -> Signal {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("data file {path}: {e}"));
        let mut rows: Vec<(f64, f64)> = text
            .lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .filter_map(|l| {
                let mut fields = l.split(',').map(str::trim);
                if let Some(sensor) = sensor {
                    (fields.next()? == sensor).then_some(())?;
                }
                Some((fields.next()?.parse().ok()?, fields.next()?.parse().ok()?))
            })
            .collect();
        assert!(!rows.is_empty(), "{path}: no rows{}", sensor.map_or(String::new(), |s| format!(" of sensor {s}")));
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (t, p) = rows.into_iter().unzip();
        Signal { t, p }
    }

    /// The piecewise-linear signal at `x` (held constant past its ends).
    pub fn at(&self, x: f64) -> f64 {
        let (t, p) = (&self.t, &self.p);
        let k = t.partition_point(|&s| s < x).clamp(1, t.len() - 1);
        let (t0, t1) = (t[k - 1], t[k]);
        if t1 == t0 {
            return p[k];
        }
        let s = ((x - t0) / (t1 - t0)).clamp(0.0, 1.0);
        p[k - 1] + s * (p[k] - p[k - 1])
    }

    /// Time mean of the piecewise-linear signal over [a, b].
    pub fn mean(&self, a: f64, b: f64) -> f64 {
        let grid: Vec<f64> = std::iter::once(a).chain(self.t.iter().copied().filter(|&s| s > a && s < b)).chain(std::iter::once(b)).collect();
        let integral: f64 = grid.windows(2).map(|w| 0.5 * (w[1] - w[0]) * (self.at(w[0]) + self.at(w[1]))).sum();
        integral / (b - a)
    }

    /// The first impact, first peak and plateau, taken in `windows`; `None` if the signal never
    /// reaches the impact threshold.
    pub fn measures(&self, windows: &Windows) -> Option<Measures> {
        let (t, p) = (&self.t, &self.p);
        let k = p.iter().position(|&x| x > windows.threshold)?;
        assert!(k > 0, "the signal starts above the impact threshold");
        let impact = t[k - 1] + (windows.threshold - p[k - 1]) * (t[k] - t[k - 1]) / (p[k] - p[k - 1]);
        let peak = (0..=PEAK_STARTS)
            .map(|n| impact + windows.peak_search * n as f64 / PEAK_STARTS as f64)
            .map(|s| self.mean(s, s + windows.peak_window))
            .fold(f64::NEG_INFINITY, f64::max);
        Some(Measures { impact, peak, plateau: self.mean(windows.plateau.0, windows.plateau.1) })
    }
}

/// (x − reference)/reference.
pub fn relative(x: f64, reference: f64) -> f64 {
    (x - reference) / reference
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ramp from 0 to 2 over t ∈ [1, 2], then 1 from t = 3 on: the measures by hand.
    #[test]
    fn measures_of_a_ramp_and_a_plateau() {
        let signal = Signal { t: vec![0.0, 1.0, 2.0, 3.0, 10.0], p: vec![0.0, 0.0, 2.0, 1.0, 1.0] };
        let windows = Windows { threshold: 0.5, peak_window: 0.5, peak_search: 2.0, plateau: (4.0, 8.0) };
        let m = signal.measures(&windows).unwrap();
        assert!((m.impact - 1.25).abs() < 1e-12, "impact {}", m.impact);
        // The best half-unit window has equal ends, 2(s − 1) = 2 − (s + ½ − 2): s = 11/6, where
        // its mean is 11/6 too; the search's starts are 0.01 apart, so within 1e-3 of it.
        assert!((m.peak - 11.0 / 6.0).abs() < 1e-3, "peak {}", m.peak);
        assert!((m.plateau - 1.0).abs() < 1e-12);
        assert!(Signal { t: vec![0.0, 1.0], p: vec![0.0, 0.1] }.measures(&windows).is_none());
        assert!(Band { below: Some(0.05), above: None }.check("x", -0.1).is_some());
        assert!(Band { below: Some(0.05), above: None }.check("x", 0.5).is_none());
    }
}

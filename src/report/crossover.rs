//! Where lights stop beating sampling: for a time budget t, the best error each
//! estimator reaches within t (its lower envelope in the error-time plane, as the
//! plot draws it), compared along t in log-log space.

use super::{EstimatorKind, Point, Report};

/// How a lights curve compares with the sampling curve over the times both were measured at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CrossoverKind {
    /// Lights have the smaller error up to `seconds`, sampling beyond it.
    Crosses,
    /// Lights have the smaller error wherever both were measured.
    LightsBetterThroughout,
    /// Sampling has the smaller error wherever both were measured.
    SamplingBetterThroughout,
    /// Sampling has the smaller error up to `seconds` (the quickest lights are slower
    /// than a sample or two), lights beyond it.
    LightsBetterBeyond,
    /// One of the curves has no points.
    NoOverlap,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Crossover {
    /// The lights curve (`lights median-cut sum`...).
    pub curve: String,
    pub kind: CrossoverKind,
    /// Where the curves cross (kind `crosses`): time per image and the error there.
    pub seconds: Option<f64>,
    pub rel_rmse: Option<f64>,
    /// The largest light count and samples per pixel measured at or before that time.
    pub lights: Option<usize>,
    pub spp: Option<u32>,
    /// When lights are better at the slowest sampled point: the time sampling would need
    /// to reach the lights' best error, extrapolated from its slowest point as
    /// `error ~ time^-1/2` (an estimate, not a measurement).
    pub sampling_would_need_seconds: Option<f64>,
}

/// `(log t, log e, point)` of the points that improve on every quicker one, by time.
fn envelope<'a>(points: &[&'a Point]) -> Vec<(f64, f64, &'a Point)> {
    let mut sorted: Vec<&Point> = points.iter().copied().filter(|p| p.seconds > 0.0 && p.rel_rmse > 0.0).collect();
    sorted.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
    let mut out: Vec<(f64, f64, &Point)> = Vec::new();
    for p in sorted {
        if out.last().is_none_or(|&(_, e, _)| p.rel_rmse.ln() < e) {
            out.push((p.seconds.ln(), p.rel_rmse.ln(), p));
        }
    }
    out
}

/// The envelope's log error at log time `t` (linear between its points, flat past the last).
fn at(env: &[(f64, f64, &Point)], t: f64) -> f64 {
    match env.iter().position(|&(ti, ..)| ti >= t) {
        Some(0) => env[0].1,
        Some(i) => {
            let ((t0, e0, _), (t1, e1, _)) = (env[i - 1], env[i]);
            if t1 > t0 { e0 + (e1 - e0) * (t - t0) / (t1 - t0) } else { e1 }
        }
        None => env.last().map_or(f64::NAN, |p| p.1),
    }
}

/// The best error `env` reaches within time `seconds`, as a point: the last envelope
/// point at or before it.
fn last_before<'a>(env: &[(f64, f64, &'a Point)], t: f64) -> Option<&'a Point> {
    env.iter().rev().find(|&&(ti, ..)| ti <= t).map(|&(.., p)| p)
}

/// Compare one lights curve with the sampling curve.
pub fn crossover(curve: &str, lights: &[&Point], probe: &[&Point]) -> Crossover {
    let (l, p) = (envelope(lights), envelope(probe));
    let mut out = Crossover { curve: curve.to_string(), kind: CrossoverKind::NoOverlap, ..no_crossing() };
    let (Some(l0), Some(p0), Some(l1), Some(p1)) = (l.first(), p.first(), l.last(), p.last()) else {
        return out;
    };
    // Both envelopes extend flat past their slowest point (a longer budget can always
    // spend the slowest render's result), so compare from where both start to where
    // either was last measured.
    let (start, end) = (l0.0.max(p0.0), l1.0.max(p1.0));
    let mut knots: Vec<f64> = l.iter().chain(&p).map(|k| k.0).filter(|&t| t >= start && t <= end).collect();
    knots.push(start);
    knots.sort_by(f64::total_cmp);
    knots.dedup();
    let d: Vec<f64> = knots.iter().map(|&t| at(&l, t) - at(&p, t)).collect();
    // Both envelopes are straight between knots in log-log, and so is their difference:
    // each sign change is found exactly. The first change from lights-better to
    // sampling-better is the crossover; failing that, a change the other way.
    let crossing = |i: usize| {
        let s = d[i - 1] / (d[i - 1] - d[i]);
        knots[i - 1] + s * (knots[i] - knots[i - 1])
    };
    let up = (1..knots.len()).find(|&i| d[i - 1] < 0.0 && d[i] >= 0.0);
    let down = (1..knots.len()).find(|&i| d[i - 1] >= 0.0 && d[i] < 0.0);
    let (kind, t) = match (up, down) {
        (Some(i), _) => (CrossoverKind::Crosses, Some(crossing(i))),
        (None, Some(i)) => (CrossoverKind::LightsBetterBeyond, Some(crossing(i))),
        (None, None) if d[0] < 0.0 => (CrossoverKind::LightsBetterThroughout, None),
        (None, None) => (CrossoverKind::SamplingBetterThroughout, None),
    };
    out.kind = kind;
    let (best_lights, slowest_probe) = (l.iter().map(|k| k.1).fold(f64::INFINITY, f64::min), p1);
    if best_lights < slowest_probe.1 {
        out.sampling_would_need_seconds = Some((slowest_probe.0 + 2.0 * (slowest_probe.1 - best_lights)).exp());
    }
    if let Some(t) = t {
        out.seconds = Some(t.exp());
        out.rel_rmse = Some(at(&p, t).exp());
        out.lights = last_before(&l, t).and_then(|p| p.lights_asked);
        out.spp = last_before(&p, t).and_then(|p| p.spp);
    }
    out
}

fn no_crossing() -> Crossover {
    Crossover {
        curve: String::new(),
        kind: CrossoverKind::NoOverlap,
        seconds: None,
        rel_rmse: None,
        lights: None,
        spp: None,
        sampling_would_need_seconds: None,
    }
}

/// One crossover per lights curve of `report`.
pub fn crossovers(report: &Report) -> Vec<Crossover> {
    let curves = report.curves();
    let probe: Vec<&Point> =
        curves.iter().filter(|(_, v)| v[0].estimator == EstimatorKind::Probe).flat_map(|(_, v)| v.clone()).collect();
    curves
        .iter()
        .filter(|(_, v)| v[0].estimator == EstimatorKind::Lights)
        .map(|(name, v)| crossover(name, v, &probe))
        .collect()
}

impl Crossover {
    /// One line for people.
    pub fn describe(&self) -> String {
        match self.kind {
            CrossoverKind::Crosses => format!(
                "{}: lights beat sampling up to {} per image (error {:.2}%, about {} lights against {} spp); sampling wins beyond",
                self.curve,
                super::export::seconds_label(self.seconds.unwrap_or(0.0)),
                100.0 * self.rel_rmse.unwrap_or(0.0),
                self.lights.map_or("?".into(), |n| n.to_string()),
                self.spp.map_or("<1".into(), |n| n.to_string()),
            ),
            CrossoverKind::LightsBetterThroughout => {
                format!("{}: lights beat sampling at every time measured{}", self.curve, self.extrapolation())
            }
            CrossoverKind::SamplingBetterThroughout => {
                format!("{}: sampling beats lights at every time measured", self.curve)
            }
            CrossoverKind::LightsBetterBeyond => format!(
                "{}: sampling is better only below {} per image (quicker than the quickest conversion); lights beat it beyond{}",
                self.curve,
                super::export::seconds_label(self.seconds.unwrap_or(0.0)),
                self.extrapolation()
            ),
            CrossoverKind::NoOverlap => format!("{}: nothing to compare with", self.curve),
        }
    }

    fn extrapolation(&self) -> String {
        self.sampling_would_need_seconds.map_or(String::new(), |t| {
            format!(
                " (sampling would need about {} to match the best lights, extrapolated)",
                super::export::seconds_label(t)
            )
        })
    }
}

//! How sure the ranking is: a calibrated probability that the best candidate is exactly
//! the group the instruction names, and a "no group fits" verdict when the asked-for
//! group is not in view (the scene-format's `grounding` field). The GeoEncoder's scores
//! are cosines, not probabilities: a wrong group under a typo can outscore the right
//! group of a clean request in another scene. So the probability is a logistic
//! regression (Platt scaling) on three features of one ranking: the best score, its
//! margin over the runner-up and its softmax share, fitted on held-out validation
//! scenes. "No group fits" is a second logistic model ([`AbsentModel`]) on the ranking's
//! [`Evidence`] (the scores, whether the best candidate stands at the landmark the
//! instruction names, whether its shape is the topology the instruction names), fitted
//! on validation scenes with and without their target, its threshold set for a chosen
//! share of false alarms; and, beside it, a threshold on how little any label in view is
//! the place the instruction names ([`AbsentModel::place_mismatch_above`]). Files written before it decide by a threshold on the best raw
//! score alone ([`Confidence::no_fit_below`]).
//!
//! Both are our addition to the paper's section "Hypothesis Ranking"; `groupjoin train
//! calibration` fits them and writes `calibration.json` beside the ranker's weights.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::evidence::{Evidence, LOGISTIC_FEATURES};
use crate::{RankerError, Result};

/// The calibration file's name in a ranker directory.
pub const CALIBRATION_FILE: &str = "calibration.json";

/// The fitted calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Confidence {
    /// Logistic weights on [`Confidence::features`].
    pub weights: [f64; 3],
    /// Logistic bias.
    pub bias: f64,
    /// Temperature of the softmax share (score units).
    pub temperature: f64,
    /// Below this best raw score no candidate fits the instruction.
    pub no_fit_below: f64,
    /// Whether the weights were fitted; a file on disk always was.
    #[serde(default = "fitted")]
    pub fitted: bool,
    /// The "no group fits" model on a ranking's evidence; without it (files written
    /// before it), [`Confidence::no_fit_below`] alone decides.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub absent: Option<AbsentModel>,
}

/// The probability that the asked-for group is not in view, a logistic regression on a
/// ranking's [`Evidence`], and the probability above which "no group fits" is answered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AbsentModel {
    /// Logistic weights on the first [`LOGISTIC_FEATURES`] of [`Evidence::features`].
    pub weights: Vec<f64>,
    /// Logistic bias.
    pub bias: f64,
    /// "No group fits" from this probability of absence up.
    pub threshold: f64,
    /// "No group fits" also when the instruction names a place ([`Evidence::features`]
    /// 12) that no label in view is by more than this (feature 13). `None` (files fitted
    /// before it): the probability alone decides.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub place_mismatch_above: Option<f64>,
}

impl AbsentModel {
    /// The probability that the asked-for group is not in view.
    pub fn probability(&self, evidence: &Evidence) -> f64 {
        sigmoid(self.bias + self.weights.iter().zip(evidence.features).map(|(w, x)| w * x).sum::<f64>())
    }

    /// Whether "no group fits".
    pub fn absent(&self, evidence: &Evidence) -> bool {
        self.probability(evidence) >= self.threshold || self.misplaced(evidence)
    }

    /// Whether the instruction names a place that no label in view is.
    fn misplaced(&self, evidence: &Evidence) -> bool {
        self.place_mismatch_above.is_some_and(|t| evidence.features[12] > 0.5 && evidence.features[13] > t)
    }

    /// Fits the model to `examples` (evidence, whether the asked-for group was absent)
    /// and sets each of its two thresholds so that a share `false_absent` of the present
    /// examples is called absent by it (at most twice that by either).
    pub fn fit(examples: &[(&Evidence, bool)], false_absent: f64) -> Self {
        let rows: Vec<(&[f64], bool)> = examples.iter().map(|(e, y)| (e.features.as_slice(), *y)).collect();
        let (bias, weights) = fit_logistic(&rows, LOGISTIC_FEATURES);
        let mut model = Self { weights, bias, threshold: 1.0, place_mismatch_above: None };
        let present: Vec<&Evidence> = examples.iter().filter(|(_, y)| !y).map(|(e, _)| *e).collect();
        let probabilities = present.iter().map(|e| model.probability(e)).collect();
        model.threshold = above_share(probabilities, false_absent, present.len()).unwrap_or(0.5).min(1.0);
        model.fit_place(&present, false_absent);
        model
    }

    /// Sets [`AbsentModel::place_mismatch_above`] alone so that a share `false_absent`
    /// of the `present` examples (their asked-for group in view) is called absent by it.
    pub fn fit_place(&mut self, present: &[&Evidence], false_absent: f64) {
        let named: Vec<f64> = present.iter().filter(|e| e.features[12] > 0.5).map(|e| e.features[13]).collect();
        self.place_mismatch_above = Some(above_share(named, false_absent, present.len()).unwrap_or(0.0));
    }

    fn check(&self) -> std::result::Result<(), String> {
        if self.weights.len() != LOGISTIC_FEATURES {
            return Err(format!(
                "absent.weights must have {LOGISTIC_FEATURES} weights, one per evidence feature it weighs"
            ));
        }
        if !(self.weights.iter().all(|w| w.is_finite()) && self.bias.is_finite() && self.threshold.is_finite()) {
            return Err("absent.weights, bias and threshold must be finite".into());
        }
        if self.place_mismatch_above.is_some_and(|t| !t.is_finite()) {
            return Err("absent.place_mismatch_above must be finite".into());
        }
        Ok(())
    }
}

/// The value just above the `(k+1)`-th highest of `values`, `k` being a share `share` of
/// `of` examples: at most `k` of them lie above it (`None` when there are `k` or fewer).
fn above_share(mut values: Vec<f64>, share: f64, of: usize) -> Option<f64> {
    let k = (share * of as f64).floor() as usize;
    values.sort_by(|a, b| b.total_cmp(a));
    values.get(k).map(|v| v + 1e-12)
}

fn fitted() -> bool {
    true
}

impl Default for Confidence {
    /// An uncalibrated stand-in (softmax share at temperature 0.1, never "no fit"), for a
    /// ranker directory without `calibration.json`.
    fn default() -> Self {
        Self {
            weights: [0.0; 3],
            bias: 0.0,
            temperature: 0.1,
            no_fit_below: f64::NEG_INFINITY,
            fitted: false,
            absent: None,
        }
    }
}

impl Confidence {
    /// The features of a ranking's scores: the best score, its margin over the
    /// runner-up (0 with one candidate) and its softmax share at `temperature`.
    pub fn features(&self, scores: &[f32]) -> [f64; 3] {
        let mut sorted: Vec<f64> = scores.iter().map(|&s| f64::from(s)).collect();
        sorted.sort_by(|a, b| b.total_cmp(a));
        let best = sorted.first().copied().unwrap_or(0.0);
        let margin = sorted.get(1).map_or(0.0, |s| best - s);
        let t = self.temperature.max(1e-6);
        let share = 1.0 / sorted.iter().map(|s| ((s - best) / t).exp()).sum::<f64>().max(1.0);
        [best, margin, share]
    }

    /// The calibrated probability that the best-scoring candidate is exactly right (the
    /// softmax share when not fitted).
    pub fn probability(&self, scores: &[f32]) -> f64 {
        let f = self.features(scores);
        if !self.fitted {
            return f[2];
        }
        sigmoid(self.bias + self.weights.iter().zip(f).map(|(w, x)| w * x).sum::<f64>())
    }

    /// Whether any candidate fits: the best raw score reaches [`Confidence::no_fit_below`].
    pub fn fits(&self, scores: &[f32]) -> bool {
        scores.iter().any(|&s| f64::from(s) >= self.no_fit_below)
    }

    /// Whether any candidate fits, on the ranking's evidence when there is an
    /// [`AbsentModel`], else as [`Confidence::fits`].
    pub fn fits_evidence(&self, scores: &[f32], evidence: &Evidence) -> bool {
        match &self.absent {
            Some(model) => !model.absent(evidence),
            None => self.fits(scores),
        }
    }

    /// Fits the logistic weights to `examples` (features, whether the best candidate was
    /// exactly right) by Newton's method on the log-likelihood, with a small ridge.
    pub fn fit(&mut self, examples: &[([f64; 3], bool)]) {
        let rows: Vec<(&[f64], bool)> = examples.iter().map(|(f, y)| (f.as_slice(), *y)).collect();
        let (bias, w) = fit_logistic(&rows, 3);
        self.bias = bias;
        self.weights = [w[0], w[1], w[2]];
        self.fitted = true;
    }

    /// Reads `calibration.json` from a ranker directory; the default when it is absent.
    ///
    /// # Errors
    /// [`RankerError::Calibration`] naming the file when it exists but cannot be read.
    pub fn load(dir: &Path) -> Result<Self> {
        let file = dir.join(CALIBRATION_FILE);
        if !file.exists() {
            return Ok(Self::default());
        }
        let text = std::fs::read_to_string(&file)
            .map_err(|e| RankerError::Calibration { file: file.clone(), source: Box::new(e) })?;
        let c: Self = serde_json::from_str(&text)
            .map_err(|e| RankerError::Calibration { file: file.clone(), source: Box::new(e) })?;
        if !(c.weights.iter().all(|w| w.is_finite()) && c.bias.is_finite() && c.temperature > 0.0) {
            return Err(RankerError::Calibration {
                file,
                source: "weights, bias and temperature must be finite, the temperature positive".into(),
            });
        }
        if let Some(Err(why)) = c.absent.as_ref().map(AbsentModel::check) {
            return Err(RankerError::Calibration { file, source: why.into() });
        }
        Ok(c)
    }

    /// Writes `calibration.json` into `dir`.
    ///
    /// # Errors
    /// [`RankerError::Calibration`] naming the file.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let file = dir.join(CALIBRATION_FILE);
        let text = serde_json::to_string_pretty(self).expect("plain numbers serialise");
        std::fs::write(&file, text + "\n").map_err(|e| RankerError::Calibration { file, source: Box::new(e) })
    }
}

/// A logistic regression of `outcomes` on `width` features: `(bias, weights)`, by
/// Newton's method on the log-likelihood with a small ridge (1e-3 on every coefficient).
pub fn fit_logistic(examples: &[(&[f64], bool)], width: usize) -> (f64, Vec<f64>) {
    let k = width + 1;
    let mut w = nalgebra::DVector::<f64>::zeros(k); // bias, weights
    for _ in 0..50 {
        let mut grad = nalgebra::DVector::<f64>::zeros(k);
        let mut hess = nalgebra::DMatrix::<f64>::identity(k, k) * 1e-3;
        for (f, y) in examples {
            let x = nalgebra::DVector::from_iterator(k, std::iter::once(1.0).chain(f.iter().copied().take(width)));
            let p = sigmoid(x.dot(&w));
            grad += &x * (f64::from(u8::from(*y)) - p);
            hess += (&x * x.transpose()) * (p * (1.0 - p));
        }
        let Some(step) = hess.lu().solve(&grad) else { break };
        w += &step;
        if step.norm() < 1e-9 {
            break;
        }
    }
    (w[0], w.iter().skip(1).copied().collect())
}

/// The logistic function.
pub fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

/// The expected calibration error of `probabilities` against `outcomes` over `bins`
/// equal-width bins: the mean |accuracy - confidence|, weighted by the bins' shares.
pub fn expected_calibration_error(probabilities: &[f64], outcomes: &[bool], bins: usize) -> f64 {
    let bins = bins.max(1);
    let mut sum = vec![(0.0, 0.0); bins];
    for (&p, &y) in probabilities.iter().zip(outcomes) {
        let b = ((p * bins as f64) as usize).min(bins - 1);
        sum[b].0 += p;
        sum[b].1 += f64::from(u8::from(y));
    }
    let n = probabilities.len().max(1) as f64;
    sum.iter().map(|(p, y)| (p - y).abs() / n).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fit_recovers_a_monotone_calibration() {
        // Outcomes right exactly when the best score exceeds 0.3.
        let examples: Vec<([f64; 3], bool)> = (0..200)
            .map(|i| {
                let s = f64::from(i) / 200.0;
                ([s, 0.1, 0.5], (i * 7919) % 200 < (s * 200.0) as i32)
            })
            .collect();
        let mut c = Confidence::default();
        c.fit(&examples);
        assert!(c.weights[0] > 1.0, "{c:?}");
        let lo = c.probability(&[0.05, 0.0]);
        let hi = c.probability(&[0.95, 0.9]);
        assert!(lo < 0.3 && hi > 0.7, "{lo} {hi}");
        let probs: Vec<f64> = examples
            .iter()
            .map(|(f, _)| sigmoid(c.bias + c.weights.iter().zip(f).map(|(w, x)| w * x).sum::<f64>()))
            .collect();
        let outcomes: Vec<bool> = examples.iter().map(|e| e.1).collect();
        assert!(expected_calibration_error(&probs, &outcomes, 10) < 0.1);
    }

    #[test]
    fn the_place_threshold_calls_its_share_of_present_scenes_absent() {
        let named = |mismatch: f64| {
            let mut features = [0.0; crate::evidence::EVIDENCE_FEATURES];
            features[12] = 1.0;
            features[13] = mismatch;
            Evidence { features }
        };
        // 200 present scenes, half naming a place, one of those badly spelt.
        let mut present: Vec<Evidence> = (0..100).map(|i| named(f64::from(i) * 0.001)).collect();
        present.push(named(0.6));
        present.extend((0..99).map(|_| Evidence { features: [0.0; crate::evidence::EVIDENCE_FEATURES] }));
        let mut model = AbsentModel {
            weights: vec![0.0; LOGISTIC_FEATURES],
            bias: -30.0,
            threshold: 0.5,
            place_mismatch_above: None,
        };
        model.fit_place(&present.iter().collect::<Vec<_>>(), 0.005);
        let called = present.iter().filter(|e| model.absent(e)).count();
        assert_eq!(called, 1, "0.5 % of 200: {model:?}");
        assert!(model.absent(&named(0.9)) && !model.absent(&named(0.05)));
        // A file fitted before the place reads as the probability alone.
        let old: AbsentModel =
            serde_json::from_str(r#"{"weights": [0,0,0,0,0,0,0,0,0,0,0,0], "bias": -30, "threshold": 0.5}"#).unwrap();
        assert!(old.check().is_ok() && old.place_mismatch_above.is_none() && !old.absent(&named(1.0)));
    }

    #[test]
    fn the_default_is_the_softmax_share_and_always_fits() {
        let c = Confidence::default();
        let p = c.probability(&[0.5, 0.4, -0.2]);
        assert!(p > 0.5 && p < 1.0);
        assert!(c.fits(&[-0.9]));
    }
}

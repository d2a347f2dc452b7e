//! Nondimensional time and length (thesis (4.4)-(4.11)).
//!
//! Solvers work on positions `(p − origin) / L` and times `t / T₀`, with `L` the
//! largest waypoint offset and `T₀` the mean segment duration, so the numbers they
//! see are of order one whether segments last 10 ms or 100 s. A derivative of
//! order `r` scales by `T₀ʳ / L`; a cost of order `k` by `L² / T₀^(2k−1)`.

use nalgebra::Vector3;

/// The scales of one problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    /// Position subtracted before scaling (the first waypoint), m.
    pub origin: Vector3<f64>,
    /// Length scale `L`, m.
    pub length: f64,
    /// Time scale `T₀`, s.
    pub time: f64,
}

impl Scaling {
    /// Scales for `waypoints` and `durations` (both non-empty, validated).
    #[must_use]
    pub fn new(waypoints: &[Vector3<f64>], durations: &[f64]) -> Self {
        let origin = waypoints.first().copied().unwrap_or_else(Vector3::zeros);
        let length = waypoints
            .iter()
            .map(|w| (w - origin).amax())
            .fold(0.0, f64::max);
        let time = durations.iter().sum::<f64>() / durations.len().max(1) as f64;
        Self {
            origin,
            length: if length > 0.0 { length } else { 1.0 },
            time: if time > 0.0 { time } else { 1.0 },
        }
    }

    /// A waypoint in scaled units.
    #[must_use]
    pub fn position(&self, p: &Vector3<f64>) -> Vector3<f64> {
        (p - self.origin) / self.length
    }

    /// A derivative of order `order` ≥ 1 in scaled units.
    #[must_use]
    pub fn derivative(&self, value: f64, order: usize) -> f64 {
        value * self.time.powi(order as i32) / self.length
    }

    /// A duration in scaled units.
    #[must_use]
    pub fn duration(&self, t: f64) -> f64 {
        t / self.time
    }

    /// A cost of derivative order `k` back in SI units.
    #[must_use]
    pub fn cost(&self, scaled: f64, k: usize) -> f64 {
        scaled * self.length * self.length / self.time.powi(2 * k as i32 - 1)
    }

    /// Converts one axis of one segment from scaled coefficients in local
    /// nondimensional time `τ = s / Tᵢ ∈ [0, 1]` to SI coefficients in local seconds
    /// `s`: `c_j = L c̃_j / Tᵢʲ`, plus the origin on `c_0`.
    #[must_use]
    pub fn to_seconds(&self, tau_coefficients: &[f64], duration: f64, axis: usize) -> Vec<f64> {
        let mut power = 1.0;
        tau_coefficients
            .iter()
            .enumerate()
            .map(|(j, c)| {
                let value = self.length * c / power + if j == 0 { self.origin[axis] } else { 0.0 };
                power *= duration;
                value
            })
            .collect()
    }
}

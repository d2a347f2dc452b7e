//! The warm start: an equation-error least-squares fit over the first seconds
//! of a flight that gives the filter a starting point near the truth.
//!
//! The filter itself is a *direct* (output-error) method: with almost no
//! process noise on the body rates it predicts them through the model, which
//! is what makes it consistent in closed loop (see `docs/estimator.md`). Such
//! a filter is only reliable from a start in the linear regime: from guesses
//! a factor of two off, with the motor states unknown, its first updates can
//! drive `τ` or a `β` to zero. The equation error, in contrast, is linear in
//! the parameters for a fixed `τ` and needs no state: with the measured rates
//! `g` and the motor integrals `J(τ)` of the commands,
//!
//! ```text
//! C⁻¹ (g_k − g_{k−1}) = B T(J, c) + G R(J) + Δt (gyroscopic + cart terms)
//! roll:   β_x [T₀ₓ + Δt vₓ/(β̂_m M)] − (β_x Δl_y) N_z + G_x R_x + k_x ω_y ω_z Δt
//! pitch:  β_y [T₀ᵧ + Δt v_y/(β̂_m M)] + (β_y Δl_x) N_z + G_y R_y + k_y ω_x ω_z Δt
//! yaw:    β_ψ R_z + β_z [T₀_z + Δt v_z/(β̂_m M)] + k_z ω_x ω_y Δt
//! accel:  f_z − (lever-arm and cart terms at the guesses) = β_m Σ n_{z,i} f_i
//! ```
//!
//! (`T₀`, `N`, `R` the rotor sums about the description's centre of mass
//! `c₀(γ)`, `v = K ω + k₀` the cart's momentum torque, `k_a` free
//! coefficients of the gyroscopic products with `ω` the mean of the two gyro
//! samples). Each row is linear in its coefficients: ridge regression towards
//! the guesses with the filter's initial standard deviations as the prior.
//! `τ` enters through the motor integrals, so the fit runs for
//! [`CANDIDATES`] values of `τ` at once, log-spaced over
//! `[τ₀/span, τ₀·span]` around the guess, each with its own motor states
//! driven by the commands. The profile likelihood `Σ_channels N ln(RSS/N)`
//! picks `τ` (refined by a parabola in `ln τ`); a linear regression has one
//! optimum, so there is no local optimum to fall into.
//!
//! The motor states are unknown at the start: every candidate starts them at
//! the settled command and the data only count after
//! [`WarmStart::settle`] time constants of the slowest candidate, when the
//! initial error has decayed by `e^{−settle}`.
//!
//! Frozen parameters ([`crate::EkfConfig::frozen`]) are held at their
//! guesses in the fit: their coefficients are constrained (a frozen `β` is
//! fixed, a frozen offset ties `β Δl` to `β`, the gyroscopic and `G`
//! coefficients are fixed once every parameter they are made of is frozen),
//! a frozen `τ` collapses the candidates to the guess, and the solution
//! leaves them at their guesses and prior variances.
//!
//! The equation error is biased in closed loop (the commands react to the
//! gyro noise) and the gyroscopic and cart terms are approximate here, so the
//! result is only a start: the filter takes it with its standard deviations
//! inflated ([`WarmStart::inflation`], with floors) and refines it.
//!
//! Fixed-size, allocation-free, `no_std` and in the filter's scalar `S` like
//! the filter.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector4};
use quadcart_core::Real;

use crate::config::WarmStart;
use crate::model::{CartCorrection, Decoded, Model};
use crate::parameters::{PARAMETER_COUNT, index};

/// Number of `τ` candidates.
pub const CANDIDATES: usize = 9;

/// Positions in the parameter block ([`crate::PARAMETER_NAMES`] order).
const MASS: usize = index::LN_THRUST_OVER_MASS - index::PARAMETERS;
const IXX: usize = index::LN_THRUST_OVER_IXX - index::PARAMETERS;
const IYY: usize = index::LN_THRUST_OVER_IYY - index::PARAMETERS;
const PSI: usize = index::LN_TORQUE_OVER_IZZ - index::PARAMETERS;
const OFFSET_X: usize = index::OFFSET_X - index::PARAMETERS;
const OFFSET_Y: usize = index::OFFSET_Y - index::PARAMETERS;
const TAU: usize = index::LN_TIME_CONSTANT - index::PARAMETERS;
const IZZ: usize = index::LN_THRUST_OVER_IZZ - index::PARAMETERS;

/// One prediction step: the commands held, its length and the cart
/// correction at its middle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Step<S> {
    /// Motor commands held over the step.
    pub u_in: Vector4<S>,
    /// s.
    pub dt: S,
    /// The cart correction at the middle of the step.
    pub mid: CartCorrection<S>,
}

/// Normal equations `ΦᵀΦ θ = Φᵀy` of one channel with `N` coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Normal<S, const N: usize> {
    gram: SMatrix<S, N, N>,
    rhs: SVector<S, N>,
    yy: S,
}

impl<S: Real, const N: usize> Normal<S, N> {
    fn new() -> Self {
        Self {
            gram: SMatrix::zeros(),
            rhs: SVector::zeros(),
            yy: S::zero(),
        }
    }

    fn add(&mut self, phi: &SVector<S, N>, y: S) {
        self.gram += phi * phi.transpose();
        self.rhs += phi * y;
        self.yy += y * y;
    }

    /// The residual sum of squares at `theta`.
    fn rss(&self, theta: &SVector<S, N>) -> S {
        (self.yy - S::lit(2.0) * theta.dot(&self.rhs) + theta.dot(&(self.gram * theta)))
            .max(S::zero())
    }

    /// The ridge (Bayesian) solution with prior `mean` and prior standard
    /// deviations `std` under `constraint`, the noise variance estimated
    /// from the residuals: `(coefficients, their covariance, RSS)`.
    ///
    /// With `θ = b + M φ` the posterior's minimum over `φ` solves
    /// `(Mᵀ A M) φ = Mᵀ (r − A b)`, `A = ΦᵀΦ/σ² + P⁻¹`, `r = Φᵀy/σ² + P⁻¹ μ`;
    /// a zero column of `M` gets a unit pivot (its `φ` is zero), and the
    /// covariance is `M (Mᵀ A M)⁻¹ Mᵀ`. Unconstrained (`M = I`, `b = 0`) this is
    /// the plain ridge solution, bit for bit.
    fn solve(
        &self,
        count: S,
        mean: &SVector<S, N>,
        std: &SVector<S, N>,
        noise_floor: S,
        constraint: &Constraint<S, N>,
    ) -> Option<(SVector<S, N>, SMatrix<S, N, N>, S)> {
        let prior = SMatrix::<S, N, N>::from_diagonal(&std.map(|s| S::one() / (s * s)));
        let prior_mean = prior * mean;
        let (b, m) = (&constraint.base, &constraint.map);
        let pivot = SMatrix::<S, N, N>::from_diagonal(&SVector::from_fn(|j, _| {
            if m.column(j).iter().all(|v| *v == S::zero()) {
                S::one()
            } else {
                S::zero()
            }
        }));
        let mut variance = noise_floor;
        let mut out = None;
        // Two passes: the noise variance from the residuals of the first.
        for _ in 0..2 {
            let a = self.gram / variance + prior;
            let chol = (m.transpose() * a * m + pivot).cholesky()?;
            let phi = chol.solve(&(m.transpose() * (self.rhs / variance + prior_mean - a * b)));
            let theta = b + m * phi;
            let rss = self.rss(&theta);
            out = Some((theta, m * chol.inverse() * m.transpose(), rss));
            variance = (rss / count.max(S::one())).max(noise_floor);
        }
        out
    }
}

/// Linear equality constraints on the coefficients of one channel,
/// `θ = base + map φ` with `φ` free: how frozen parameters enter the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Constraint<S, const N: usize> {
    base: SVector<S, N>,
    map: SMatrix<S, N, N>,
}

impl<S: Real, const N: usize> Constraint<S, N> {
    /// Every coefficient free.
    fn free() -> Self {
        Self {
            base: SVector::zeros(),
            map: SMatrix::identity(),
        }
    }

    /// Coefficient `i` fixed at `value` when `fixed`.
    fn fix(mut self, fixed: bool, i: usize, value: S) -> Self {
        if fixed {
            self.map.column_mut(i).fill(S::zero());
            self.base[i] = value;
        }
        self
    }

    /// Coefficient `i` tied to `factor` times coefficient `j` (itself free)
    /// when `tied`.
    fn tie(mut self, tied: bool, i: usize, j: usize, factor: S) -> Self {
        if tied {
            self.map.column_mut(i).fill(S::zero());
            self.map[(i, j)] = factor;
        }
        self
    }
}

/// One `τ` candidate: its motor states and the normal equations of its fit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate<S> {
    tau: S,
    motor: Vector4<S>,
    roll: Normal<S, 4>,
    pitch: Normal<S, 4>,
    yaw: Normal<S, 3>,
    accel: Normal<S, 1>,
}

/// The result of a warm start, in the filter's coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Solution<S> {
    /// The parameter coordinates (the filter state's parameter block).
    pub theta: [S; PARAMETER_COUNT],
    /// Their variances, inflated and floored.
    pub variance: [S; PARAMETER_COUNT],
    /// The motor states of the chosen `τ`.
    pub motor: Vector4<S>,
}

/// What the fit takes from [`WarmStart`], in the filter's scalar.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Settings<S> {
    /// [`WarmStart::duration`], s.
    duration: S,
    /// The spacing of the candidates in `ln τ`, `2 ln(span) / (CANDIDATES − 1)`.
    grid: S,
    /// [`WarmStart::inflation`].
    inflation: S,
    /// [`WarmStart::relative_floor`].
    relative_floor: S,
    /// [`WarmStart::offset_floor`], m.
    offset_floor: S,
}

/// The warm start in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fit<S: Real> {
    settings: Settings<S>,
    candidates: [Candidate<S>; CANDIDATES],
    /// Time since the start, s.
    elapsed: S,
    /// Time the data start to count, s.
    settled_at: S,
    /// Samples that counted.
    count: S,
    previous_gyro: Option<Vector3<S>>,
    /// The guesses (prior means), decoded, and their coordinates.
    guess: Decoded<S>,
    guess_theta: [S; PARAMETER_COUNT],
    /// Prior standard deviations in the filter's coordinates.
    prior_std: [S; PARAMETER_COUNT],
    /// The parameters held at their guesses.
    frozen: [bool; PARAMETER_COUNT],
    /// The candidates in use: all, or only the guess when `τ` is frozen.
    active: usize,
    /// Variance floor of a gyro difference, (rad/s)².
    gyro_floor: S,
    accel_floor: S,
}

impl<S: Real> Fit<S> {
    /// A warm start around the guesses `theta` (filter coordinates) with
    /// prior standard deviations `prior_std`, the parameters `frozen` held
    /// at their guesses, motors starting at `motor`.
    pub(crate) fn new(
        model: &Model<S>,
        settings: WarmStart,
        theta: [S; PARAMETER_COUNT],
        prior_std: [S; PARAMETER_COUNT],
        frozen: [bool; PARAMETER_COUNT],
        motor: Vector4<S>,
        noise: (S, S),
    ) -> Self {
        let mut x = crate::parameters::StateVector::<S>::zeros();
        for (k, t) in theta.iter().enumerate() {
            x[index::PARAMETERS + k] = *t;
        }
        let guess = model.decode(&x);
        // A frozen τ: every candidate is the guess, and only the first runs.
        let tau_frozen = frozen[TAU];
        let span = S::lit(settings.span);
        let grid = span.ln() * S::lit(2.0) / S::lit((CANDIDATES - 1) as f64);
        let step = if tau_frozen { S::zero() } else { grid };
        let centre = S::lit((CANDIDATES / 2) as f64);
        let candidates = core::array::from_fn(|i| Candidate {
            tau: guess.tau * ((S::lit(i as f64) - centre) * step).exp(),
            motor,
            roll: Normal::new(),
            pitch: Normal::new(),
            yaw: Normal::new(),
            accel: Normal::new(),
        });
        let slowest = if tau_frozen {
            guess.tau
        } else {
            guess.tau * span
        };
        Self {
            settings: Settings {
                duration: S::lit(settings.duration),
                grid,
                inflation: S::lit(settings.inflation),
                relative_floor: S::lit(settings.relative_floor),
                offset_floor: S::lit(settings.offset_floor),
            },
            candidates,
            elapsed: S::zero(),
            settled_at: S::lit(settings.settle) * slowest,
            count: S::zero(),
            previous_gyro: None,
            guess,
            guess_theta: theta,
            prior_std,
            frozen,
            active: if tau_frozen { 1 } else { CANDIDATES },
            gyro_floor: S::lit(2.0) * noise.0 * noise.0,
            accel_floor: noise.1 * noise.1,
        }
    }

    /// Restarts every candidate's motors at `motor` (the filter's first sample).
    pub(crate) fn set_motors(&mut self, motor: &Vector4<S>) {
        for c in &mut self.candidates {
            c.motor = *motor;
        }
    }

    /// Whether enough data have been seen.
    pub(crate) fn done(&self) -> bool {
        self.elapsed >= self.settled_at + self.settings.duration
    }

    /// The first sample: the gyro the next difference starts from.
    pub(crate) fn start(&mut self, gyro: &Vector3<S>) {
        self.previous_gyro = Some(*gyro);
    }

    /// One step `step`, then the samples `gyro` and `accel_extra`-corrected
    /// `accel_z` at its end (`accel_extra` is what the model adds to
    /// `β_m Σ n_z f` at the guesses: lever arm and cart).
    pub(crate) fn push(
        &mut self,
        model: &Model<S>,
        step: &Step<S>,
        gyro: &Vector3<S>,
        accel_z: S,
        accel_extra: S,
    ) {
        let (u_in, dt, mid) = (&step.u_in, step.dt, &step.mid);
        let previous = self.previous_gyro.replace(*gyro);
        self.elapsed += dt;
        let counts = self.elapsed > self.settled_at;
        let Some(previous) = previous else {
            return;
        };
        let w = (previous + gyro) * S::lit(0.5);
        let y = mid.inertia_inverse * (gyro - previous);
        let v = mid.torque_rate * w + mid.torque;
        let cart = v * (dt / (self.guess.beta_m * model.mass()));
        let centre = mid.centre;
        for c in &mut self.candidates[..self.active] {
            let m = model.motors(&c.motor, u_in, dt, c.tau);
            c.motor = m.next;
            if !counts {
                continue;
            }
            let s = model.sums(&centre, &m.integral);
            c.roll.add(
                &Vector4::new(s.t.x + cart.x, -s.n.z, s.r.x, w.y * w.z * dt),
                y.x,
            );
            c.pitch.add(
                &Vector4::new(s.t.y + cart.y, s.n.z, s.r.y, w.x * w.z * dt),
                y.y,
            );
            c.yaw
                .add(&Vector3::new(s.r.z, s.t.z + cart.z, w.x * w.y * dt), y.z);
            let f = model.thrust_z(&c.motor);
            c.accel.add(&SVector::<S, 1>::new(f), accel_z - accel_extra);
        }
        if counts {
            self.count += S::one();
        }
    }

    /// Solves every candidate, picks `τ` and maps the result to the filter's
    /// coordinates. `None` if no data counted or no fit succeeded.
    pub(crate) fn solve(&self, model: &Model<S>) -> Option<Solution<S>> {
        if self.count < S::one() {
            return None;
        }
        let fits: [Option<CandidateFit<S>>; CANDIDATES] = core::array::from_fn(|i| {
            (i < self.active)
                .then(|| self.fit(&self.candidates[i]))
                .flatten()
        });
        let mut best = None;
        for (i, f) in fits.iter().enumerate() {
            if let Some(f) = f
                && best.is_none_or(|(_, b): (usize, S)| f.cost < b)
            {
                best = Some((i, f.cost));
            }
        }
        let (i, _) = best?;
        let fit = fits[i]?;
        // Parabola through the neighbours in ln τ (grid step h): the minimum at
        // δ h, δ ∈ [−1/2, 1/2], and the curvature for σ(ln τ).
        let h = self.settings.grid;
        let (mut delta, mut ln_tau_var) = (S::zero(), h * h);
        let mut chosen = fit;
        if i > 0
            && i + 1 < CANDIDATES
            && let (Some(lo), Some(hi)) = (fits[i - 1], fits[i + 1])
        {
            let (half, two) = (S::lit(0.5), S::lit(2.0));
            let curvature = lo.cost - two * fit.cost + hi.cost;
            if curvature > S::zero() {
                delta = (half * (lo.cost - hi.cost) / curvature).clamp(-half, half);
                // cost ≈ −2 ln L: σ² = 2 / (d²cost/d(ln τ)²).
                ln_tau_var = (two * h * h / curvature).min(h * h);
                let other = if delta < S::zero() { lo } else { hi };
                chosen = fit.lerp(&other, delta.abs());
            }
        }
        let ln_tau = self.candidates[i].tau.ln() + delta * h;
        let motor = if delta == S::zero() {
            self.candidates[i].motor
        } else {
            let j = if delta < S::zero() { i - 1 } else { i + 1 };
            mix(
                self.candidates[i].motor,
                self.candidates[j].motor,
                delta.abs(),
            )
        };
        Some(self.map(model, &chosen, ln_tau, ln_tau_var, motor))
    }

    fn fit(&self, c: &Candidate<S>) -> Option<CandidateFit<S>> {
        let g = &self.guess;
        let p = &self.prior_std;
        let kx = g.beta.x / g.beta.y - g.beta.x / g.beta.z;
        let ky = g.beta.y / g.beta.z - g.beta.y / g.beta.x;
        let kz = g.beta.z / g.beta.x - g.beta.z / g.beta.y;
        let offset_std = |k: usize| p[k] * g.slope[k - 4];
        let n = self.count;
        let frozen = &self.frozen;
        // The gyroscopic coefficients are fixed once the three inertias are.
        let inertias = frozen[IXX] && frozen[IYY] && frozen[IZZ];
        // Roll and pitch have the same shape: (β, β Δl, G, k) of one axis,
        // `axis` the β of that axis and `offset` its Δl.
        let tilt = |normal: &Normal<S, 4>,
                    [axis, offset]: [usize; 2],
                    [beta, dl, g_axis, k]: [S; 4],
                    stds: [S; 2]| {
            let constraint = Constraint::free()
                .tie(frozen[offset], 1, 0, dl)
                .fix(frozen[axis], 0, beta)
                .fix(frozen[axis] && frozen[offset], 1, beta * dl)
                .fix(frozen[PSI] && frozen[axis] && frozen[IZZ], 2, g_axis)
                .fix(inertias, 3, k);
            normal.solve(
                n,
                &Vector4::new(beta, beta * dl, g_axis, k),
                &Vector4::new(
                    beta * stds[0],
                    beta * stds[1],
                    g_axis * p[3] + S::lit(1e-9),
                    S::one(),
                ),
                self.gyro_floor,
                &constraint,
            )
        };
        let roll = tilt(
            &c.roll,
            [IXX, OFFSET_Y],
            [g.beta.x, g.offset.y, g.g.x, kx],
            [p[1], offset_std(5)],
        )?;
        let pitch = tilt(
            &c.pitch,
            [IYY, OFFSET_X],
            [g.beta.y, g.offset.x, g.g.y, ky],
            [p[2], offset_std(4)],
        )?;
        let yaw = c.yaw.solve(
            n,
            &Vector3::new(g.g.z, g.beta.z, kz),
            &Vector3::new(g.g.z * p[3], g.beta.z * p[7], S::one()),
            self.gyro_floor,
            &Constraint::free()
                .fix(frozen[PSI], 0, g.g.z)
                .fix(frozen[IZZ], 1, g.beta.z)
                .fix(inertias, 2, kz),
        )?;
        let accel = c.accel.solve(
            n,
            &SVector::<S, 1>::new(g.beta_m),
            &SVector::<S, 1>::new(g.beta_m * p[0]),
            self.accel_floor,
            &Constraint::free().fix(frozen[MASS], 0, g.beta_m),
        )?;
        // The smallest RSS per sample taken: 1e-300, or the smallest normal
        // number of `S` where that is larger.
        let tiny = S::lit(1e-300).max(S::MIN_POSITIVE);
        let cost = [roll.2, pitch.2, yaw.2, accel.2]
            .iter()
            .map(|rss| n * (*rss / n).max(tiny).ln())
            .fold(-S::zero(), |a, b| a + b);
        Some(CandidateFit {
            roll: (roll.0, roll.1),
            pitch: (pitch.0, pitch.1),
            yaw: (yaw.0, Matrix3::from(yaw.1)),
            accel: (accel.0[0], accel.1[(0, 0)]),
            cost,
        })
    }

    /// The fit in the filter's coordinates, inflated and floored; any
    /// coefficient that came out non-positive or non-finite keeps the guess,
    /// and so does every frozen parameter (with its prior variance).
    fn map(
        &self,
        model: &Model<S>,
        f: &CandidateFit<S>,
        ln_tau: S,
        ln_tau_var: S,
        motor: Vector4<S>,
    ) -> Solution<S> {
        let s = &self.settings;
        let mut theta = self.guess_theta;
        let prior = self.prior_std.map(|v| v * v);
        let mut variance = prior;
        let relative_floor = s.relative_floor * s.relative_floor;
        // Inflated, but never beyond the prior (data that did not inform a
        // parameter leave its prior as it was), and floored.
        let frozen = &self.frozen;
        let mut positive = |k: usize, value: S, var: S| {
            if !frozen[k] && value > S::zero() && value.is_finite() && var.is_finite() {
                theta[k] = value.ln();
                variance[k] = (s.inflation * var / (value * value))
                    .min(prior[k])
                    .max(relative_floor);
            }
        };
        positive(MASS, f.accel.0, f.accel.1);
        positive(IXX, f.roll.0[0], f.roll.1[(0, 0)]);
        positive(IYY, f.pitch.0[0], f.pitch.1[(0, 0)]);
        positive(PSI, f.yaw.0[0], f.yaw.1[(0, 0)]);
        positive(IZZ, f.yaw.0[1], f.yaw.1[(1, 1)]);
        let tau = ln_tau.exp();
        if !frozen[TAU] && tau.is_finite() {
            theta[TAU] = ln_tau;
            variance[TAU] = (s.inflation * ln_tau_var)
                .min(prior[TAU])
                .max(relative_floor);
        }
        // Offsets: Δl = b / a from (a, b) = (β, β Δl), by the delta method.
        let l = model.arm_length();
        let offset_floor = s.offset_floor * s.offset_floor;
        let mut offset = |k: usize, coef: &Vector4<S>, cov: &nalgebra::Matrix4<S>| {
            let (a, b) = (coef[0], coef[1]);
            let dl = b / a;
            let (zero, one) = (S::zero(), S::one());
            let bound = S::lit(0.9) * l;
            if !frozen[k] && a > zero && dl.is_finite() && dl.abs() < bound {
                let j = Vector3::new(-b / (a * a), one / a, zero);
                let sub = Matrix3::new(
                    cov[(0, 0)],
                    cov[(0, 1)],
                    zero,
                    cov[(1, 0)],
                    cov[(1, 1)],
                    zero,
                    zero,
                    zero,
                    zero,
                );
                let var = (s.inflation * j.dot(&(sub * j))).max(offset_floor);
                let r = dl / l;
                let xi = ((one + r) / (one - r)).ln();
                let slope = S::lit(0.5) * l * (one - r * r);
                theta[k] = xi;
                variance[k] = (var / (slope * slope)).min(prior[k]);
            }
        };
        // Roll carries Δl_y, pitch Δl_x.
        offset(OFFSET_Y, &f.roll.0, &f.roll.1);
        offset(OFFSET_X, &f.pitch.0, &f.pitch.1);
        Solution {
            theta,
            variance,
            motor,
        }
    }
}

/// The solved fit of one candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CandidateFit<S> {
    roll: (Vector4<S>, nalgebra::Matrix4<S>),
    pitch: (Vector4<S>, nalgebra::Matrix4<S>),
    yaw: (Vector3<S>, Matrix3<S>),
    accel: (S, S),
    cost: S,
}

impl<S: Real> CandidateFit<S> {
    /// The linear interpolation `(1 − a) self + a other` of every coefficient.
    fn lerp(&self, other: &Self, a: S) -> Self {
        Self {
            roll: mix_pair(self.roll, other.roll, a),
            pitch: mix_pair(self.pitch, other.pitch, a),
            yaw: mix_pair(self.yaw, other.yaw, a),
            accel: mix_pair(self.accel, other.accel, a),
            cost: mix(self.cost, other.cost, a),
        }
    }
}

/// `(1 − w) a + w b`.
fn mix<S: Real, T>(a: T, b: T, w: S) -> T
where
    T: core::ops::Mul<S, Output = T> + core::ops::Add<Output = T>,
{
    a * (S::one() - w) + b * w
}

/// [`mix`] of both members of a pair.
fn mix_pair<S: Real, T, U>(a: (T, U), b: (T, U), w: S) -> (T, U)
where
    T: core::ops::Mul<S, Output = T> + core::ops::Add<Output = T>,
    U: core::ops::Mul<S, Output = U> + core::ops::Add<Output = U>,
{
    (mix(a.0, b.0, w), mix(a.1, b.1, w))
}

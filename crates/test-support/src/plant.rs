//! The plant every closed-loop test flies: `quadcart_core`'s RK4
//! ([`integrate::step`]) with the full cart coupling, the command of each
//! controller period [`DT`] held over [`SUBSTEPS`] equal steps (zero-order
//! hold, 0.9 ms each), the cart following its profile.

use nalgebra::Vector4;
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{Dynamics, Input, State};
use quadcart_core::{Vehicle, integrate};

/// Controller (and IMU) rate, Hz: the Prometheus' flight controller.
pub const RATE: f64 = 222.0;
/// Controller period, s.
pub const DT: f64 = 1.0 / RATE;
/// RK4 steps per controller period.
pub const SUBSTEPS: usize = 5;

/// Controller periods in `duration` seconds, rounded to the nearest.
#[must_use]
pub fn ticks(duration: f64) -> usize {
    (duration * RATE).round() as usize
}

/// The true vehicle, its state and how its cart moves.
#[derive(Debug, Clone, Copy)]
pub struct Plant {
    dynamics: Dynamics,
    cart: CartProfile,
    substeps: usize,
    /// The true state (its `time` runs on with every step).
    pub state: State,
}

impl Plant {
    /// `vehicle` (full cart coupling) from `initial`, the cart on `cart`,
    /// [`SUBSTEPS`] steps per period.
    #[must_use]
    pub fn new(vehicle: &Vehicle, initial: State, cart: CartProfile) -> Self {
        Self {
            dynamics: Dynamics::new(*vehicle),
            cart,
            substeps: SUBSTEPS,
            state: initial,
        }
    }

    /// `vehicle` at rest at the origin with its motors at the hover command
    /// for the cart's angle at time 0 ([`State::hover`]).
    ///
    /// # Panics
    /// If `vehicle` cannot hover level there.
    #[must_use]
    #[allow(
        clippy::expect_used,
        reason = "a test's vehicle that cannot hover is a bad test"
    )]
    pub fn hover(vehicle: &Vehicle, cart: CartProfile) -> Self {
        let dynamics = Dynamics::new(*vehicle);
        let initial = State::hover(&dynamics, cart.angle(0.0)).expect("a hovering vehicle");
        Self::new(vehicle, initial, cart)
    }

    /// The same plant with `substeps` steps per period.
    #[must_use]
    pub fn with_substeps(mut self, substeps: usize) -> Self {
        self.substeps = substeps;
        self
    }

    /// The model of the true vehicle.
    #[must_use]
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// How the cart moves.
    #[must_use]
    pub fn cart(&self) -> &CartProfile {
        &self.cart
    }

    /// Flies one controller period [`DT`] with `u_in` held: the plant's
    /// substeps of `DT / substeps` each.
    ///
    /// # Panics
    /// If a step fails (a non-finite state): the test has failed.
    #[allow(clippy::expect_used, reason = "a failed step is a failed test")]
    pub fn hold(&mut self, u_in: &Vector4<f64>) {
        let input = Input::new(*u_in, self.cart);
        let h = DT / self.substeps as f64;
        for _ in 0..self.substeps {
            integrate::step(&self.dynamics, &mut self.state, &input, h).expect("an RK4 step");
        }
    }
}

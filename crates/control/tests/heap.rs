//! No controller step allocates: a counting global allocator (this test
//! binary's own) sees no allocation during thousands of steps in every mode,
//! with adaptation, saturation and the error paths.

// A global allocator is an `unsafe impl` by definition; this one only
// forwards to the system allocator and counts.
#![allow(unsafe_code, clippy::unwrap_used, missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::{Vector3, Vector4};
use quadcart_control::{
    AttitudeSetpoint, Controller, ControllerConfig, Observation, RateSetpoint, allocate,
};
use quadcart_core::cart::CartKinematics;
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::flatness::FlatOutput;
use quadcart_core::{Parameters, Quaternion, Vehicle};

struct Counting;

thread_local! {
    /// Allocations counted on this thread (tests run on several threads, and
    /// the harness allocates on its own).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the thread-local may already be gone while a thread exits.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: forwards every call unchanged to `System`, which upholds the
// `GlobalAlloc` contract; counting touches only a const thread-local `Cell`,
// which does not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs `f` and returns its result with the number of allocations it made on
/// this thread.
fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = ALLOCATIONS.with(Cell::get);
    let r = f();
    (r, ALLOCATIONS.with(Cell::get) - before)
}

#[test]
fn the_counter_sees_allocations() {
    let (v, n) = counted(|| vec![1.0_f64; 100]);
    assert_eq!(v.len(), 100);
    assert!(n >= 1);
}

#[test]
fn controller_steps_do_not_allocate() {
    let vehicle = Vehicle::prometheus();
    let dynamics = Dynamics::new(vehicle);
    let dt = 1.0 / 222.0;
    let estimate = Parameters::from_vehicle(&vehicle, 0.0);
    for cart_aware in [true, false] {
        let config = ControllerConfig {
            cart_aware,
            ..ControllerConfig::default()
        };
        let mut c = Controller::new(&vehicle, config).unwrap();
        let state = State::hover(&dynamics, 0.2).unwrap();
        let (ok, n) = counted(|| {
            let mut ok = true;
            for k in 0..5000_u32 {
                let s = (f64::from(k) * 0.01).sin();
                let obs = Observation {
                    position: state.position + Vector3::new(s, -s, 0.5 * s),
                    velocity: Vector3::new(0.3 * s, 0.1, -0.2 * s),
                    attitude: Quaternion::from_euler_zyx(2.0 * s, -s, 3.0 * s),
                    omega: Vector3::new(s, 0.5, -2.0 * s),
                };
                let reference = FlatOutput {
                    acceleration: Vector3::new(s, 0.0, -0.5),
                    jerk: Vector3::new(0.0, s, 0.0),
                    yaw: s,
                    ..FlatOutput::hover(Vector3::new(0.0, 0.0, 1.0), 0.0)
                };
                let cart = CartKinematics {
                    angle: 0.01 * f64::from(k),
                    rate: 1.5,
                    acceleration: s,
                };
                ok &= c.track(&obs, &reference, &cart, dt).is_ok();
                let level = AttitudeSetpoint::level(s, 16.0 + 10.0 * s);
                ok &= c.attitude(&obs, &level, &cart, dt).is_ok();
                let rates = RateSetpoint {
                    omega: Vector3::new(s, 0.0, 1.0),
                    thrust: 16.0,
                };
                ok &= c.rate(&obs, &rates, &cart, dt).is_ok();
                // Saturating allocation, adaptation and the error paths.
                ok &= allocate(
                    &vehicle,
                    cart.angle,
                    &Vector4::new(40.0, 3.0 * s, -2.0, 5.0),
                )
                .is_ok();
                ok &= c.adapt(&estimate).is_ok();
                ok &= c.track(&obs, &reference, &cart, 0.0).is_err();
                let bad = Observation {
                    omega: Vector3::new(f64::NAN, 0.0, 0.0),
                    ..obs
                };
                ok &= c.rate(&bad, &rates, &cart, dt).is_err();
            }
            c.reset();
            ok
        });
        assert!(ok);
        assert_eq!(
            n, 0,
            "{n} allocations in 5000 steps, cart-aware {cart_aware}"
        );
    }
}

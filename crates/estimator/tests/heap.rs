//! `predict`, `correct` and `update` never allocate: a counting global
//! allocator (this test binary's own) sees no allocation during thousands of
//! steps, in every mode and on the error paths.

// A global allocator is an `unsafe impl` by definition; this one only
// forwards to the system allocator and counts.
#![allow(unsafe_code, clippy::unwrap_used, missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::{Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_estimator::{CartKinematics, EkfConfig, MotorModel, ParameterEkf};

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
fn predict_correct_and_update_do_not_allocate() {
    let vehicle = Vehicle::prometheus();
    let dt = 1.0 / 222.0;
    for config in [
        EkfConfig::default(),
        EkfConfig {
            cart_aware: true,
            ..EkfConfig::default()
        },
        EkfConfig {
            motor_model: MotorModel::Squared,
            full_check_interval: 7,
            ..EkfConfig::default()
        },
        // Frozen parameters, τ among them (one warm-start candidate).
        EkfConfig {
            frozen: [false, true, false, true, false, true, true, false],
            ..EkfConfig::default()
        },
    ] {
        let mut ekf = ParameterEkf::new(&vehicle, config).unwrap();
        let (ok, n) = counted(|| {
            let mut ok = true;
            for k in 0..5000_u32 {
                let s = (f64::from(k) * 0.05).sin();
                let u = Vector4::new(0.75 + 0.05 * s, 0.75 - 0.05 * s, 0.58, 0.58 + 0.02 * s);
                let gyro = Vector3::new(0.2 * s, -0.1 * s, 0.05 * s);
                let angle = Some(CartKinematics {
                    angle: 0.001 * f64::from(k),
                    rate: 0.2,
                    acceleration: 0.01,
                });
                let r = ekf.update(&gyro, 9.8 + 0.1 * s, &u, dt, angle);
                if r.is_err() {
                    std::eprintln!("{k} update {r:?}");
                }
                ok &= r.is_ok();
                ok &= ekf.predict(&u, dt, angle).is_ok();
                let r = ekf.correct(&gyro, 9.8, angle);
                if r.is_err() {
                    std::eprintln!(
                        "{k} correct {r:?} {:?} {:?} {:?}",
                        ekf.covariance().diagonal().as_slice(),
                        ekf.state().as_slice(),
                        ekf.phase()
                    );
                    panic!();
                }
                ok &= r.is_ok();
                // The error paths and the outputs.
                ok &= ekf.update(&gyro, f64::NAN, &u, dt, angle).is_err();
                ok &= ekf.predict(&u, 0.0, angle).is_err();
                ok &= ekf.estimate().max_thrust_over_mass.value > 0.0;
                ok &= ekf.nis().is_some();
                let r = ekf.check_covariance();
                if r.is_err() {
                    std::eprintln!("{k} check {r:?}");
                }
                ok &= r.is_ok();
            }
            ok
        });
        assert!(ok);
        assert_eq!(n, 0, "{n} allocations in 5000 steps with {config:?}");
    }
}

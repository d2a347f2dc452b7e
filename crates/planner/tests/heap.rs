//! Evaluating the onboard reference does not allocate, and neither does
//! converting a planned trajectory into it: the counting allocator of
//! `quadcart_test_support`, this test binary's global allocator, sees no
//! allocation during them, nor on the error paths.

#![allow(clippy::unwrap_used, missing_docs)]

use nalgebra::Vector3;
use quadcart_core::reference::Reference;
use quadcart_planner::{PlanRequest, plan};
use quadcart_test_support::heap::{Counting, counted, installed};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn evaluating_the_onboard_reference_does_not_allocate() {
    // Else "no allocation" could come from a counter that never counts.
    assert!(installed(), "the counting allocator is not installed");
    let waypoints: Vec<Vector3<f64>> = (0..9)
        .map(|i| {
            let a = f64::from(i);
            Vector3::new(a, (0.7 * a).sin(), 0.1 * a)
        })
        .collect();
    let mut request = PlanRequest::new(waypoints, vec![1.5; 8]);
    request.yaw = Some((0..9).map(|i| 0.3 * f64::from(i)).collect());
    let trajectory = plan(&request).unwrap();
    let (onboard, n) = counted(|| trajectory.to_onboard::<8>());
    let onboard = onboard.unwrap();
    assert_eq!(n, 0, "{n} allocations converting the trajectory");
    let (too_small, n) = counted(|| Reference::<4>::try_from(&trajectory).is_err());
    assert!(too_small);
    assert_eq!(n, 0, "{n} allocations refusing the trajectory");
    let total = trajectory.duration();
    let (ok, n) = counted(|| {
        let mut ok = true;
        for k in 0..10_000_u32 {
            let t = total * (f64::from(k) / 9_000.0 - 0.05);
            ok &= onboard.evaluate(t).is_ok();
        }
        ok &= onboard.evaluate(f64::NAN).is_err();
        ok
    });
    assert!(ok);
    assert_eq!(n, 0, "{n} allocations in 10 000 evaluations");
}

//! Tracking a figure-eight at up to 2 m/s with yaw swinging while the cart
//! runs round its ring (or sweeps it) at 90°/s: errors of the true centre of
//! mass, the cart-aware model against the cart-unaware baseline, and the
//! motor-lag lead on and off.

use quadcart_core::Vehicle;

use crate::sim::{cart_running, cart_sweeping, controller, figure_eight, track};

/// Two laps.
const DURATION: f64 = 14.0;

#[test]
fn the_centre_of_mass_tracks_the_figure_eight_within_centimetres() {
    let truth = Vehicle::prometheus();
    for (name, cart) in [("running", cart_running()), ("sweeping", cart_sweeping())] {
        let mut c = controller(&truth, |_| {});
        let e = track(&truth, &mut c, figure_eight, cart, DURATION);
        eprintln!(
            "figure-eight, cart {name}: RMSE {:.2e} m, max {:.2e} m, attitude error {:.3}°",
            e.rmse,
            e.max,
            e.max_attitude.to_degrees()
        );
        assert!(e.rmse <= 0.02 && e.max <= 0.06, "{name}: {e:?}");
        assert!(e.max_attitude <= 3f64.to_radians(), "{name}: {e:?}");
        // What the model inversion achieves on its own plant: well below.
        assert!(e.rmse < 1e-3, "{name}: {e:?}");
    }
}

#[test]
fn knowing_where_the_cart_is_beats_ignoring_it() {
    let truth = Vehicle::prometheus();
    for (name, cart) in [("running", cart_running()), ("sweeping", cart_sweeping())] {
        let mut aware = controller(&truth, |_| {});
        let mut unaware = controller(&truth, |c| c.cart_aware = false);
        let a = track(&truth, &mut aware, figure_eight, cart, DURATION);
        let u = track(&truth, &mut unaware, figure_eight, cart, DURATION);
        eprintln!(
            "cart {name}: aware RMSE {:.2e} m, unaware RMSE {:.2e} m (max {:.3} m, attitude {:.1}°), ratio {:.0}",
            a.rmse,
            u.rmse,
            u.max,
            u.max_attitude.to_degrees(),
            u.rmse / a.rmse
        );
        assert!(u.rmse >= 3.0 * a.rmse, "{name}: {a:?} {u:?}");
        // The unaware model puts the centre of mass up to 2 m_cart r / M =
        // 8.5 cm off; it must still fly (the baseline is stable).
        assert!(u.rmse < 0.15 && u.max < 0.3, "{name}: {u:?}");
    }
}

#[test]
fn the_motor_lag_lead_pays_off() {
    let truth = Vehicle::prometheus();
    let mut with = controller(&truth, |c| c.motor_lag_compensation = true);
    let mut without = controller(&truth, |c| c.motor_lag_compensation = false);
    let w = track(&truth, &mut with, figure_eight, cart_running(), DURATION);
    let wo = track(&truth, &mut without, figure_eight, cart_running(), DURATION);
    eprintln!(
        "lag lead on: RMSE {:.2e} m, max {:.2e} m, attitude {:.3}°; off: RMSE {:.2e} m, max {:.2e} m, attitude {:.3}°",
        w.rmse,
        w.max,
        w.max_attitude.to_degrees(),
        wo.rmse,
        wo.max,
        wo.max_attitude.to_degrees()
    );
    // The default is on because of this.
    assert!(quadcart_control::ControllerConfig::default().motor_lag_compensation);
    assert!(w.rmse * 5.0 < wo.rmse && w.max_attitude * 5.0 < wo.max_attitude);
    // Without it the 40 ms lag still leaves the flight within the bounds.
    assert!(wo.rmse <= 0.02 && wo.max <= 0.06 && wo.max_attitude <= 3f64.to_radians());
}

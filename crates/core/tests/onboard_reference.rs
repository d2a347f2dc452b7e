//! The onboard reference's own contract: what it refuses (each error with
//! its field and message), that a refused segment leaves it unchanged, where
//! knots and out-of-range times fall, and derivatives against closed forms.
//! (That it evaluates as the planner's `Trajectory` is tested in
//! `quadcart-planner`, `tests/onboard.rs`.)

use quadcart_core::CoreError;
use quadcart_core::error::Field;
use quadcart_core::reference::Reference;

/// `p(s) = 1 + s + s² + s³` on every axis, yaw `ψ(s) = s`: a cubic reference.
const CUBIC: [f64; 4] = [1.0, 1.0, 1.0, 1.0];

#[test]
fn derivatives_are_the_closed_forms_through_snap() {
    let mut r = Reference::<2, f64, 8>::new(3, Some(1)).unwrap();
    r.push(2.0, [&CUBIC; 3], &[0.5, 1.0]).unwrap();
    let s: f64 = 0.5;
    let flat = r.evaluate(s).unwrap();
    assert_eq!(flat.position.x, 1.0 + s + s * s + s * s * s);
    assert_eq!(flat.velocity.y, 1.0 + 2.0 * s + 3.0 * s * s);
    assert_eq!(flat.acceleration.z, 2.0 + 6.0 * s);
    assert_eq!(flat.jerk.x, 6.0);
    assert_eq!(flat.snap.x, 0.0);
    assert_eq!(
        (flat.yaw, flat.yaw_rate, flat.yaw_acceleration),
        (1.0, 1.0, 0.0)
    );
}

#[test]
fn knots_belong_to_the_segment_they_start_and_times_outside_clamp() {
    let mut r = Reference::<3>::new(1, None).unwrap();
    for (d, c) in [(1.0, [0.0, 1.0]), (2.0, [1.0, -1.0]), (0.5, [-1.0, 0.0])] {
        r.push(d, [&c, &c, &c], &[]).unwrap();
    }
    assert_eq!(r.start_times(), &[0.0, 1.0, 3.0]);
    assert_eq!(r.durations(), &[1.0, 2.0, 0.5]);
    assert_eq!(r.duration(), 3.5);
    assert_eq!(r.locate(1.0).unwrap(), (1, 0.0));
    assert_eq!(r.locate(3.0).unwrap(), (2, 0.0));
    assert_eq!(r.locate(3.5).unwrap(), (2, 0.5));
    assert_eq!(r.locate(-2.0).unwrap(), (0, 0.0));
    assert_eq!(r.locate(1e300).unwrap(), (2, 0.5));
    // The slope jumps at the knot t = 1 s: the later segment's.
    assert_eq!(r.evaluate(1.0).unwrap().velocity.x, -1.0);
    assert_eq!(r.evaluate(0.999).unwrap().velocity.x, 1.0);
    assert_eq!(r.evaluate(-5.0).unwrap(), r.evaluate(0.0).unwrap());
    assert_eq!(r.evaluate(9.0).unwrap(), r.evaluate(3.5).unwrap());
}

/// A segment `push` refuses: duration, position and yaw coefficients, the
/// error and its message.
type Refused<'a> = (f64, [&'a [f64]; 3], &'a [f64], CoreError, &'a str);

#[test]
fn capacity_degree_and_times_are_typed_errors_with_their_field() {
    let e = Reference::<4, f64, 8>::new(8, None).unwrap_err();
    assert_eq!(
        e,
        CoreError::DegreeTooHigh {
            field: Field::new("reference.degree"),
            degree: 8,
            max: 7
        }
    );
    assert_eq!(
        e.to_string(),
        "`reference.degree`: degree 8 is above the reference's maximum of 7"
    );
    let e = Reference::<4>::new(7, Some(16)).unwrap_err();
    assert_eq!(e.field(), Some(Field::new("reference.yaw_degree")));

    let mut r = Reference::<1>::new(3, Some(1)).unwrap();
    let cases: [Refused; 6] = [
        (
            f64::NAN,
            [&CUBIC; 3],
            &[0.0, 1.0],
            CoreError::NonFinite {
                field: Field::indexed("reference.segment.duration", 0),
            },
            "`reference.segment[0].duration`: must be finite",
        ),
        (
            0.0,
            [&CUBIC; 3],
            &[0.0, 1.0],
            CoreError::NonPositive {
                field: Field::indexed("reference.segment.duration", 0),
                value: 0.0,
            },
            "`reference.segment[0].duration`: must be positive, got 0",
        ),
        (
            1.0,
            [&CUBIC, &CUBIC[..3], &CUBIC],
            &[0.0, 1.0],
            CoreError::WrongLength {
                field: Field::indexed("reference.segment.position", 0),
                expected: 4,
                got: 3,
            },
            "`reference.segment[0].position`: expected 4 values, got 3",
        ),
        (
            1.0,
            [&CUBIC, &CUBIC, &[1.0, f64::INFINITY, 0.0, 0.0]],
            &[0.0, 1.0],
            CoreError::NonFinite {
                field: Field::indexed("reference.segment.position", 0),
            },
            "`reference.segment[0].position`: must be finite",
        ),
        (
            1.0,
            [&CUBIC; 3],
            &[f64::NAN, 1.0],
            CoreError::NonFinite {
                field: Field::indexed("reference.segment.yaw", 0),
            },
            "`reference.segment[0].yaw`: must be finite",
        ),
        (
            f64::MAX,
            [&CUBIC; 3],
            &[0.0],
            CoreError::WrongLength {
                field: Field::indexed("reference.segment.yaw", 0),
                expected: 2,
                got: 1,
            },
            "`reference.segment[0].yaw`: expected 2 values, got 1",
        ),
    ];
    for (duration, position, yaw, error, message) in cases {
        assert_eq!(r.push(duration, position, yaw), Err(error));
        assert_eq!(error.to_string(), message);
        assert_eq!(r.segment_count(), 0, "a refused segment is not kept");
    }
    assert_eq!(r.evaluate(0.0), Err(CoreError::EmptyReference));
    r.push(1e20, [&CUBIC; 3], &[0.0, 1.0]).unwrap();
    assert_eq!(
        r.push(1.0, [&CUBIC; 3], &[0.0, 1.0]),
        Err(CoreError::TooManySegments {
            segments: 2,
            capacity: 1
        })
    );
    assert_eq!(
        r.evaluate(f64::NAN),
        Err(CoreError::NonFinite {
            field: Field::new("t")
        })
    );
    assert!(r.evaluate(f64::INFINITY).is_err());

    // A duration lost in rounding against its start time, and an end that overflows.
    let mut r = Reference::<2>::new(3, None).unwrap();
    r.push(1e20, [&CUBIC; 3], &[]).unwrap();
    let e = r.push(1.0, [&CUBIC; 3], &[]).unwrap_err();
    assert_eq!(
        e,
        CoreError::NonIncreasingTime {
            segment: 1,
            start: 1e20,
            end: 1e20
        }
    );
    assert_eq!(
        e.to_string(),
        "`reference.segment[1].duration`: is lost in rounding: the segment starting at 1e20 s \
         ends at 1e20 s"
    );
    let mut r = Reference::<2>::new(3, None).unwrap();
    r.push(f64::MAX, [&CUBIC; 3], &[]).unwrap();
    assert_eq!(
        r.push(f64::MAX, [&CUBIC; 3], &[]).unwrap_err().field(),
        Some(Field::indexed("reference.segment.duration", 1))
    );
    r.clear();
    assert_eq!((r.segment_count(), r.duration()), (0, 0.0));
}

#[test]
fn from_parts_takes_the_planners_row_major_layout() {
    let position: Vec<f64> = (0..2 * 3 * 2).map(f64::from).collect();
    let r = Reference::<2, f64, 2>::from_parts(1, Some(0), &[1.0, 2.0], &position, &[0.5, 0.25])
        .unwrap();
    let flat = r.evaluate(1.5).unwrap();
    // Segment 1 at s = 0.5: axis a is (6 + 2a) + (7 + 2a) s.
    assert_eq!(flat.position.x, 6.0 + 7.0 * 0.5);
    assert_eq!(flat.position.z, 10.0 + 11.0 * 0.5);
    assert_eq!(flat.velocity.y, 9.0);
    assert_eq!(flat.yaw, 0.25);
    assert_eq!(
        Reference::<1, f64, 2>::from_parts(1, None, &[1.0, 2.0], &position, &[]),
        Err(CoreError::TooManySegments {
            segments: 2,
            capacity: 1
        })
    );
    assert_eq!(
        Reference::<2, f64, 2>::from_parts(1, None, &[1.0, 2.0], &position[1..], &[]),
        Err(CoreError::WrongLength {
            field: Field::new("reference.position"),
            expected: 12,
            got: 11
        })
    );
    assert_eq!(
        Reference::<2, f64, 2>::from_parts(1, None, &[1.0, 2.0], &position, &[0.0]),
        Err(CoreError::WrongLength {
            field: Field::new("reference.yaw"),
            expected: 0,
            got: 1
        })
    );
}

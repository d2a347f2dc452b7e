//! The ULog layer: synthetic logs written and read back, the two reference
//! logs of `../shared/reference/` against figures pyulog 1.3.0 computed from
//! them, damaged and foreign files, and the topic filter.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use quadcart_px4::{
    FieldKind, InfoValue, LoadOptions, Px4Error, Px4Log, TopicId, Ulog, UlogWriter,
};
use quadcart_test_support::reference;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use yule_log::encode::Encode;
use yule_log::model::msg::{self, UlogMessage};
use yule_log::model::{CChar, def, inst};

/// Each topic of `log` as `(name, multi_id, samples)`.
fn topic_lengths(log: &Ulog) -> Vec<(&str, u8, usize)> {
    log.topics
        .iter()
        .map(|t| (t.name.as_str(), t.multi_id, t.len()))
        .collect()
}

fn sitl() -> Ulog {
    Ulog::read(&reference("px4_sitl.ulg"), None).unwrap()
}

fn real_quad() -> Ulog {
    Ulog::read(&reference("px4_real_quad.ulg"), None).unwrap()
}

/// A file in the temporary directory, removed when dropped.
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str) -> Self {
        Self(std::env::temp_dir().join(format!("quadcart-px4-{}-{name}", std::process::id())))
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

// ---------------------------------------------------------------- synthetic

const MIXED_FIELDS: &[(&str, FieldKind, usize)] = &[
    ("armed", FieldKind::Bool, 1),
    ("nav_state", FieldKind::U8, 1),
    ("count", FieldKind::U16, 1),
    ("flags", FieldKind::U32, 2),
    ("ubig", FieldKind::U64, 1),
    ("offset", FieldKind::I8, 1),
    ("temperature", FieldKind::I16, 1),
    ("rel", FieldKind::I32, 2),
    ("big", FieldKind::I64, 1),
    ("thrust", FieldKind::F32, 1),
    ("lat", FieldKind::F64, 1),
    ("xyz", FieldKind::F64, 3),
];

/// Sample `k` of the mixed topic, flattened in field order.
fn mixed_sample(k: usize) -> Vec<f64> {
    let k = k as f64;
    vec![
        k % 2.0,
        255.0 - k,
        1000.0 + k,
        4_000_000_000.0,
        k,
        18_446_744_073_709_549_568.0, // the largest f64 below 2^64
        -128.0 + k,
        -300.0 * k,
        -2_000_000_000.0,
        k * 7.0,
        -9_223_372_036_854_775_808.0, // -2^63
        0.1 * k,
        47.397_741_972_820_98 + 1e-9 * k,
        f64::NAN,
        -k,
        1e300,
    ]
}

/// `actuator_outputs` instance `multi_id`, sample `k`.
fn outputs_sample(multi_id: u8, k: usize) -> Vec<f64> {
    let base = f64::from(multi_id) * 100.0;
    vec![
        4.0 + f64::from(multi_id),
        base + 1000.0 + k as f64,
        base + 0.1 * k as f64,
        base - 1.0 / 3.0,
        f64::INFINITY,
    ]
}

/// A log with two instances of `actuator_outputs`, a topic of every kind,
/// an empty topic, parameters and info.
fn synthetic() -> (UlogWriter, [TopicId; 4]) {
    let mut writer = UlogWriter::new(1_000_000);
    writer
        .info("sys_name", "PX4")
        .info("ver_hw", "QUADCART_SIM")
        .info_u32("ver_sw_release", 0x010D_03FF)
        .parameter_i32("SYS_AUTOSTART", 4001)
        .parameter_i32("PWM_MAIN_FUNC1", -7)
        .parameter_f32("CA_ROTOR0_PX", 0.216_408)
        .parameter_f32("THR_MDL_FAC", 0.0);
    let outputs = [
        ("noutputs", FieldKind::U32, 1),
        ("output", FieldKind::F32, 4),
    ];
    let out0 = writer.topic("actuator_outputs", 0, &outputs).unwrap();
    let mixed = writer.topic("vehicle_mixed", 0, MIXED_FIELDS).unwrap();
    let out1 = writer.topic("actuator_outputs", 1, &outputs).unwrap();
    let silent = writer
        .topic("never_published", 0, &[("x", FieldKind::F32, 1)])
        .unwrap();
    for k in 0..50 {
        let t = 1_000_000 + 10_000 * k as u64;
        writer.push(out0, t, &outputs_sample(0, k)).unwrap();
        writer.push(mixed, t + 1, &mixed_sample(k)).unwrap();
        if k % 2 == 0 {
            writer.push(out1, t + 2, &outputs_sample(1, k / 2)).unwrap();
        }
    }
    (writer, [out0, mixed, out1, silent])
}

fn f32_rounded(values: &[f64]) -> Vec<f64> {
    values.iter().map(|&v| f64::from(v as f32)).collect()
}

/// Equal, NaN equal to NaN.
fn assert_same(actual: &[f64], expected: &[f64], what: &str) {
    assert_eq!(actual.len(), expected.len(), "{what}: length");
    for (i, (a, e)) in actual.iter().zip(expected).enumerate() {
        assert!(
            a == e || (a.is_nan() && e.is_nan()),
            "{what}[{i}]: {a} != {e}"
        );
    }
}

#[test]
fn synthetic_log_reads_back_value_for_value() {
    let (writer, _) = synthetic();
    let log = Ulog::from_bytes(&writer.to_bytes(), None).unwrap();

    assert_eq!(log.start_timestamp_us, 1_000_000);
    assert_eq!(log.info_text("sys_name"), Some("PX4"));
    assert_eq!(
        log.info.get("ver_sw_release"),
        Some(&InfoValue::Integer(0x010D_03FF))
    );
    assert_eq!(log.info_text("ver_hw"), Some("QUADCART_SIM"));
    assert_eq!(log.info_integer("ver_sw_release"), Some(0x010D_03FF));
    assert_eq!(log.info_text("ver_sw_release"), None);
    assert_eq!(log.px4_version().as_deref(), Some("1.13.3"));
    assert_eq!(log.parameter("SYS_AUTOSTART"), Some(4001.0));
    assert_eq!(log.parameter("PWM_MAIN_FUNC1"), Some(-7.0));
    assert_eq!(
        log.parameter("CA_ROTOR0_PX"),
        Some(f64::from(0.216_408_f32))
    );
    assert_eq!(log.parameter("THR_MDL_FAC"), Some(0.0));
    assert_eq!(log.parameter("MC_ROLL_P"), None);
    assert_eq!(log.parameters.len(), 4);
    assert!(log.changed_parameters.is_empty());

    // Instances stay apart; the silent topic is subscribed but has no data.
    assert_eq!(
        topic_lengths(&log),
        [
            ("actuator_outputs", 0, 50),
            ("actuator_outputs", 1, 25),
            ("never_published", 0, 0),
            ("vehicle_mixed", 0, 50),
        ]
    );
    assert!(log.topic("never_published", 0).is_none());
    assert!(log.topic("actuator_outputs", 2).is_none());
    let ids: Vec<u8> = log
        .instances("actuator_outputs")
        .map(|t| t.multi_id)
        .collect();
    assert_eq!(ids, [0, 1]);
    assert_eq!(log.instances("never_published").count(), 0);

    for multi_id in [0_u8, 1] {
        let topic = log.topic("actuator_outputs", multi_id).unwrap();
        let n = topic.len();
        let step = if multi_id == 0 { 1 } else { 2 };
        let expected_t: Vec<u64> = (0..n)
            .map(|k| 1_000_000 + 10_000 * (step * k) as u64 + 2 * u64::from(multi_id))
            .collect();
        assert_eq!(topic.timestamp, expected_t);
        assert_eq!(topic.array_len("output"), 4);
        assert_eq!(topic.fields.len(), 5);
        let rows: Vec<Vec<f64>> = (0..n).map(|k| outputs_sample(multi_id, k)).collect();
        let column = |i: usize| rows.iter().map(|r| r[i]).collect::<Vec<f64>>();
        assert_same(topic.field("noutputs").unwrap(), &column(0), "noutputs");
        for i in 0..4 {
            assert_same(
                topic.array("output", i).unwrap(),
                &f32_rounded(&column(1 + i)),
                &format!("output[{i}] of instance {multi_id}"),
            );
        }
    }

    let mixed = log.topic("vehicle_mixed", 0).unwrap();
    let expected_names = [
        "armed",
        "nav_state",
        "count",
        "flags[0]",
        "flags[1]",
        "ubig",
        "offset",
        "temperature",
        "rel[0]",
        "rel[1]",
        "big",
        "thrust",
        "lat",
        "xyz[0]",
        "xyz[1]",
        "xyz[2]",
    ];
    let mut sorted = expected_names.to_vec();
    sorted.sort_unstable();
    assert_eq!(
        mixed.fields.keys().map(String::as_str).collect::<Vec<_>>(),
        sorted
    );
    assert!(mixed.field("timestamp").is_none());
    assert_eq!(mixed.array_len("xyz"), 3);
    assert_eq!(mixed.array_len("rel"), 2);
    assert_eq!(mixed.array_len("lat"), 0);
    for (i, name) in expected_names.iter().enumerate() {
        let expected: Vec<f64> = (0..50).map(|k| mixed_sample(k)[i]).collect();
        let expected = if *name == "thrust" {
            f32_rounded(&expected)
        } else {
            expected
        };
        assert_same(mixed.field(name).unwrap(), &expected, name);
    }
}

#[test]
fn written_file_reads_back_from_disk() {
    let (writer, _) = synthetic();
    let file = TempFile::new("written.ulg");
    writer.write(&file.0).unwrap();
    let from_disk = Ulog::read(&file.0, None).unwrap();
    let from_memory = Ulog::from_bytes(&writer.to_bytes(), None).unwrap();
    assert_eq!(std::fs::read(&file.0).unwrap(), writer.to_bytes());
    assert_eq!(from_disk.topics.len(), from_memory.topics.len());
    assert_eq!(from_disk.parameters, from_memory.parameters);
    assert_eq!(from_disk.info, from_memory.info);
    let a = from_disk.topic("actuator_outputs", 1).unwrap();
    assert_eq!(a, from_memory.topic("actuator_outputs", 1).unwrap());
}

#[test]
fn samples_are_written_in_timestamp_order() {
    let mut writer = UlogWriter::new(0);
    let a = writer.topic("a", 0, &[("v", FieldKind::I32, 1)]).unwrap();
    let b = writer.topic("b", 0, &[("v", FieldKind::I32, 1)]).unwrap();
    // Pushed out of order; equal timestamps keep the order pushed.
    writer.push(a, 30, &[1.0]).unwrap();
    writer.push(b, 10, &[2.0]).unwrap();
    writer.push(a, 10, &[3.0]).unwrap();
    writer.push(a, 10, &[4.0]).unwrap();
    writer.push(b, 20, &[5.0]).unwrap();
    let log = Ulog::from_bytes(&writer.to_bytes(), None).unwrap();
    let a = log.topic("a", 0).unwrap();
    assert_eq!(a.timestamp, [10, 10, 30]);
    assert_eq!(a.field("v").unwrap(), [3.0, 4.0, 1.0]);
    let b = log.topic("b", 0).unwrap();
    assert_eq!(b.timestamp, [10, 20]);
    assert_eq!(b.field("v").unwrap(), [2.0, 5.0]);
}

#[test]
fn px4_version_decodes_every_release_type() {
    let version = |release: Option<u32>| {
        let mut writer = UlogWriter::new(0);
        if let Some(release) = release {
            writer.info_u32("ver_sw_release", release);
        }
        Ulog::from_bytes(&writer.to_bytes(), None)
            .unwrap()
            .px4_version()
    };
    assert_eq!(version(Some(0x010D_03FF)).as_deref(), Some("1.13.3"));
    assert_eq!(version(Some(17_760_256)).as_deref(), Some("1.15.0-dev"));
    assert_eq!(version(Some(0x010E_0040)).as_deref(), Some("1.14.0-alpha"));
    assert_eq!(version(Some(0x010E_0080)).as_deref(), Some("1.14.0-beta"));
    assert_eq!(version(Some(0x010E_02C0)).as_deref(), Some("1.14.2-rc"));
    assert_eq!(version(Some(0)), None);
    assert_eq!(version(None), None);
}

/// A message as yule_log encodes it (for what the writer does not write).
fn encoded(message: &UlogMessage) -> Vec<u8> {
    let mut bytes = Vec::new();
    message.encode(&mut bytes).unwrap();
    bytes
}

fn multi_info(key: &str, text: &str, is_continued: bool) -> Vec<u8> {
    encoded(&UlogMessage::MultiInfo(msg::MultiInfo {
        is_continued,
        key: key.to_owned(),
        r#type: def::TypeExpr {
            base_type: def::BaseType::CHAR,
            array_size: Some(text.len()),
        },
        value: inst::FieldValue::ArrayChar(text.bytes().map(CChar).collect()),
    }))
}

#[test]
fn parameters_of_the_data_section_are_changes_at_the_last_timestamp() {
    let mut writer = UlogWriter::new(500);
    writer.parameter_f32("MPC_THR_HOVER", 0.5);
    let topic = writer.topic("t", 0, &[("v", FieldKind::F32, 1)]).unwrap();
    writer.push(topic, 2_000, &[1.0]).unwrap();
    writer.push(topic, 1_000, &[2.0]).unwrap();
    let mut bytes = writer.to_bytes();
    let parameter = |value: f32| {
        encoded(&UlogMessage::Parameter(msg::Parameter {
            key: "MPC_THR_HOVER".to_owned(),
            r#type: def::TypeExpr {
                base_type: def::BaseType::FLOAT,
                array_size: None,
            },
            value: inst::ParameterValue::FLOAT(value),
        }))
    };
    bytes.extend(parameter(0.25));
    bytes.extend(multi_info("boot_console_output", "HW arch: ", false));
    bytes.extend(multi_info("boot_console_output", "SITL\n", true));
    bytes.extend(multi_info("excluded_optional_topics", "airspeed", false));
    bytes.extend(multi_info(
        "excluded_optional_topics",
        "camera_capture",
        false,
    ));
    let log = Ulog::from_bytes(&bytes, None).unwrap();
    assert_eq!(log.parameter("MPC_THR_HOVER"), Some(0.5));
    assert_eq!(
        log.changed_parameters,
        [(2_000, "MPC_THR_HOVER".to_owned(), 0.25)]
    );
    assert_eq!(
        log.info_text("boot_console_output"),
        Some("HW arch: SITL\n")
    );
    assert_eq!(
        log.info_text("excluded_optional_topics"),
        Some("airspeed\ncamera_capture")
    );
}

#[test]
fn writer_refuses_what_it_cannot_write() {
    let mut writer = UlogWriter::new(0);
    let t = writer
        .topic(
            "t",
            0,
            &[
                ("u", FieldKind::U8, 1),
                ("i", FieldKind::I8, 2),
                ("b", FieldKind::Bool, 1),
                ("f", FieldKind::F32, 1),
            ],
        )
        .unwrap();
    let write_error = |result: Result<(), Px4Error>| match result {
        Err(Px4Error::Write { .. }) => {}
        other => panic!("expected Px4Error::Write, got {other:?}"),
    };
    writer
        .push(t, 0, &[255.0, -128.0, 127.0, 1.0, f64::NAN])
        .unwrap();
    write_error(writer.push(t, 0, &[256.0, 0.0, 0.0, 0.0, 0.0]));
    write_error(writer.push(t, 0, &[-1.0, 0.0, 0.0, 0.0, 0.0]));
    write_error(writer.push(t, 0, &[1.5, 0.0, 0.0, 0.0, 0.0]));
    write_error(writer.push(t, 0, &[f64::NAN, 0.0, 0.0, 0.0, 0.0]));
    write_error(writer.push(t, 0, &[0.0, 0.0, -129.0, 0.0, 0.0]));
    write_error(writer.push(t, 0, &[0.0, 0.0, 0.0, 2.0, 0.0]));
    write_error(writer.push(t, 0, &[0.0, 0.0, 0.0, 0.0, 1e39]));
    write_error(writer.push(t, 0, &[0.0, 0.0, 0.0, 0.0]));
    write_error(writer.push(t, 0, &[0.0; 6]));
    // A topic of a writer with more topics.
    let mut other = UlogWriter::new(0);
    other.topic("x", 0, &[]).unwrap();
    let foreign = other.topic("y", 0, &[]).unwrap();
    write_error(writer.push(foreign, 0, &[]));

    let topic_error = |result: Result<TopicId, Px4Error>| match result {
        Err(Px4Error::Write { .. }) => {}
        other => panic!("expected Px4Error::Write, got {other:?}"),
    };
    let fields = [("v", FieldKind::F32, 3)];
    writer.topic("s", 0, &fields).unwrap();
    writer.topic("s", 1, &fields).unwrap();
    topic_error(writer.topic("s", 1, &fields));
    topic_error(writer.topic("s", 2, &[("v", FieldKind::F32, 2)]));
    topic_error(writer.topic("s", 2, &[("w", FieldKind::F32, 3)]));
    topic_error(writer.topic("bad name", 0, &fields));
    topic_error(writer.topic("r", 0, &[("timestamp", FieldKind::U64, 1)]));
    topic_error(writer.topic("r", 0, &[("_padding0", FieldKind::U8, 3)]));
    topic_error(writer.topic("r", 0, &[("v", FieldKind::U8, 1), ("v", FieldKind::U8, 1)]));
    topic_error(writer.topic("r", 0, &[("v", FieldKind::U8, 0)]));
    topic_error(writer.topic("r", 0, &[("v", FieldKind::F64, 9000)]));

    // Only the accepted samples are in the log.
    let log = Ulog::from_bytes(&writer.to_bytes(), None).unwrap();
    let topic = log.topic("t", 0).unwrap();
    assert_eq!(topic.len(), 1);
    assert_eq!(topic.field("u").unwrap(), [255.0]);
    assert_eq!(topic.array("i", 0).unwrap(), [-128.0]);
    assert_eq!(topic.array("i", 1).unwrap(), [127.0]);
    assert_eq!(topic.field("b").unwrap(), [1.0]);
    assert!(topic.field("f").unwrap()[0].is_nan());

    // An info key the format cannot hold is left out and reported on write.
    writer.info("not a key", "x").info("fine", "y");
    let log = Ulog::from_bytes(&writer.to_bytes(), None).unwrap();
    assert_eq!(log.info.keys().collect::<Vec<_>>(), ["fine"]);
    let file = TempFile::new("refused.ulg");
    assert!(matches!(writer.write(&file.0), Err(Px4Error::Write { .. })));
    assert!(!file.0.exists());
}

// ---------------------------------------------------------------- reference

#[test]
fn sitl_reference_matches_pyulog() {
    let log = sitl();
    // Figures below from pyulog 1.3.0 reading the same file.
    assert_eq!(log.start_timestamp_us, 1_710_773_350_346_000);
    assert_eq!(log.parameters.len(), 875);
    assert!(log.changed_parameters.is_empty());
    assert_eq!(log.parameter("THR_MDL_FAC"), Some(0.0));
    assert_eq!(log.parameter("PWM_MAIN_FUNC1"), Some(101.0));
    assert_eq!(log.parameter("CA_ROTOR_COUNT"), Some(4.0));
    assert_eq!(log.info_text("ver_hw"), Some("PX4_SITL"));
    assert_eq!(log.info_integer("ver_sw_release"), Some(17_760_256));
    assert_eq!(log.px4_version().as_deref(), Some("1.15.0-dev"));
    // pyulog lists the instances that have data.
    assert_eq!(log.topics.iter().filter(|t| !t.is_empty()).count(), 69);

    let sc = log.topic("sensor_combined", 0).unwrap();
    assert_eq!(sc.len(), 7783);
    assert_eq!(sc.timestamp[0], 1_710_773_350_354_000);
    assert_eq!(sc.timestamp[7782], 1_710_773_381_482_000);
    let names: Vec<&str> = sc.fields.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "accel_calibration_count",
            "accelerometer_clipping",
            "accelerometer_integral_dt",
            "accelerometer_m_s2[0]",
            "accelerometer_m_s2[1]",
            "accelerometer_m_s2[2]",
            "accelerometer_timestamp_relative",
            "gyro_calibration_count",
            "gyro_clipping",
            "gyro_integral_dt",
            "gyro_rad[0]",
            "gyro_rad[1]",
            "gyro_rad[2]",
        ]
    );
    assert_eq!(
        sc.array("gyro_rad", 0).unwrap()[100],
        0.001_065_267_715_603_113_2
    );
    assert_eq!(
        sc.array("accelerometer_m_s2", 2).unwrap()[5000],
        -10.224_040_031_433_105
    );
    assert_eq!(sc.field("gyro_integral_dt").unwrap()[0], 4000.0);

    assert_eq!(log.topic("actuator_motors", 0).unwrap().len(), 313);
    let outputs = log.topic("actuator_outputs", 0).unwrap();
    assert_eq!(outputs.len(), 313);
    assert_eq!(outputs.array_len("output"), 16);
    assert_eq!(outputs.array("output", 0).unwrap()[200], 1527.0);
    assert_eq!(outputs.field("noutputs").unwrap()[200], 16.0);

    // Two instances of one topic, kept apart.
    let baro: Vec<&quadcart_px4::Topic> = log.instances("sensor_baro").collect();
    assert_eq!(baro.len(), 2);
    assert_eq!(baro[0].field("pressure").unwrap()[10], 95_602.835_937_5);
    assert_eq!(baro[1].field("pressure").unwrap()[10], 95_597.5);
    assert_eq!(baro[0].field("device_id").unwrap()[0], 6_620_172.0);
    assert_eq!(baro[1].field("device_id").unwrap()[0], 6_620_428.0);

    // Nested formats: a struct, and an array of structs with padding.
    let triplet = log.topic("position_setpoint_triplet", 0).unwrap();
    assert_eq!(
        triplet.field("current.lat").unwrap()[76],
        47.397_741_972_820_98
    );
    assert_eq!(triplet.field("current.alt").unwrap()[76], 490.499_023_437_5);
    assert_eq!(triplet.field("current.valid").unwrap()[76], 1.0);
    assert_eq!(
        triplet.field("current.timestamp").unwrap()[76],
        1_710_773_365_282_000.0
    );
    assert!(triplet.field("current._padding0[0]").is_none());
    let esc = log.topic("esc_status", 0).unwrap();
    assert_eq!(esc.len(), 126);
    // pyulog's 144 columns less `timestamp` and 42 padding bytes.
    assert_eq!(esc.fields.len(), 101);
    assert_eq!(esc.field("esc[3].esc_rpm").unwrap()[61], 12.0);
    assert_eq!(
        esc.field("esc[3].esc_voltage").unwrap()[61],
        16.198_200_225_830_078
    );

    let position = log.topic("vehicle_local_position", 0).unwrap();
    assert_eq!(position.field("z").unwrap()[300], 0.238_103_300_333_023_07);
    assert_eq!(position.field("xy_valid").unwrap()[300], 1.0);
}

#[test]
fn real_quad_reference_matches_pyulog() {
    let log = real_quad();
    // Figures below from pyulog 1.3.0 reading the same file.
    assert_eq!(log.start_timestamp_us, 1_093_471_471);
    assert_eq!(log.parameters.len(), 1131);
    assert_eq!(log.parameter("SYS_AUTOSTART"), Some(4001.0));
    assert_eq!(log.parameter("PWM_AUX_FUNC1"), Some(101.0));
    let px = log.parameter("CA_ROTOR0_PX").unwrap();
    assert!((px - 0.216_408).abs() < 1e-6, "CA_ROTOR0_PX = {px}");
    assert_eq!(px, 0.216_407_999_396_324_16);
    assert_eq!(log.info_integer("ver_sw_release"), Some(17_760_256));
    assert_eq!(log.px4_version().as_deref(), Some("1.15.0-dev"));
    assert_eq!(log.info_text("ver_hw"), Some("CUBEPILOT_CUBEORANGE"));
    assert_eq!(log.info_text("sys_mcu"), Some("STM32H7[4|5]xxx, rev. V"));
    assert_eq!(
        log.info_text("ver_sw"),
        Some("c78389a855391adaf2dd05f58afcbc6b1500ff1a")
    );
    // Multi-info: pyulog's continued parts joined, and 36 separate entries.
    let boot = log.info_text("boot_console_output").unwrap();
    assert_eq!(boot.len(), 3329);
    assert!(boot.starts_with("HW arch: CUBEPILOT_CUBEORANGE\nPX4 git-hash: "));
    assert_eq!(log.info_text("perf_counter_preflight").unwrap().len(), 7838);
    let excluded = log.info_text("excluded_optional_topics").unwrap();
    assert_eq!(excluded.lines().count(), 36);
    assert!(excluded.starts_with("actuator_controls_status_0\nairspeed_validated\n"));

    assert_eq!(log.topics.iter().filter(|t| !t.is_empty()).count(), 111);

    let sc = log.topic("sensor_combined", 0).unwrap();
    assert_eq!(sc.len(), 6163);
    assert_eq!(sc.timestamp[3000], 1_109_879_630);
    assert_eq!(
        sc.array("gyro_rad", 1).unwrap()[3000],
        0.049_547_556_787_729_26
    );

    let motors = log.topic("actuator_motors", 0).unwrap();
    assert_eq!(motors.len(), 330);
    assert_eq!(motors.array_len("control"), 12);
    assert_eq!(
        motors.array("control", 0).unwrap()[150],
        0.285_357_922_315_597_53
    );

    assert!(log.topic("actuator_outputs", 0).is_none());
    let outputs: Vec<u8> = log
        .instances("actuator_outputs")
        .map(|t| t.multi_id)
        .collect();
    assert_eq!(outputs, [1]);
    let outputs = log.topic("actuator_outputs", 1).unwrap();
    assert_eq!(outputs.len(), 330);
    assert_eq!(outputs.array("output", 2).unwrap()[100], 1554.0);

    let thrust = log.topic("vehicle_thrust_setpoint", 0).unwrap();
    assert_eq!(thrust.len(), 1643);
    assert_eq!(
        thrust.array("xyz", 2).unwrap()[800],
        -0.468_162_924_051_284_8
    );

    let hover = log.topic("hover_thrust_estimate", 0).unwrap();
    assert_eq!(hover.len(), 254);
    assert_eq!(hover.timestamp[100], 1_108_516_902);
    assert_eq!(
        hover.field("hover_thrust").unwrap()[100],
        0.485_373_497_009_277_34
    );
    assert_eq!(hover.field("valid").unwrap()[100], 1.0);

    let estimators: Vec<u8> = log
        .instances("estimator_status")
        .map(|t| t.multi_id)
        .collect();
    assert_eq!(estimators, [0, 1, 2]);
}

#[test]
fn topic_filter_decodes_only_the_listed_topics() {
    let path = reference("px4_real_quad.ulg");
    let wanted = ["sensor_combined", "actuator_outputs", "no_such_topic"];
    let filtered = Ulog::read(&path, Some(&wanted)).unwrap();
    // Instance 0 of actuator_outputs is subscribed but never published.
    let names = topic_lengths(&filtered);
    assert_eq!(
        names,
        [
            ("actuator_outputs", 0, 0),
            ("actuator_outputs", 1, 330),
            ("sensor_combined", 0, 6163)
        ]
    );

    // What was decoded is what a full read decodes; the rest is the same.
    let full = real_quad();
    for (name, multi_id, _) in names {
        assert_eq!(filtered.topic(name, multi_id), full.topic(name, multi_id));
    }
    assert_eq!(filtered.parameters, full.parameters);
    assert_eq!(filtered.info, full.info);
    assert_eq!(filtered.start_timestamp_us, full.start_timestamp_us);

    let nothing = Ulog::read(&path, Some(&[])).unwrap();
    assert!(nothing.topics.is_empty());
    assert_eq!(nothing.parameters.len(), 1131);
}

// ------------------------------------------------------------------- damage

#[test]
fn missing_file_is_an_io_error() {
    let path = Path::new("/nonexistent/quadcart/flight.ulg");
    match Ulog::read(path, None) {
        Err(Px4Error::Io { path: p, source }) => {
            assert_eq!(p, path);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("expected Px4Error::Io, got {other:?}"),
    }
}

#[test]
fn files_that_are_not_ulog_are_refused() {
    let file = TempFile::new("notes.txt");
    std::fs::write(&file.0, "These are not the logs you are looking for.\n").unwrap();
    match Ulog::read(&file.0, None) {
        Err(Px4Error::NotUlog { path, .. }) => assert_eq!(path, file.0),
        other => panic!("expected Px4Error::NotUlog, got {other:?}"),
    }

    let header = UlogWriter::new(7).to_bytes();
    for bytes in [&b""[..], &header[..10], &header[..15]] {
        match Ulog::from_bytes(bytes, None) {
            Err(Px4Error::NotUlog { path, .. }) => assert_eq!(path, Path::new("<memory>")),
            other => panic!(
                "{} bytes: expected Px4Error::NotUlog, got {other:?}",
                bytes.len()
            ),
        }
    }
    // A header and nothing else is an empty log.
    let empty = Ulog::from_bytes(&header[..16], None).unwrap();
    assert_eq!(empty.start_timestamp_us, 7);
    assert!(empty.topics.is_empty() && empty.info.is_empty());
}

#[test]
fn log_cut_inside_a_message_keeps_the_messages_before() {
    let mut writer = UlogWriter::new(0);
    let topic = writer.topic("t", 0, &[("v", FieldKind::F64, 2)]).unwrap();
    for k in 0..10 {
        writer.push(topic, k, &[k as f64, -(k as f64)]).unwrap();
    }
    let bytes = writer.to_bytes();
    // Each data message: 3 header bytes, msg_id, timestamp, two doubles.
    let message_len = 3 + 2 + 8 + 16;
    let data_start = bytes.len() - 10 * message_len;
    for complete in 0..10 {
        for into_next in [1, 2, 3, 10, message_len - 1] {
            let cut = data_start + complete * message_len + into_next;
            let log = Ulog::from_bytes(&bytes[..cut], None).unwrap();
            let expected: Vec<u64> = (0..complete as u64).collect();
            let t = log.topics.first().unwrap();
            assert_eq!(t.timestamp, expected, "cut at {cut}");
            assert_eq!(t.array("v", 1).unwrap().len(), complete);
        }
    }

    // A real log cut in the middle of its data section.
    let full = std::fs::read(reference("px4_real_quad.ulg")).unwrap();
    let cut = Ulog::from_bytes(&full[..full.len() / 2 + 7], None).unwrap();
    let whole = real_quad();
    assert_eq!(cut.parameters, whole.parameters);
    let (a, b) = (
        cut.topic("sensor_combined", 0).unwrap(),
        whole.topic("sensor_combined", 0).unwrap(),
    );
    assert!(a.len() > 1000 && a.len() < b.len(), "{} samples", a.len());
    assert_eq!(a.timestamp[..], b.timestamp[..a.len()]);
    for (name, column) in &a.fields {
        assert_eq!(column[..], b.fields[name][..a.len()], "{name}");
    }
}

#[test]
fn a_log_cut_before_its_parameters_names_the_file_in_what_it_lacks() {
    let full = std::fs::read(reference("px4_real_quad.ulg")).unwrap();
    let file = TempFile::new("cut.ulg");
    for cut in [16, 64, 200] {
        std::fs::write(&file.0, &full[..cut]).unwrap();
        let error = Px4Log::read(&file.0, &LoadOptions::default()).unwrap_err();
        let text = error.to_string();
        assert!(
            text.starts_with(&format!("{}: ", file.0.display())),
            "cut at {cut}: {text}"
        );
    }
}

#[test]
fn load_options_are_checked_whatever_the_log_uses() {
    let real = reference("px4_real_quad.ulg");
    let refused = |options: LoadOptions| Px4Log::read(&real, &options).unwrap_err().to_string();
    let text = refused(LoadOptions {
        command_delay: 1e300,
        ..LoadOptions::default()
    });
    assert_eq!(text, "`command_delay`: must be within ±1 s, got 1e300");
    // The real flight's commands are actuator_motors: the limits are unused, and checked.
    for limits in [(1e300, 2e300), (2000.0, 1000.0), (f64::NAN, 1.0)] {
        let text = refused(LoadOptions {
            pwm_limits: Some(limits),
            ..LoadOptions::default()
        });
        assert!(
            text.starts_with("`pwm_limits`: must be (min, max) with min < max"),
            "{text}"
        );
    }
    assert!(
        Px4Log::read(
            &real,
            &LoadOptions {
                command_delay: -0.02,
                pwm_limits: Some((1000.0, 2000.0)),
                ..LoadOptions::default()
            }
        )
        .is_ok()
    );
}

/// A raw ULog frame: size, type, body.
fn frame(kind: u8, body: &[u8]) -> Vec<u8> {
    let mut bytes = u16::try_from(body.len()).unwrap().to_le_bytes().to_vec();
    bytes.push(kind);
    bytes.extend_from_slice(body);
    bytes
}

/// Where the definitions start in a log of [`UlogWriter`]: after the
/// 16-byte header and the 43-byte flag bits message.
const DEFINITIONS: usize = 16 + 43;

#[test]
fn definitions_that_would_crash_the_decoder_are_left_out() {
    let mut writer = UlogWriter::new(0);
    let good = writer
        .topic("good", 0, &[("v", FieldKind::F32, 1)])
        .unwrap();
    writer.push(good, 5, &[1.5]).unwrap();
    let bytes = writer.to_bytes();
    let hostile: [&[u8]; 5] = [
        // A number beyond usize (yule_log's tokenizer panics).
        b"huge:uint64_t timestamp;float[99999999999999999999999] x;",
        // An array no message can hold (the allocation aborts).
        b"wide:uint64_t timestamp;double[100000000000000] x;",
        // Formats nesting each other without end (the recursion overflows).
        b"loop_a:uint64_t timestamp;loop_b x;",
        b"loop_b:loop_a y;",
        // Small arrays that nest to too many values.
        b"deep:uint64_t timestamp;good_child[60000] x;",
    ];
    let late_child = frame(b'F', b"good_child:double[60000] z;");
    let mut damaged = bytes[..DEFINITIONS].to_vec();
    for text in hostile {
        damaged.extend(frame(b'F', text));
    }
    damaged.extend(&late_child);
    damaged.extend(frame(b'I', b"\x24char[99999999999999999999999999] k"));
    damaged.extend(&bytes[DEFINITIONS..]);
    for (msg_id, name) in [(1_u16, "huge"), (2, "wide"), (3, "loop_a"), (4, "deep")] {
        let mut subscription = vec![0];
        subscription.extend(msg_id.to_le_bytes());
        subscription.extend(name.as_bytes());
        damaged.extend(frame(b'A', &subscription));
        let mut data = msg_id.to_le_bytes().to_vec();
        data.extend([0; 64]);
        damaged.extend(frame(b'D', &data));
    }

    let log = Ulog::from_bytes(&damaged, None).unwrap();
    let names: Vec<&str> = log.topics.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["good"]);
    assert_eq!(log.topic("good", 0).unwrap().field("v").unwrap(), [1.5]);
    assert!(log.info.is_empty());
}

#[test]
fn random_damage_after_the_header_never_fails_the_read() {
    let (writer, _) = synthetic();
    let bytes = writer.to_bytes();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for round in 0..300 {
        let mut damaged = bytes.clone();
        for _ in 0..rng.random_range(1..8) {
            let at = rng.random_range(DEFINITIONS..damaged.len());
            damaged[at] = rng.random();
        }
        if round % 3 == 0 {
            let cut = rng.random_range(DEFINITIONS..damaged.len());
            damaged.truncate(cut);
        }
        // The header and flag bits are intact, so the log reads; every
        // column of what the damage left is as long as its timestamps.
        let log = Ulog::from_bytes(&damaged, None)
            .unwrap_or_else(|error| panic!("round {round}: {error}"));
        for topic in &log.topics {
            assert!(topic.fields.values().all(|c| c.len() == topic.len()));
        }
    }
}

//! The `quadcart` command: the default mission, its log, determinism, a
//! killed run, Ctrl-C, bad scenario files, `identify` on a log, `sweep`
//! campaigns, and the exit codes and one-line messages of every failure.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use quadcart_log::{self as log, Topic};
use quadcart_sim::scenario::DEFAULT_SCENARIO;
use quadcart_sim::sweep::METRICS;
use quadcart_test_support::reference;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_quadcart"))
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("quadcart-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    bin().args(args).stdin(Stdio::null()).output().unwrap()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn simulate(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["simulate", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let output = run(&args);
    assert!(output.status.success(), "{}", text(&output.stderr));
    output
}

#[test]
fn the_default_mission_writes_every_topic_at_its_rate() {
    let dir = scratch("default");
    let out = dir.join("flight.mcap");
    let output = simulate(&out, &["--duration", "4"]);
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("tracking RMSE") && stdout.contains("real time"),
        "{stdout}"
    );
    let info = log::inspect(&out).unwrap();
    assert!(info.damage.is_none());
    for topic in Topic::ALL {
        let t = info
            .topic(topic.name())
            .unwrap_or_else(|| panic!("{topic} missing"));
        assert_eq!(t.schema_name, topic.schema_name());
        assert_eq!(t.message_encoding, "json");
        assert_eq!(t.schema_encoding, "jsonschema");
    }
    // 4 s at the default rates, both ends included: 50 Hz state, 222 Hz IMU
    // and commands, 22.2 Hz estimator; the scenes and the path once.
    let count = |name: &str| info.topic(name).unwrap().message_count;
    assert_eq!(count("/state"), 201);
    assert_eq!(count("/tf"), 201);
    assert_eq!(count("/imu"), 4 * 222 + 1);
    assert_eq!(count("/command"), 4 * 222 + 1);
    assert_eq!(count("/estimator"), 89);
    assert_eq!(count("/plan/scene"), 1);
    assert!(info.metadata("scenario").is_some() && info.metadata("summary").is_some());
    assert!((info.duration_s() - 4.0).abs() < 1e-9);
}

#[test]
fn json_summary_is_all_of_stdout() {
    let dir = scratch("json");
    let out = dir.join("f.mcap");
    let output = simulate(&out, &["--duration", "2", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    for key in [
        "tracking_rmse_m",
        "tracking_max_m",
        "attitude_error_max_deg",
        "corridor_violation_max_m",
        "saturation_s",
        "parameters",
        "wall_s",
        "sim_s",
        "real_time_factor",
    ] {
        assert!(v.get(key).is_some(), "{key} missing in {v}");
    }
    assert_eq!(v["sim_s"], 2.0);
    let p = &v["parameters"]["max_thrust_over_mass"];
    for key in ["estimate", "std", "truth", "error_pct"] {
        assert!(p[key].is_number(), "{p}");
    }
}

#[test]
fn the_same_seed_writes_the_same_bytes() {
    let dir = scratch("seed");
    let (a, b, c) = (dir.join("a.mcap"), dir.join("b.mcap"), dir.join("c.mcap"));
    simulate(&a, &["--duration", "2", "--seed", "7"]);
    simulate(&b, &["--duration", "2", "--seed", "7"]);
    simulate(&c, &["--duration", "2", "--seed", "8"]);
    let (a, b, c) = (
        std::fs::read(a).unwrap(),
        std::fs::read(b).unwrap(),
        std::fs::read(c).unwrap(),
    );
    assert!(a == b, "same seed, different files");
    assert!(a != c, "another seed, same file");
}

/// Every `/imu` message from t = 0 on at 222 Hz, without a gap; returns the
/// last time.
fn contiguous_imu(path: &Path) -> (f64, Option<String>) {
    let (messages, damage) = log::read_messages(path).unwrap();
    let times: Vec<f64> = messages
        .iter()
        .filter(|m| m.topic == "/imu")
        .map(log::LogMessage::time_s)
        .collect();
    for (k, t) in times.iter().enumerate() {
        assert!(
            (t - k as f64 / 222.0).abs() < 1e-6,
            "gap at sample {k}: {t}"
        );
    }
    (times.last().copied().unwrap_or(-1.0), damage)
}

/// Starts an hour-long run writing `out` and returns once `bytes` are on disk.
fn long_run(out: &Path, bytes: u64) -> std::process::Child {
    let child = bin()
        .args([
            "simulate",
            "--duration",
            "3600",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while std::fs::metadata(out).map_or(0, |m| m.len()) < bytes {
        assert!(started.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

#[test]
fn a_killed_run_keeps_everything_up_to_its_last_flush() {
    let dir = scratch("killed");
    let out = dir.join("killed.mcap");
    let mut child = long_run(&out, 150_000);
    child.kill().unwrap();
    child.wait().unwrap();
    let (last, damage) = contiguous_imu(&out);
    assert!(damage.is_some(), "a killed run has no summary section");
    assert!(last >= 1.0, "only {last} s readable");
    // Flushes happen on whole simulated seconds: the readable part ends just
    // before one.
    let next_second = (last + 1e-6).ceil();
    assert!(next_second - last < 1.0 / 222.0 + 1e-6, "ends at {last}");
}

/// Sends `signal` (`-INT`, `-TERM`) to `child` as a shell's `kill` does.
fn send(signal: &str, child: &Child) {
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn ctrl_c_and_sigterm_finish_the_log_and_exit_130() {
    for signal in ["-INT", "-TERM"] {
        let dir = scratch(&format!("signal{signal}"));
        let out = dir.join("int.mcap");
        let child = long_run(&out, 100_000);
        send(signal, &child);
        let output = child.wait_with_output().unwrap();
        assert_eq!(
            output.status.code(),
            Some(130),
            "{signal}: {}",
            text(&output.stderr)
        );
        let stderr = text(&output.stderr);
        assert!(
            stderr.contains("interrupted") && stderr.lines().count() == 1,
            "{stderr}"
        );
        let info = log::inspect(&out).unwrap();
        assert!(info.damage.is_none(), "{signal}: {:?}", info.damage);
        assert!(info.metadata("summary").is_some());
        let (last, damage) = contiguous_imu(&out);
        assert!(damage.is_none() && last > 0.5);
    }
}

#[test]
fn the_log_never_overwrites_the_scenario() {
    let dir = scratch("overwrite");
    let scenario = dir.join("x.toml");
    let output = run(&["scenario", "--out", scenario.to_str().unwrap()]);
    assert!(output.status.success());
    let before = std::fs::read(&scenario).unwrap();
    // The same file, also through a relative part.
    let same = dir.join(".").join("x.toml");
    // Neither the log of `simulate` nor the samples of `plan`.
    for (command, out) in [
        ("simulate", &scenario),
        ("simulate", &same),
        ("plan", &scenario),
        ("sweep", &same),
    ] {
        let output = run(&[
            command,
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(output.status.code(), Some(2), "{command}");
        assert!(text(&output.stderr).contains("is the scenario file"));
        assert_eq!(std::fs::read(&scenario).unwrap(), before);
    }
}

fn bad_file(name: &str, body: &str) -> Output {
    let dir = scratch(name);
    let path = dir.join("bad.toml");
    std::fs::write(&path, body).unwrap();
    run(&[
        "simulate",
        path.to_str().unwrap(),
        "--out",
        dir.join("x.mcap").to_str().unwrap(),
    ])
}

#[test]
fn bad_scenario_files_exit_2_naming_the_field() {
    let waypoints = "[trajectory]\nwaypoints = [[0, 0, 1], [1, 0, 1]]\ndurations = [2.0]\n";
    let mass = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/prometheus.toml"),
    )
    .unwrap()
    .replace("[body]", "[vehicle.body]")
    .replace("[[rotor]]", "[[vehicle.rotor]]")
    .replace("[cart]", "[vehicle.cart]")
    .replace("mass = 1.45", "mass = -1.45");
    let cases = [
        (
            "unknown",
            format!("{waypoints}colour = \"red\"\n"),
            "colour",
            None,
        ),
        (
            "type",
            format!("{waypoints}seed = \"one\"\n"),
            "seed",
            Some(4),
        ),
        (
            "mass",
            format!("{waypoints}{mass}"),
            "`vehicle.body.mass`: must be positive",
            None,
        ),
        (
            "nan",
            waypoints.replace("[1, 0, 1]", "[1, nan, 1]"),
            "`trajectory.waypoints[1]`: must be finite",
            Some(2),
        ),
    ];
    for (name, body, needle, line) in cases {
        let output = bad_file(name, &body);
        let stderr = text(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(needle), "{name}: {stderr}");
        assert!(stderr.contains("bad.toml"), "{name}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{name}: {stderr}");
        if let Some(line) = line {
            assert!(stderr.contains(&format!("line {line}")), "{name}: {stderr}");
        }
        assert!(output.stdout.is_empty());
    }
    let mass_line = body_line(&format!("{waypoints}{mass}"), "mass = -1.45");
    let output = bad_file("mass-line", &format!("{waypoints}{mass}"));
    assert!(
        text(&output.stderr).contains(&format!("at line {mass_line}")),
        "{}",
        text(&output.stderr)
    );
    // Usage errors are exit code 2 too.
    assert_eq!(
        run(&["simulate", "--duration", "-1"]).status.code(),
        Some(2)
    );
    assert_eq!(run(&["fly"]).status.code(), Some(2));
}

fn body_line(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.starts_with(needle)).unwrap() + 1
}

#[test]
fn identify_recovers_what_the_summary_reported() {
    let dir = scratch("identify");
    let out = dir.join("f.mcap");
    let output = simulate(&out, &["--duration", "8", "--json"]);
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let output = run(&["identify", out.to_str().unwrap(), "--json"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let replayed: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let reported = summary["parameters"].as_object().unwrap();
    assert!(!reported.is_empty());
    for (name, p) in reported {
        let (a, sa) = (p["estimate"].as_f64().unwrap(), p["std"].as_f64().unwrap());
        let b = replayed[name]["estimate"].as_f64().unwrap();
        println!("{name}: flight {a} ± {sa}, replay {b}");
        assert!(
            (a - b).abs() <= 0.1 * sa + 1e-9 * a.abs(),
            "{name}: {a} vs {b} (σ {sa})"
        );
    }
    // `--commands issued` is the default (quadcart stamps a command when it
    // issues it); `held` takes every command one control tick early, so the
    // motors seem to answer late: a longer time constant.
    let issued = run(&[
        "identify",
        out.to_str().unwrap(),
        "--json",
        "--commands",
        "issued",
    ]);
    assert_eq!(issued.stdout, output.stdout);
    let held = run(&[
        "identify",
        out.to_str().unwrap(),
        "--json",
        "--commands",
        "held",
    ]);
    assert!(held.status.success(), "{}", text(&held.stderr));
    let held: serde_json::Value = serde_json::from_slice(&held.stdout).unwrap();
    let tau = |v: &serde_json::Value| v["motor_time_constant"]["estimate"].as_f64().unwrap();
    assert!(
        tau(&held) > tau(&replayed),
        "{} vs {}",
        tau(&held),
        tau(&replayed)
    );
    let bad = run(&["identify", out.to_str().unwrap(), "--commands", "late"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        text(&bad.stderr).contains("--commands"),
        "{}",
        text(&bad.stderr)
    );
}

#[test]
fn identify_reads_a_px4_log_and_says_what_it_cannot_identify() {
    let log = reference("px4_real_quad.ulg");
    let output = run(&["identify", log.to_str().unwrap()]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let report = text(&output.stdout);
    for needle in [
        "PX4 1.15.0-dev on CUBEPILOT_CUBEORANGE",
        "airborne window",
        "motor_time_constant",
        "not identifiable: the motor commands are logged at 9.9 Hz",
        "hover_thrust_estimate",
    ] {
        assert!(report.contains(needle), "{needle:?} not in\n{report}");
    }
    let json = run(&["identify", log.to_str().unwrap(), "--json"]);
    assert!(json.status.success(), "{}", text(&json.stderr));
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["max_thrust_over_mass"]["identifiable"], true);
    assert_eq!(v["motor_time_constant"]["identifiable"], false);
    // Within 10 % of the per-rotor hover balance of this log (10.05 m/s²,
    // `crates/px4/tests/reference.rs` computes it from the raw topics).
    let beta = v["max_thrust_over_mass"]["estimate"].as_f64().unwrap();
    assert!((beta / 10.05 - 1.0).abs() < 0.1, "{beta}");

    let dir = scratch("identify-px4");
    let bad = dir.join("not.ulg");
    std::fs::write(&bad, "not a log").unwrap();
    let output = run(&["identify", bad.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        text(&output.stderr).contains("not a readable ULog file"),
        "{}",
        text(&output.stderr)
    );
    one_line_naming(&output, "not.ulg");
    let output = run(&["identify", dir.join("missing.ulg").to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let output = run(&[
        "identify",
        log.to_str().unwrap(),
        "--vehicle",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn scenario_and_plan_and_inspect() {
    let dir = scratch("plan");
    let path = dir.join("default.toml");
    let output = run(&["scenario", "--out", path.to_str().unwrap()]);
    assert!(output.status.success());
    let printed = run(&["scenario"]);
    assert_eq!(std::fs::read(&path).unwrap(), printed.stdout);
    let csv = dir.join("samples.csv");
    let output = run(&[
        "plan",
        path.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    let stdout = text(&output.stdout);
    assert!(output.status.success(), "{}", text(&output.stderr));
    for needle in ["duration", "cost", "feasible", "corridor violation"] {
        assert!(stdout.contains(needle), "{stdout}");
    }
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert!(rows.starts_with("t,x,y,z,"));
    assert!(rows.lines().count() > 100);
    let out = dir.join("f.mcap");
    simulate(&out, &["--duration", "1"]);
    let output = run(&["inspect", out.to_str().unwrap()]);
    let stdout = text(&output.stdout);
    assert!(output.status.success());
    assert!(
        stdout.contains("/imu") && stdout.contains("quadcart.Imu"),
        "{stdout}"
    );
    let output = run(&["inspect", csv.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn a_flight_longer_than_an_hour_exits_2_naming_the_bound() {
    let dir = scratch("long");
    for duration in ["3601", "1e12", "1e300"] {
        let output = run(&[
            "simulate",
            "--duration",
            duration,
            "--out",
            dir.join("x.mcap").to_str().unwrap(),
        ]);
        assert_eq!(output.status.code(), Some(2), "{duration}");
        let stderr = text(&output.stderr);
        assert!(stderr.contains("more than the 3600 s"), "{stderr}");
    }
}

/// The stderr of `output`: one line, `error: ` and a message naming `name`.
fn one_line_naming(output: &Output, name: &str) -> String {
    let stderr = text(&output.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert!(stderr.contains(name), "{name} not in {stderr}");
    stderr
}

#[test]
fn an_out_that_cannot_be_created_exits_2_naming_it() {
    let dir = scratch("unwritable");
    let scenario = dir.join("s.toml");
    std::fs::write(&scenario, run(&["scenario"]).stdout).unwrap();
    let sweep = campaign(&dir, 0.5, "[sweep]\nruns = 1\n");
    let missing = dir.join("no-such-dir").join("x.out");
    // A directory where the file should go (what a read-only directory
    // gives too, but not to root).
    let directory = dir.join("a-directory");
    std::fs::create_dir(&directory).unwrap();
    for out in [&missing, &directory] {
        let out = out.to_str().unwrap();
        for args in [
            vec!["simulate", "--duration", "1", "--out", out],
            vec!["scenario", "--out", out],
            vec!["plan", scenario.to_str().unwrap(), "--out", out],
            vec!["sweep", sweep.to_str().unwrap(), "--out", out],
        ] {
            let output = run(&args);
            assert_eq!(output.status.code(), Some(2), "{args:?}");
            let stderr = one_line_naming(&output, out);
            assert!(
                stderr.starts_with("error: --out: ") && stderr.contains("cannot create"),
                "{stderr}"
            );
            assert!(
                output.stdout.is_empty(),
                "{args:?}: {}",
                text(&output.stdout)
            );
        }
    }
    assert!(!missing.parent().unwrap().exists());
}

/// The command with `args` under a file-size limit of `blocks` (`ulimit -f`),
/// with SIGXFSZ ignored so that a write past it fails with EFBIG.
#[cfg(target_os = "linux")]
fn run_with_file_limit(blocks: u32, args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_quadcart"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// A log that stops being writable mid-run.
#[cfg(target_os = "linux")]
#[test]
fn a_log_that_fails_mid_run_exits_1_naming_it() {
    let dir = scratch("efbig");
    let out = dir.join("x.mcap");
    let output = run_with_file_limit(
        100,
        &[
            "simulate",
            "--duration",
            "20",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(output.status.code(), Some(1), "{}", text(&output.stderr));
    let stderr = one_line_naming(&output, &format!("{}: ", out.display()));
    assert!(stderr.contains("File too large"), "{stderr}");
}

#[test]
fn identify_on_a_foreign_mcap_exits_2_naming_it() {
    let dir = scratch("foreign");
    let path = dir.join("foreign.mcap");
    let mut writer = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    let channel = writer
        .add_channel(0, "/chatter", "json", &Default::default())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    writer.write_to_known_channel(&header, b"{}").unwrap();
    writer.finish().unwrap();
    std::fs::write(&path, writer.into_inner().into_inner()).unwrap();
    // The file itself is a fine MCAP log.
    assert!(run(&["inspect", path.to_str().unwrap()]).status.success());
    let output = run(&["identify", path.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = one_line_naming(&output, "foreign.mcap: ");
    assert!(stderr.contains("no scenario metadata record"), "{stderr}");
}

#[test]
fn inspect_of_an_empty_or_cut_log_exits_2_naming_it() {
    let dir = scratch("inspect-damaged");
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let output = run(&["inspect", empty.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = one_line_naming(&output, "empty.mcap: ");
    assert!(stderr.contains("empty"), "{stderr}");
    assert!(output.stdout.is_empty());

    // The first half of a finished log: what is readable is shown, and the
    // command fails.
    let whole = dir.join("whole.mcap");
    simulate(&whole, &["--duration", "2"]);
    let bytes = std::fs::read(&whole).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let output = run(&["inspect", cut.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = one_line_naming(&output, "cut.mcap: ");
    assert!(stderr.contains("not an intact log"), "{stderr}");
    assert!(text(&output.stdout).contains("intact:   no"));
}

#[test]
fn usage_errors_are_one_line_and_exit_2() {
    let cases: [(&[&str], &str); 8] = [
        (&["fly"], "'fly'"),
        (&["simulate", "--bogus"], "'--bogus'"),
        (&["identify"], "<FILE>"),
        (&["sweep", "c.toml", "--runs", "0"], "'--runs <RUNS>'"),
        // A negative count is the flag's bad value, not "unexpected argument '-1'".
        (
            &["sweep", "c.toml", "--runs", "-1"],
            "'-1' for '--runs <RUNS>'",
        ),
        (
            &["sweep", "c.toml", "--workers", "-1"],
            "'-1' for '--workers <WORKERS>'",
        ),
        (&[], "a command is required"),
        (
            &["identify", "f.mcap", "--commands", "late"],
            "'late' for '--commands <COMMANDS>' [possible values: issued, held]",
        ),
    ];
    for (args, needle) in cases {
        let output = run(args);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        one_line_naming(&output, needle);
        assert!(output.stdout.is_empty(), "{args:?}");
    }
    // Help and the version are clap's, on stdout, exit 0.
    for (args, needle) in [
        (&["--help"][..], "Usage: quadcart <COMMAND>"),
        (&["simulate", "--help"], "--duration <DURATION>"),
        (&["--version"], "quadcart "),
    ] {
        let output = run(args);
        assert_eq!(output.status.code(), Some(0), "{args:?}");
        assert!(text(&output.stdout).contains(needle), "{args:?}");
        assert!(output.stderr.is_empty(), "{args:?}");
    }
}

#[test]
fn a_negative_duration_is_a_value_rejected_by_name() {
    let dir = scratch("negative");
    let out = dir.join("x.mcap");
    for args in [
        vec![
            "simulate",
            "--duration",
            "-1",
            "--out",
            out.to_str().unwrap(),
        ],
        vec!["simulate", "--duration=-1", "--out", out.to_str().unwrap()],
    ] {
        let output = run(&args);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        assert_eq!(
            text(&output.stderr),
            "error: --duration: must be positive, got -1\n"
        );
    }
    // `-inf` looks like a flag to a parser that only knows negative numbers.
    let output = run(&[
        "simulate",
        "--duration",
        "-inf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(
        text(&output.stderr),
        "error: --duration: must be positive, got -inf\n"
    );
    assert!(!out.exists());
}

#[test]
fn an_infeasible_plan_is_refused_unless_allowed() {
    // 4 m over 0.5 s and back: about 60 m/s², far beyond the Prometheus' rotors.
    let body =
        "[trajectory]\nwaypoints = [[0, 0, 1], [4, 0, 1], [0, 0, 1]]\ndurations = [0.5, 0.5]\n";
    let dir = scratch("infeasible");
    let path = dir.join("fast.toml");
    std::fs::write(&path, body).unwrap();
    let out = dir.join("fast.mcap");
    let args = [
        "simulate",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let refused = run(&args);
    assert_eq!(refused.status.code(), Some(2));
    let message = one_line_naming(&refused, "fast.toml");
    assert!(
        message.contains("cannot fly") && message.contains("--allow-infeasible"),
        "{message}"
    );
    assert!(!out.exists(), "nothing is written for a refused plan");
    // The plan command reports the same verdict.
    let report = text(&run(&["plan", path.to_str().unwrap()]).stdout);
    assert!(report.contains("feasible              NO"), "{report}");
    // Allowed: one warning line, then the flight, and its log.
    let flown = run(&[&args[..], &["--allow-infeasible", "--json"]].concat());
    assert!(flown.status.success(), "{}", text(&flown.stderr));
    let warning = text(&flown.stderr);
    assert!(
        warning.starts_with("warning: ") && warning.contains("cannot fly"),
        "{warning}"
    );
    assert!(log::inspect(&out).unwrap().damage.is_none());
}

/// The default mission cut to `duration` s with `sweep` (its `[sweep]`
/// section), written to `campaign.toml` in `dir`.
fn campaign(dir: &Path, duration: f64, sweep: &str) -> PathBuf {
    let path = dir.join("campaign.toml");
    std::fs::write(
        &path,
        format!("duration = {duration}\n{DEFAULT_SCENARIO}\n{sweep}"),
    )
    .unwrap();
    path
}

/// Twenty runs, the controller's mass and the cart's rate drawn.
const CAMPAIGN: &str = r#"
[sweep]
runs = 20
seed = 7
[sweep.perturb]
"controller.model_error.mass" = { uniform = [0.8, 1.2] }
"cart.rate" = { choice = [0.0, 1.5, 3.0] }
"#;

/// `quadcart sweep campaign --out out` with `extra`.
fn sweep(campaign: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "sweep",
        campaign.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// A sweep's CSV, its fields as text.
struct Csv {
    header: Vec<String>,
    /// Each line's fields, the error text (the one field that may be
    /// quoted) last, unquoted.
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn read(path: &Path) -> Self {
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap()
            .split(',')
            .map(str::to_owned)
            .collect();
        let rows = lines
            .map(|line| {
                let mut fields: Vec<String> =
                    line.splitn(header.len(), ',').map(str::to_owned).collect();
                assert_eq!(fields.len(), header.len(), "{line}");
                let error = fields.pop().unwrap();
                fields.push(match error.strip_prefix('"') {
                    Some(quoted) => quoted.strip_suffix('"').unwrap().replace("\"\"", "\""),
                    None => error,
                });
                fields
            })
            .collect();
        Self { header, rows }
    }

    fn column(&self, name: &str) -> Vec<&str> {
        let k = self.header.iter().position(|c| c == name).unwrap();
        self.rows.iter().map(|r| r[k].as_str()).collect()
    }

    fn numbers(&self, name: &str) -> Vec<f64> {
        self.column(name)
            .iter()
            .map(|x| x.parse().unwrap())
            .collect()
    }
}

#[test]
fn a_sweep_writes_a_line_per_run_the_same_on_any_number_of_workers() {
    let dir = scratch("sweep");
    let path = campaign(&dir, 0.5, CAMPAIGN);
    let (one, two) = (dir.join("one.csv"), dir.join("two.csv"));
    let output = sweep(&path, &one, &["--workers", "1"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("20 runs, 0 failed")
            && stdout.contains(&format!("table: {}", one.display())),
        "{stdout}"
    );
    let table = Csv::read(&one);
    assert_eq!(
        table.header[..4],
        ["index", "seed", "cart.rate", "controller.model_error.mass"]
    );
    assert_eq!(table.header[4..4 + METRICS.len()], METRICS);
    assert_eq!(table.header.last().unwrap(), "error");
    assert_eq!(table.rows.len(), 20);
    let indices: Vec<String> = (0..20).map(|i| i.to_string()).collect();
    assert_eq!(table.column("index"), indices);
    assert!(table.column("error").iter().all(|e| e.is_empty()));
    let mass = table.numbers("controller.model_error.mass");
    assert!(mass.iter().all(|m| (0.8..1.2).contains(m)), "{mass:?}");
    let rate = table.numbers("cart.rate");
    assert!(rate.iter().all(|r| [0.0, 1.5, 3.0].contains(r)), "{rate:?}");
    assert!(
        table
            .numbers("tracking_rmse_m")
            .iter()
            .all(|x| x.is_finite())
    );

    // Two workers, and JSON on stdout: the same table, byte for byte.
    let output = sweep(&path, &two, &["--workers", "2", "--json"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(
        std::fs::read(&one).unwrap() == std::fs::read(&two).unwrap(),
        "1 and 2 workers differ"
    );
    let v: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!((&v["runs"], &v["failed"]), (&20.into(), &0.into()), "{v}");
    assert_eq!(v["interrupted"], false);
    assert_eq!(v["out"], two.to_str().unwrap());
    assert_eq!(
        (&v["campaign"]["runs"], &v["campaign"]["seed"]),
        (&20.into(), &7.into())
    );
    let perturbed: Vec<&String> = v["campaign"]["perturb"]
        .as_object()
        .unwrap()
        .keys()
        .collect();
    assert_eq!(perturbed, ["cart.rate", "controller.model_error.mass"]);
    let metrics: Vec<&str> = v["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["metric"].as_str().unwrap())
        .collect();
    assert_eq!(metrics, METRICS);
    let rmse = table.numbers("tracking_rmse_m");
    assert_eq!(
        v["metrics"][0]["max"].as_f64().unwrap(),
        rmse.iter().copied().fold(f64::MIN, f64::max)
    );

    // `--runs 5`, into the default `sweep.csv`: the first five runs.
    let output = bin()
        .args(["sweep", path.to_str().unwrap(), "--runs", "5"])
        .current_dir(&dir)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", text(&output.stderr));
    let five = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let all = std::fs::read_to_string(&one).unwrap();
    assert_eq!(
        five.lines().collect::<Vec<_>>(),
        all.lines().take(6).collect::<Vec<_>>()
    );
}

#[test]
fn a_bad_campaign_exits_2_naming_it_before_anything_runs() {
    let dir = scratch("sweep-bad");
    let out = dir.join("x.csv");
    let cases = [
        (
            CAMPAIGN.replace("model_error.mass\"", "model_error.masss\""),
            "`controller.model_error.masss`: unknown field `masss`",
        ),
        (
            CAMPAIGN.replace("[0.8, 1.2]", "[1.2, 0.8]"),
            "`sweep.perturb.\"controller.model_error.mass\"`: uniform needs low ≤ high",
        ),
        (
            CAMPAIGN.replace("{ uniform", "{ gaussian"),
            "unknown variant `gaussian`",
        ),
        // Shown in short, not as the 301 digits of 1e300.
        (
            CAMPAIGN.replace("[0.8, 1.2]", "[1e300, 1.2]"),
            "uniform needs low ≤ high, got [1e300, 1.2]",
        ),
        (
            CAMPAIGN.replace("runs = 20", "runs = 0"),
            "`sweep.runs`: must be 1 to",
        ),
        (
            String::new(),
            "`sweep`: the scenario has no [sweep] section",
        ),
    ];
    for (sweep_section, needle) in cases {
        let path = campaign(&dir, 0.5, &sweep_section);
        let output = sweep(&path, &out, &[]);
        assert_eq!(output.status.code(), Some(2), "{needle}");
        let stderr = one_line_naming(&output, "campaign.toml: ");
        assert!(stderr.contains(needle), "{needle} not in {stderr}");
        assert!(output.stdout.is_empty(), "{}", text(&output.stdout));
        assert!(!out.exists(), "{needle}: the table was created");
    }
}

#[test]
fn runs_that_a_draw_makes_invalid_hold_their_error() {
    let dir = scratch("sweep-invalid");
    let path = campaign(&dir, 0.3, &CAMPAIGN.replace("[0.8, 1.2]", "[-1, 1.5]"));
    let out = dir.join("x.csv");
    let output = sweep(&path, &out, &[]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let table = Csv::read(&out);
    assert_eq!(table.rows.len(), 20);
    let mass = table.numbers("controller.model_error.mass");
    let (rmse, errors) = (table.column("tracking_rmse_m"), table.column("error"));
    for r in 0..20 {
        if mass[r] < 0.001 {
            assert!(
                errors[r].starts_with("`controller.model_error.mass`: must be a factor"),
                "run {r}: {}",
                errors[r]
            );
            assert_eq!(rmse[r], "", "run {r}");
        } else {
            assert_eq!(errors[r], "", "run {r}");
            assert!(rmse[r].parse::<f64>().unwrap().is_finite(), "run {r}");
        }
    }
    let failed = mass.iter().filter(|m| **m < 0.001).count();
    assert!(failed > 0 && failed < 20, "{mass:?}");
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains(&format!("20 runs, {failed} failed")),
        "{stdout}"
    );
}

#[test]
fn ctrl_c_writes_the_runs_done_and_exits_130() {
    let dir = scratch("sweep-int");
    let path = campaign(&dir, 2.0, "[sweep]\nruns = 2000\n");
    let out = dir.join("x.csv");
    let child = bin()
        .args([
            "sweep",
            path.to_str().unwrap(),
            "--workers",
            "1",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    send("-INT", &child);
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(130), "{}", text(&output.stderr));
    let table = Csv::read(&out);
    let k = table.rows.len();
    assert!(0 < k && k < 2000, "{k} runs");
    let indices: Vec<String> = (0..k).map(|i| i.to_string()).collect();
    assert_eq!(table.column("index"), indices);
    assert!(table.column("error").iter().all(|e| e.is_empty()));
    let stderr = one_line_naming(&output, &out.display().to_string());
    assert!(
        stderr.contains(&format!("interrupted: {k} of 2000 runs written to")),
        "{stderr}"
    );
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("(interrupted)") && stdout.contains(&format!("{k} runs, 0 failed")),
        "{stdout}"
    );
}

/// A table that cannot be written: exit 1 naming it, its description still
/// on stdout.
#[cfg(target_os = "linux")]
#[test]
fn a_table_that_cannot_be_written_exits_1_naming_it() {
    let dir = scratch("sweep-efbig");
    let path = campaign(&dir, 0.3, &CAMPAIGN.replace("runs = 20", "runs = 5"));
    let out = dir.join("x.csv");
    let output = run_with_file_limit(
        2,
        &[
            "sweep",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(output.status.code(), Some(1), "{}", text(&output.stderr));
    let stderr = one_line_naming(&output, &format!("{}: cannot write: ", out.display()));
    assert!(stderr.contains("File too large"), "{stderr}");
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("5 runs, 0 failed") && !stdout.contains("table:"),
        "{stdout}"
    );
}

//! Monte-Carlo campaigns (`quadcart_sim::sweep`): the determinism rule, each
//! distribution against its moments, and bad campaigns.

use std::sync::atomic::AtomicBool;

use quadcart_sim::Scenario;
use quadcart_sim::sweep::{Campaign, SweepSpec, Table, default_limits};

/// The default mission cut to `duration` seconds, with `sweep` (TOML).
fn campaign(duration: f64, sweep: &str) -> Result<Campaign, quadcart_sim::SimError> {
    let text = format!("{}\n{sweep}", quadcart_sim::scenario::DEFAULT_SCENARIO);
    let mut scenario = Scenario::from_toml_str(&text, "<test>")?;
    scenario.duration = Some(duration);
    Campaign::new(&scenario, None)
}

const PERTURBED: &str = r#"
[sweep]
runs = 200
seed = 7
[sweep.perturb]
"controller.model_error.mass" = { uniform = [0.8, 1.2] }
"controller.model_error.centre_of_mass" = { normal = [[0, 0, 0], [0.005, 0.005, 0.0]] }
"imu.gyro_noise_density" = { uniform = [1e-4, 5e-4] }
"estimator.initial_scale.motor_time_constant" = { log_uniform = [0.5, 2.0] }
"cart.rate" = { choice = [0.0, 1.57, 3.14] }
"#;

fn bits(table: &Table) -> (Vec<Vec<u64>>, Vec<String>) {
    let values = table
        .values
        .iter()
        .map(|c| c.iter().map(|x| x.to_bits()).collect())
        .collect();
    (values, table.errors.clone())
}

#[test]
fn a_run_depends_on_the_seed_and_its_index_alone() {
    let c = campaign(0.3, PERTURBED).unwrap();
    let all: Vec<usize> = (0..c.runs()).collect();
    let stop = AtomicBool::new(false);
    let one = Table::new(&c, &c.run(&all, 1, &stop, |_| {}));
    let two = Table::new(&c, &c.run(&all, 2, &stop, |_| {}));
    // In reverse order, in two halves, on three threads.
    let reversed: Vec<usize> = all.iter().rev().copied().collect();
    let mut halves = c.run(&reversed[..80], 3, &stop, |_| {});
    halves.extend(c.run(&reversed[80..], 3, &stop, |_| {}));
    let shuffled = Table::new(&c, &halves);
    assert_eq!(one.len(), 200);
    assert!(bits(&one) == bits(&two), "1 and 2 workers differ");
    assert!(bits(&one) == bits(&shuffled), "another order differs");
    // Every run flew, and the draws differ between runs.
    assert!(one.errors.iter().all(String::is_empty), "{:?}", one.errors);
    let mass = one.column("controller.model_error.mass").unwrap();
    assert!(mass.iter().all(|m| (0.8..1.2).contains(m)));
    assert!(mass[0] != mass[1]);
    let seeds = one.column("seed").unwrap();
    assert!(seeds[0] != seeds[1]);
    // Another campaign seed, other draws.
    let other = campaign(0.3, &PERTURBED.replace("seed = 7", "seed = 8")).unwrap();
    let (s, ..) = other.scenario(0).unwrap();
    let (t, ..) = c.scenario(0).unwrap();
    assert!(s.controller.model_error.mass != t.controller.model_error.mass);
}

#[test]
fn the_columns_name_every_draw_metric_and_parameter() {
    let c = campaign(0.3, PERTURBED).unwrap();
    assert_eq!(
        c.drawn_columns(),
        [
            "cart.rate",
            "controller.model_error.centre_of_mass[0]",
            "controller.model_error.centre_of_mass[1]",
            "controller.model_error.centre_of_mass[2]",
            "controller.model_error.mass",
            "estimator.initial_scale.motor_time_constant",
            "imu.gyro_noise_density",
        ]
    );
    let table = Table::new(&c, &c.run(&[3], 1, &AtomicBool::new(false), |_| {}));
    for column in [
        "index",
        "tracking_rmse_m",
        "saturation_s",
        "cog_offset_x.estimate",
    ] {
        assert!(table.column(column).is_some(), "{column}");
    }
    // The drawn values are the run's scenario's.
    let (scenario, seed, drawn) = c.scenario(3).unwrap();
    assert_eq!(scenario.seed, seed);
    assert_eq!(table.column("seed").unwrap()[0], seed as f64);
    assert_eq!(scenario.controller.model_error.centre_of_mass[2], 0.0);
    assert_eq!(drawn[4], scenario.controller.model_error.mass);
    assert_eq!(
        drawn[5],
        scenario.estimator.initial_scale["motor_time_constant"]
    );
}

/// Mean and variance of a column of `n` draws.
fn moments(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var)
}

#[test]
fn each_distribution_has_its_moments_over_ten_thousand_draws() {
    let c = campaign(
        0.3,
        r#"
[sweep]
runs = 10000
seed = 11
[sweep.perturb]
"controller.model_error.mass" = { uniform = [0.8, 1.2] }
"controller.model_error.centre_of_mass" = { normal = [[0.01, -0.02, 0], [0.005, 0.002, 0.0]] }
"estimator.initial_scale.motor_time_constant" = { log_uniform = [0.5, 2.0] }
"cart.rate" = { choice = [0.0, 1.5, 3.0] }
"#,
    )
    .unwrap();
    let n = 10_000;
    let draws: Vec<Vec<f64>> = (0..n).map(|i| c.scenario(i).unwrap().2).collect();
    let column = |k: usize| draws.iter().map(|d| d[k]).collect::<Vec<_>>();
    let nf = n as f64;
    // Uniform on [0.8, 1.2]: mean 1, variance 0.4² / 12; 5σ bounds.
    let (mean, var) = moments(&column(4));
    let var_u = 0.16 / 12.0;
    assert!((mean - 1.0).abs() < 5.0 * (var_u / nf).sqrt(), "{mean}");
    // The variance of a uniform's sample variance: (μ₄ − σ⁴) / n, μ₄ = 1.8σ⁴.
    assert!(
        (var - var_u).abs() < 5.0 * (0.8 * var_u * var_u / nf).sqrt(),
        "{var}"
    );
    // Normal, element-wise: a zero std gives the mean exactly.
    for (k, mu, sigma) in [(1, 0.01, 0.005), (2, -0.02, 0.002)] {
        let (mean, var) = moments(&column(k));
        assert!((mean - mu).abs() < 5.0 * sigma / nf.sqrt(), "{k}: {mean}");
        let s2 = sigma * sigma;
        assert!(
            (var - s2).abs() < 5.0 * s2 * (2.0 / nf).sqrt(),
            "{k}: {var}"
        );
    }
    assert!(column(3).iter().all(|x| *x == 0.0));
    // Log-uniform on [0.5, 2]: its log uniform on [ln 0.5, ln 2].
    let logs: Vec<f64> = column(5).iter().map(|x| x.ln()).collect();
    assert!(logs.iter().all(|l| (0.5f64.ln()..2f64.ln()).contains(l)));
    let (mean, var) = moments(&logs);
    let width = 4f64.ln();
    let var_l = width * width / 12.0;
    assert!(mean.abs() < 5.0 * (var_l / nf).sqrt(), "{mean}");
    assert!((var - var_l).abs() < 5.0 * (0.8 * var_l * var_l / nf).sqrt());
    // Choice: each value a third of the time (binomial 5σ).
    for value in [0.0, 1.5, 3.0] {
        let count = column(0).iter().filter(|x| **x == value).count() as f64;
        let p = 1.0 / 3.0;
        assert!(
            (count / nf - p).abs() < 5.0 * (p * (1.0 - p) / nf).sqrt(),
            "{value}: {count}"
        );
    }
    assert_eq!(
        column(0)
            .iter()
            .filter(|x| ![0.0, 1.5, 3.0].contains(*x))
            .count(),
        0
    );
}

/// The error of a campaign with this one perturbation.
fn error_of(perturbation: &str) -> String {
    let sweep = format!("[sweep]\nruns = 3\n[sweep.perturb]\n{perturbation}\n");
    campaign(0.3, &sweep).unwrap_err().to_string()
}

#[test]
fn a_bad_path_or_distribution_is_refused_before_anything_runs() {
    for (perturbation, expected) in [
        (
            r#""controller.model_error.masss" = { uniform = [0.8, 1.2] }"#,
            "masss",
        ),
        (
            r#""controler.model_error.mass" = { uniform = [0.8, 1.2] }"#,
            "controler",
        ),
        (r#""name" = { uniform = [0.8, 1.2] }"#, "is a string"),
        (
            r#""trajectory.waypoints[40]" = { uniform = [0.0, 1.0] }"#,
            "is not in the scenario",
        ),
        (
            r#""controller.model_error.mass" = { uniform = [1.2, 0.8] }"#,
            "low ≤ high",
        ),
        (
            r#""controller.model_error.mass" = { log_uniform = [0.0, 2.0] }"#,
            "0 < low",
        ),
        (
            r#""controller.model_error.mass" = { normal = [1.0, -0.1] }"#,
            "negative",
        ),
        (
            r#""controller.model_error.mass" = { choice = [] }"#,
            "at least one",
        ),
        (
            r#""controller.model_error.centre_of_mass" = { normal = [[0, 0], [1, 1]] }"#,
            "2 elements",
        ),
        (
            r#""controller.model_error.mass" = { uniform = [[0.8, 0.9], [1, 1]] }"#,
            "scalar field",
        ),
        (
            r#""trajectory.corridor_samples" = { uniform = [5, 10] }"#,
            "integer field",
        ),
        (
            r#""controller.model_error.mass" = { gaussian = [1.0, 0.1] }"#,
            "gaussian",
        ),
    ] {
        let error = error_of(perturbation);
        assert!(error.contains(expected), "{perturbation}: {error}");
    }
    // The path is named.
    for path in ["name", "controller.model_error.masss"] {
        let error = error_of(&format!("\"{path}\" = {{ uniform = [0.8, 1.2] }}"));
        assert!(
            error.contains(&format!("sweep.perturb.\"{path}\"")),
            "{error}"
        );
    }
    let zero = campaign(0.3, "[sweep]\nruns = 0\n")
        .unwrap_err()
        .to_string();
    assert!(zero.contains("sweep.runs"), "{zero}");
}

#[test]
fn a_distribution_error_shows_its_numbers_in_short() {
    // 1e300 in full is 301 digits; the messages show six significant ones.
    for (perturbation, expected) in [
        (
            r#""controller.model_error.mass" = { uniform = [1e300, 1.0] }"#,
            "uniform needs low ≤ high, got [1e300, 1]",
        ),
        (
            r#""controller.model_error.mass" = { normal = [1.0, -1e300] }"#,
            "normal needs std ≥ 0 (not negative), got [1, -1e300]",
        ),
        (
            r#""controller.model_error.mass" = { log_uniform = [1e-300, 1e-301] }"#,
            "log_uniform needs 0 < low ≤ high, got [1e-300, 1e-301]",
        ),
        (
            r#""trajectory.corridor_samples" = { choice = [1.5] }"#,
            "every choice must be a whole number, got 1.5",
        ),
    ] {
        let error = error_of(perturbation);
        assert!(error.ends_with(expected), "{perturbation}: {error}");
    }
}

#[test]
fn the_description_shows_a_limit_in_short() {
    let c = campaign(0.3, "[sweep]\nruns = 1\n").unwrap();
    let rows = c.run(&[0], 1, &AtomicBool::new(false), |_| {});
    let limits = [quadcart_sim::sweep::Limit {
        metric: "tracking_max_m".to_owned(),
        above: 1e300,
    }];
    let text = Table::new(&c, &rows).describe(&limits).to_text();
    assert!(
        text.contains("past tracking_max_m > 1e300: 0.0 % of runs"),
        "{text}"
    );
    // The default limits read as they are written.
    let text = Table::new(&c, &rows).describe(&default_limits()).to_text();
    assert!(text.contains("past tracking_max_m > 0.1: "), "{text}");
    assert!(
        text.contains("past attitude_error_max_deg > 10: "),
        "{text}"
    );
}

#[test]
fn a_draw_that_makes_the_vehicle_invalid_is_that_runs_error() {
    let c = campaign(
        0.3,
        r#"
[sweep]
runs = 40
seed = 3
[sweep.perturb]
"controller.model_error.mass" = { uniform = [-1.0, 1.5] }
"trajectory.corridor_samples" = { choice = [4, 10] }
"#,
    )
    .unwrap();
    let all: Vec<usize> = (0..40).collect();
    let mut seen = 0;
    let table = Table::new(&c, &c.run(&all, 2, &AtomicBool::new(false), |_| seen += 1));
    assert_eq!((seen, table.len()), (40, 40));
    let mass = table.column("controller.model_error.mass").unwrap();
    let rmse = table.column("tracking_rmse_m").unwrap();
    for r in 0..40 {
        if mass[r] <= 0.0 {
            assert!(
                table.errors[r].contains("controller.model_error.mass"),
                "{}",
                table.errors[r]
            );
            assert!(rmse[r].is_nan());
        } else {
            assert_eq!(table.errors[r], "", "run {r}");
            assert!(rmse[r].is_finite());
        }
    }
    assert!(mass.iter().any(|m| *m <= 0.0) && mass.iter().any(|m| *m > 0.0));
    let description = table.describe(&default_limits());
    assert_eq!(description.runs, 40);
    assert_eq!(
        description.failed,
        mass.iter().filter(|m| **m <= 0.0).count()
    );
    // A failed run counts as past every limit.
    for past in &description.past {
        assert!(past.share >= description.failed_share);
    }
    // The CSV holds a header and a line per run, the error texts quoted.
    let mut csv = Vec::new();
    table.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let mut reader = csv_lines(&text);
    assert_eq!(reader.len(), 41);
    assert!(reader.remove(0).ends_with(",error"));
}

/// The CSV's records (a quoted field may hold commas, not newlines here).
fn csv_lines(text: &str) -> Vec<String> {
    text.lines().map(str::to_owned).collect()
}

#[test]
fn stopping_returns_the_runs_finished_so_far() {
    let c = campaign(0.3, PERTURBED).unwrap();
    let stop = AtomicBool::new(false);
    let all: Vec<usize> = (0..200).collect();
    let rows = c.run(&all, 2, &stop, |row| {
        if row.index >= 10 {
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    });
    assert!(rows.len() < 200 && rows.len() >= 11, "{}", rows.len());
    assert!(rows.windows(2).all(|w| w[0].index < w[1].index));
}

#[test]
fn a_scenario_without_a_sweep_section_is_named() {
    let scenario = Scenario::default_mission().unwrap();
    let error = Campaign::new(&scenario, None).unwrap_err().to_string();
    assert!(error.contains("sweep"), "{error}");
    let spec: SweepSpec = toml::from_str("runs = 2").unwrap();
    assert_eq!(
        Campaign::with_spec(&scenario, spec, None).unwrap().runs(),
        2
    );
}

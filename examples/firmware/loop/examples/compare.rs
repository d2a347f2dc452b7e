//! Compares two runs' `command` and `estimate` lines (the firmware's output
//! format): the worst command difference, and the worst estimate difference
//! in standard deviations of the reference run, against the bounds given.
//!
//! ```sh
//! compare <reference.txt> <run.txt> <max command difference> <max estimate difference in σ>
//! ```
//!
//! A bound given as `-` is reported, not checked.
//!
//! Values are bits in hex, `f64` (16 digits) or `f32` (8 digits); the
//! comparison is in `f64`. It fails on different numbers of lines or
//! parameters, on a bound exceeded, and on a non-finite value.

use std::collections::BTreeMap;
use std::process::ExitCode;

/// The commands and the `(value, std)` of each estimate of a run.
#[derive(Default)]
struct Run {
    commands: Vec<[f64; 4]>,
    estimates: BTreeMap<String, (f64, f64)>,
}

fn number(hex: &str) -> Result<f64, String> {
    let bits = u64::from_str_radix(hex, 16).map_err(|e| format!("{hex}: {e}"))?;
    match hex.len() {
        16 => Ok(f64::from_bits(bits)),
        8 => Ok(f64::from(f32::from_bits(
            u32::try_from(bits).map_err(|e| e.to_string())?,
        ))),
        _ => Err(format!("{hex}: neither 8 nor 16 hex digits")),
    }
}

fn read(path: &str) -> Result<Run, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut run = Run::default();
    for line in text.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["command", _, u @ ..] if u.len() == 4 => {
                let mut c = [0.0; 4];
                for (c, u) in c.iter_mut().zip(u) {
                    *c = number(u)?;
                }
                run.commands.push(c);
            }
            ["estimate", name, value, std] => {
                run.estimates
                    .insert((*name).to_owned(), (number(value)?, number(std)?));
            }
            _ => {}
        }
    }
    Ok(run)
}

fn compare(args: &[String]) -> Result<String, String> {
    let [reference, run, command_bound, sigma_bound] = args else {
        return Err(
            "usage: compare <reference.txt> <run.txt> <max command difference> \
                    <max estimate difference in σ>"
                .into(),
        );
    };
    let bound = |s: &str| match s {
        "-" => Ok(f64::INFINITY),
        _ => s.parse::<f64>().map_err(|e| format!("{s}: {e}")),
    };
    let shown = |b: f64| {
        if b.is_finite() {
            format!("{b:e}")
        } else {
            "none (reported)".into()
        }
    };
    let (command_bound, sigma_bound) = (bound(command_bound)?, bound(sigma_bound)?);
    let (a, b) = (read(reference)?, read(run)?);
    if a.commands.is_empty() || a.commands.len() != b.commands.len() {
        return Err(format!(
            "{} commands in the reference, {} in the run",
            a.commands.len(),
            b.commands.len()
        ));
    }
    if a.estimates.len() != 8 || a.estimates.keys().ne(b.estimates.keys()) {
        return Err("the runs do not estimate the same eight parameters".into());
    }
    let mut worst = (0.0_f64, 0);
    for (k, (x, y)) in a.commands.iter().zip(&b.commands).enumerate() {
        for (x, y) in x.iter().zip(y) {
            let d = (x - y).abs();
            if !d.is_finite() {
                return Err(format!("command {k}: not finite ({x} against {y})"));
            }
            if d > worst.0 {
                worst = (d, k);
            }
        }
    }
    let mut report = format!(
        "worst command difference {:e} (tick {}), bound {}\n",
        worst.0,
        worst.1,
        shown(command_bound)
    );
    let mut failed = worst.0 > command_bound;
    for (name, (value, std)) in &a.estimates {
        let (other, _) = b.estimates[name];
        let sigmas = (value - other).abs() / std;
        if !sigmas.is_finite() || sigmas > sigma_bound {
            failed = true;
        }
        report += &format!("{name}: {value:e} against {other:e}, {sigmas:.3e} σ\n");
    }
    report += &format!("estimates bound {}\n", shown(sigma_bound) + " σ");
    if failed {
        Err(format!("{report}a bound is exceeded"))
    } else {
        Ok(report)
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match compare(&args) {
        Ok(report) => {
            print!("{report}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}

//! `quadcart sweep`: a Monte-Carlo campaign ([`quadcart_sim::sweep`]) from
//! a scenario's `[sweep]` section, flown on worker threads with a progress
//! bar, its table written as CSV and described on stdout.
//!
//! The campaign is checked whole before anything runs or the CSV is created:
//! the base scenario as `quadcart simulate` checks it (its vehicle resolved,
//! its trajectory planned), then every perturbed path and distribution. A
//! signal stops starting runs; the runs in flight finish, and the table of
//! the runs done is written and described before the exit with 130.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::builder::RangedU64ValueParser;
use indicatif::ProgressState;
use quadcart_sim::Simulation;
use quadcart_sim::sweep::{Campaign, Description, MAX_RUNS, Row, SweepSpec, Table, default_limits};

use crate::{Failure, Source, bar_style, create, progress_bar, same_file};

/// The most worker threads `--workers` may ask for: far more than the cores
/// of any machine that flies campaigns, few enough that spawning them cannot
/// exhaust the process' threads.
const MAX_WORKERS: u64 = 1024;

/// The parser of `--runs`: 1 to [`MAX_RUNS`].
pub fn runs_parser() -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::new().range(1..=MAX_RUNS as u64)
}

/// The parser of `--workers`: 0 (one per core) to [`MAX_WORKERS`].
pub fn workers_parser() -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::new().range(0..=MAX_WORKERS)
}

/// `quadcart sweep`: flies the campaign of `path` (`runs` overriding its
/// section's) on `workers` threads and writes its table to `out`.
pub fn sweep(
    path: &Path,
    runs: Option<usize>,
    workers: usize,
    out: &Path,
    json: bool,
) -> Result<(), Failure> {
    if same_file(path, out) {
        return Err(Failure::input(format!(
            "--out: {} is the scenario file; refusing to overwrite it with the table",
            out.display()
        )));
    }
    let campaign = load(path, runs)?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    // As `simulate`: SIGINT, SIGTERM and SIGHUP stop the campaign cleanly;
    // failing to install the handler only loses the clean stop.
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    let file = create(out)?;
    let rows = fly(&campaign, workers, &stop);
    let table = Table::new(&campaign, &rows);
    let written = write(&table, out, &file);
    let description = table.describe(&default_limits());
    let interrupted = table.len() < campaign.runs();
    let report = Report {
        path,
        campaign: &campaign,
        description: &description,
        out: written.is_ok().then_some(out),
        interrupted,
    };
    if json {
        println!("{}", report.json()?);
    } else {
        print!("{}", report.text());
    }
    written?;
    if interrupted {
        return Err(Failure::interrupted(format!(
            "interrupted: {} of {} runs written to {}",
            table.len(),
            campaign.runs(),
            out.display()
        )));
    }
    Ok(())
}

/// The campaign of the scenario file `path`, checked as `simulate` checks a
/// scenario; `runs` overrides its section's.
fn load(path: &Path, runs: Option<usize>) -> Result<Campaign, Failure> {
    let source = Source::read(Some(path))?;
    let scenario = &source.scenario;
    let base = path.parent();
    Simulation::with_base_dir(scenario, base).map_err(|e| source.invalid(&e))?;
    match (runs, &scenario.sweep) {
        (Some(runs), Some(spec)) => {
            let spec = SweepSpec {
                runs,
                ..spec.clone()
            };
            Campaign::with_spec(scenario, spec, base)
        }
        // The section's own runs, or the error of a scenario without one.
        _ => Campaign::new(scenario, base),
    }
    .map_err(|e| match e.field() {
        // A draw's error about the scenario field it addresses (an unknown
        // key): that field's line is not where the file names the path.
        Some(field) if !field.starts_with("sweep") => {
            Failure::input(format!("{}: {e}", source.origin))
        }
        _ => source.invalid(&e),
    })
}

/// Every run of `campaign` on `workers` threads until `stop` is set, with a
/// progress bar of the runs done, their rate and the failed ones.
fn fly(campaign: &Campaign, workers: usize, stop: &AtomicBool) -> Vec<Row> {
    let style = bar_style(
        "{spinner} sweeping [{wide_bar}] {pos}/{len} runs, {rate}, {msg} {elapsed_precise} (eta {eta})",
    )
    .with_key("rate", |state: &ProgressState, w: &mut dyn std::fmt::Write| {
        let _ = write!(w, "{:.1} runs/s", state.per_sec());
    });
    let bar = progress_bar(style);
    if let Some(bar) = &bar {
        bar.set_length(campaign.runs() as u64);
        bar.set_message("0 failed");
    }
    let indices: Vec<usize> = (0..campaign.runs()).collect();
    let mut failed = 0usize;
    let rows = campaign.run(&indices, workers, stop, |row| {
        failed += usize::from(row.outcome.is_err());
        if let Some(bar) = &bar {
            bar.set_message(format!("{failed} failed"));
            bar.inc(1);
        }
    });
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    rows
}

/// Writes `table` as CSV into `file`, created at `out`.
fn write(table: &Table, out: &Path, file: &File) -> Result<(), Failure> {
    table
        .write_csv(file)
        .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", out.display())))
}

/// What the command prints: the campaign, its description, the table's file.
struct Report<'a> {
    /// The scenario file.
    path: &'a Path,
    campaign: &'a Campaign,
    description: &'a Description,
    /// The CSV, `None` when it could not be written.
    out: Option<&'a Path>,
    /// Whether a signal stopped the campaign before its last run.
    interrupted: bool,
}

impl Report<'_> {
    /// The report as JSON: `campaign` (its `runs`, `seed` and `perturb`,
    /// as in the `[sweep]` section), `out` (null when the CSV could not be
    /// written), `interrupted`, and the description's fields.
    fn json(&self) -> Result<String, Failure> {
        let error = |e: serde_json::Error| {
            Failure::runtime(format!(
                "{}: writing the description: {e}",
                self.path.display()
            ))
        };
        let mut value = serde_json::to_value(self.description).map_err(error)?;
        if let Some(fields) = value.as_object_mut() {
            let spec = serde_json::to_value(self.campaign.spec()).map_err(error)?;
            fields.insert("campaign".to_owned(), spec);
            let out = self.out.map(|p| p.display().to_string());
            fields.insert("out".to_owned(), out.into());
            fields.insert("interrupted".to_owned(), self.interrupted.into());
        }
        serde_json::to_string_pretty(&value).map_err(error)
    }

    /// The report as text: the campaign on one line, the description's
    /// table, the CSV.
    fn text(&self) -> String {
        let spec = self.campaign.spec();
        let perturbed: Vec<&str> = spec.perturb.keys().map(String::as_str).collect();
        let perturbed = if perturbed.is_empty() {
            "nothing perturbed".to_owned()
        } else {
            format!("perturbing {}", perturbed.join(", "))
        };
        let mut text = format!(
            "{}: {} runs, seed {}, {perturbed}{}\n",
            self.path.display(),
            spec.runs,
            spec.seed,
            if self.interrupted {
                " (interrupted)"
            } else {
                ""
            }
        );
        text.push_str(&self.description.to_text());
        if let Some(out) = self.out {
            text.push_str(&format!("\ntable: {}\n", out.display()));
        }
        text
    }
}

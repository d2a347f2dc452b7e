//! `quadcart`: simulate a mission from a scenario file (or the embedded
//! default), write its MCAP log, plan only, inspect a log, identify the
//! vehicle from one, or fly a Monte-Carlo campaign and write its table.
//! Exit codes: 0 success, 1 runtime failure, 2 usage or input error, 130 a
//! run or a campaign interrupted by SIGINT, SIGTERM or SIGHUP (its log, or
//! its table, written up to there), each failure with a one-line message on
//! stderr that names the file (or the argument) and the cause.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

mod sweep;

use clap::error::ErrorKind;
use clap::{CommandFactory, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use quadcart_core::error::Sig;
use quadcart_estimator::CommandTiming;
use quadcart_log as log;
use quadcart_log::LogError;
use quadcart_planner::Trajectory;
use quadcart_px4::Px4Error;
use quadcart_sim::flight::Sample;
use quadcart_sim::recorder::Recorder;
use quadcart_sim::replay::{self, ReplayError};
use quadcart_sim::scenario::DEFAULT_SCENARIO;
use quadcart_sim::{Observer, Scenario, SimError, Simulation, Summary};

/// Simulate, plan and analyse missions of a multirotor carrying a moving cart.
#[derive(Debug, Parser)]
#[command(name = "quadcart", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly a scenario in closed loop and write its MCAP log.
    Simulate {
        /// Scenario TOML file; the embedded default mission when absent.
        scenario: Option<PathBuf>,
        /// The MCAP log to write.
        #[arg(long, default_value = "flight.mcap")]
        out: PathBuf,
        /// Override the scenario's seed.
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Override the simulated duration, s.
        #[arg(long, allow_hyphen_values = true)]
        duration: Option<f64>,
        /// Print the summary as JSON on stdout (and nothing else).
        #[arg(long)]
        json: bool,
        /// Fly the plan even if the vehicle cannot (rotor thrust or body rate
        /// beyond its limits, as `quadcart plan` reports): a warning instead of
        /// refusing with exit 2.
        #[arg(long)]
        allow_infeasible: bool,
    },
    /// Print the default scenario (or write it to a file).
    Scenario {
        /// Write it here instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Plan a scenario's trajectory only: duration, cost, feasibility, corridors.
    Plan {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Write samples (t, position, velocity, acceleration, yaw) as CSV.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Topics, message counts, duration and the stored summary of a log.
    Inspect {
        /// An MCAP log written by `quadcart simulate`.
        file: PathBuf,
    },
    /// Identify the vehicle from a log: an MCAP log of `quadcart simulate`
    /// (the estimator run again over its IMU and command topics), or a PX4
    /// flight log (`.ulg`): what the log supports, the estimates with σ,
    /// what it cannot support and why, and PX4's own figures beside them.
    Identify {
        /// An MCAP log written by `quadcart simulate`, or a PX4 ULog (`.ulg`).
        file: PathBuf,
        /// What a command timestamp means: `issued` the command was issued
        /// then and held until the next one (the default for quadcart's
        /// logs); `held` it was held over the interval ending at its stamp
        /// (the default for PX4 logs).
        #[arg(long, value_enum)]
        commands: Option<Commands>,
        /// PX4 logs: the vehicle TOML whose parameters are the guesses (by
        /// default a vehicle is built from the log's rotor geometry).
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Print the parameters as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Fly a Monte-Carlo campaign (a scenario's `[sweep]` section) and write
    /// its table as CSV.
    ///
    /// The `[sweep]` section says how many runs, their seed, and which
    /// fields are drawn from which distributions. One CSV line per run (its
    /// draws, metrics and estimates, or its error), then the percentiles of
    /// each metric and the share of runs past each limit on stdout. Ctrl-C
    /// finishes the runs in flight and writes those done (exit 130).
    Sweep {
        /// Scenario TOML file with a `[sweep]` section.
        campaign: PathBuf,
        /// Override the `[sweep]` section's number of runs.
        #[arg(long, allow_negative_numbers = true, value_parser = sweep::runs_parser())]
        runs: Option<usize>,
        /// Threads flying the runs; 0 for one per core. The table is the same
        /// for any number.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = sweep::workers_parser())]
        workers: usize,
        /// The CSV table to write.
        #[arg(long, default_value = "sweep.csv")]
        out: PathBuf,
        /// Print the campaign and its description as JSON on stdout (and
        /// nothing else).
        #[arg(long)]
        json: bool,
    },
}

/// The command timing of `quadcart identify --commands`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Commands {
    /// Issued at its stamp, held until the next.
    Issued,
    /// Held over the interval that ends at its stamp.
    Held,
}

impl From<Commands> for CommandTiming {
    fn from(c: Commands) -> Self {
        match c {
            Commands::Issued => Self::Issued,
            Commands::Held => Self::Held,
        }
    }
}

/// A failure and its exit code.
struct Failure {
    code: u8,
    message: String,
}

impl Failure {
    /// Bad input (a scenario, an argument, a file that is not a log): exit 2.
    fn input(message: impl Into<String>) -> Self {
        Self {
            code: 2,
            message: message.into(),
        }
    }

    /// A failure while running: exit 1.
    fn runtime(message: impl Into<String>) -> Self {
        Self {
            code: 1,
            message: message.into(),
        }
    }

    /// A run or a campaign cut short by a signal: exit 130, 128 + SIGINT,
    /// the shell's convention, so that scripts see it was cut short.
    fn interrupted(message: impl Into<String>) -> Self {
        Self {
            code: 130,
            message: message.into(),
        }
    }

    /// This failure with `suffix` after its message.
    fn with_suffix(mut self, suffix: &str) -> Self {
        self.message.push_str(suffix);
        self
    }

    /// A scenario's error: bad input (exit 2) when it is about the scenario,
    /// a runtime failure (exit 1) when the run failed; named after `origin`
    /// (the scenario file) unless the error names its file itself.
    fn scenario(e: SimError, origin: &str) -> Self {
        match e {
            SimError::Parse { .. } | SimError::Io { .. } => Self::input(e.to_string()),
            SimError::Scenario { .. } | SimError::Plan(_) => Self::input(format!("{origin}: {e}")),
            SimError::Physics { .. }
            | SimError::Control { .. }
            | SimError::Estimator { .. }
            | SimError::Log(_)
            | SimError::Observer(_) => Self::runtime(format!("{origin}: {e}")),
        }
    }

    /// A command-line error of clap's on one line: its first paragraph
    /// (the message and, for a value, the possible values), without the
    /// usage and the tip that follow.
    fn usage(e: &clap::Error) -> Self {
        if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            let names: Vec<String> = Cli::command()
                .get_subcommands()
                .map(|c| c.get_name().to_owned())
                .collect();
            return Self::input(format!(
                "a command is required, one of: {} (see `quadcart --help`)",
                names.join(", ")
            ));
        }
        let text = e.to_string();
        let head: Vec<&str> = text
            .lines()
            .take_while(|l| !l.trim().is_empty())
            .map(str::trim)
            .collect();
        let line = head.join(" ");
        Self::input(line.strip_prefix("error: ").unwrap_or(&line))
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // `--help` and `--version`: printed as clap prints them, exit 0.
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => return fail(&Failure::usage(&e)),
    };
    let result = match cli.command {
        Command::Simulate {
            scenario,
            out,
            seed,
            duration,
            json,
            allow_infeasible,
        } => simulate(
            scenario.as_deref(),
            &out,
            seed,
            duration,
            json,
            allow_infeasible,
        ),
        Command::Scenario { out } => print_scenario(out.as_deref()),
        Command::Plan { scenario, out } => plan(&scenario, out.as_deref()),
        Command::Inspect { file } => inspect(&file),
        Command::Sweep {
            campaign,
            runs,
            workers,
            out,
            json,
        } => sweep::sweep(&campaign, runs, workers, &out, json),
        Command::Identify {
            file,
            commands,
            vehicle,
            json,
        } => {
            if file
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("ulg"))
            {
                identify_px4(&file, commands.map(Into::into), vehicle.as_deref(), json)
            } else if vehicle.is_some() {
                Err(Failure::input(
                    "`--vehicle` applies to PX4 logs (.ulg); an MCAP log carries its vehicle",
                ))
            } else {
                identify(
                    &file,
                    commands.map_or(CommandTiming::Issued, Into::into),
                    json,
                )
            }
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => fail(&failure),
    }
}

/// Reports `failure` on one line of stderr; its exit code.
fn fail(failure: &Failure) -> ExitCode {
    let line = failure.message.replace('\n', " ");
    eprintln!("error: {line}");
    ExitCode::from(failure.code)
}

/// A scenario file (or the embedded default) as read: its text, the name its
/// errors give it, and the scenario.
struct Source {
    text: String,
    origin: String,
    scenario: Scenario,
}

impl Source {
    /// The scenario of `path`, or the default; a file that cannot be read or
    /// parsed is bad input.
    fn read(path: Option<&Path>) -> Result<Self, Failure> {
        let (text, origin) = match path {
            Some(p) => (
                std::fs::read_to_string(p)
                    .map_err(|e| Failure::input(format!("{}: {e}", p.display())))?,
                p.display().to_string(),
            ),
            None => (DEFAULT_SCENARIO.to_owned(), "<default scenario>".to_owned()),
        };
        let scenario =
            Scenario::from_toml_str(&text, &origin).map_err(|e| Failure::scenario(e, &origin))?;
        Ok(Self {
            text,
            origin,
            scenario,
        })
    }

    /// `e`, found checking this scenario, as bad input naming the file and
    /// the line of the field where the file has it.
    fn invalid(&self, e: &SimError) -> Failure {
        let line = e
            .field()
            .and_then(|f| quadcart_sim::locate::line_of(&self.text, f));
        match line {
            Some(line) => Failure::input(format!("{}: {e} at line {line}", self.origin)),
            None => Failure::input(format!("{}: {e}", self.origin)),
        }
    }
}

/// The scenario of `path` (or the default) resolved and planned; scenario
/// errors carry the file and the line of the field.
fn load(
    path: Option<&Path>,
    seed: Option<u64>,
    duration: Option<f64>,
) -> Result<Simulation, Failure> {
    let mut source = Source::read(path)?;
    if let Some(seed) = seed {
        source.scenario.seed = seed;
    }
    if let Some(d) = duration {
        source.scenario.duration = Some(d);
    }
    Simulation::with_base_dir(&source.scenario, path.and_then(Path::parent))
        .map_err(|e| source.invalid(&e))
}

/// What the command watches a run with: the log, a progress bar when stderr
/// is a terminal, and Ctrl-C.
struct Watch {
    recorder: Recorder,
    progress: Option<ProgressBar>,
    interrupted: Arc<AtomicBool>,
}

impl Observer for Watch {
    fn start(
        &mut self,
        scenario: &Scenario,
        trajectory: &Trajectory,
        duration: f64,
    ) -> Result<(), SimError> {
        if let Some(bar) = &self.progress {
            bar.set_length((duration * 10.0).ceil() as u64);
        }
        self.recorder.start(scenario, trajectory, duration)
    }

    fn sample(&mut self, sample: &Sample) -> Result<(), SimError> {
        if let Some(bar) = &self.progress {
            bar.set_position((sample.state.time * 10.0) as u64);
        }
        self.recorder.sample(sample)
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), SimError> {
        if let Some(bar) = &self.progress {
            bar.finish_and_clear();
        }
        self.recorder.finish(summary)
    }

    fn interrupted(&self) -> bool {
        self.interrupted.load(Ordering::Relaxed)
    }
}

/// The commands' bar style with `template` (indicatif's template keys).
fn bar_style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| ProgressStyle::default_bar())
}

/// A progress bar on stderr in `style`, when stderr is a terminal (none in
/// a pipe or a file, which it would only clutter).
fn progress_bar(style: ProgressStyle) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(0);
    bar.set_style(style);
    Some(bar)
}

fn simulate(
    path: Option<&Path>,
    out: &Path,
    seed: Option<u64>,
    duration: Option<f64>,
    json: bool,
    allow_infeasible: bool,
) -> Result<(), Failure> {
    if let Some(d) = duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(Failure::input(format!(
            "--duration: must be positive, got {}",
            Sig(d)
        )));
    }
    if let Some(scenario) = path
        && same_file(scenario, out)
    {
        return Err(Failure::input(format!(
            "--out: {} is the scenario file; refusing to overwrite it with the log",
            out.display()
        )));
    }
    let sim = load(path, seed, duration)?;
    let origin = path.map_or_else(|| "<default scenario>".into(), |p| p.display().to_string());
    let report = sim
        .feasibility()
        .map_err(|e| Failure::input(format!("{origin}: {e}")))?;
    if !report.feasible {
        let why = report.worst.map_or_else(String::new, |w| format!(": {w}"));
        if !allow_infeasible {
            return Err(Failure::input(format!(
                "{origin}: the vehicle cannot fly the planned trajectory{why}; \
                 pass --allow-infeasible to fly it anyway"
            )));
        }
        eprintln!(
            "warning: {origin}: the vehicle cannot fly the planned trajectory{why}; flying it anyway"
        );
    }
    let names = sim.parameter_names();
    let recorder = Recorder::create(out, sim.vehicle(), &sim.scenario().logging, &names)
        .map_err(|e| Failure::input(format!("--out: {}", naming(out, e))))?;
    let interrupted = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&interrupted);
    // Ctrl-C (SIGINT), SIGTERM and SIGHUP finish the log; a second one while
    // finishing it is ignored; failing to install the handler only loses the
    // clean finish.
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    let mut watch = Watch {
        recorder,
        progress: progress_bar(bar_style(
            "{spinner} simulating [{bar:40}] {msg} {elapsed_precise} (eta {eta})",
        )),
        interrupted: Arc::clone(&interrupted),
    };
    let result = sim.run_observed(&mut watch);
    let finished = watch.recorder.finish_after(result);
    let (_, summary) = finished.map_err(|e| {
        let origin = path.map_or_else(
            || "<default scenario>".to_owned(),
            |p| p.display().to_string(),
        );
        match e {
            SimError::Log(_) | SimError::Observer(_) => Failure::runtime(naming(out, e)),
            e if watch.recorder.stats().is_some() => Failure::scenario(e, &origin)
                .with_suffix(&format!("; {} holds the flight up to there", out.display())),
            e => Failure::scenario(e, &origin),
        }
    })?;
    let bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    if json {
        let text = serde_json::to_string_pretty(&summary).map_err(|e| {
            Failure::runtime(format!("{}: writing the summary: {e}", out.display()))
        })?;
        println!("{text}");
    } else {
        print!("{}", summary_table(&sim, &summary, out, bytes));
    }
    if interrupted.load(Ordering::Relaxed) {
        return Err(Failure::interrupted(format!(
            "interrupted at t = {:.2} s; {} is complete up to there",
            summary.sim_s,
            out.display()
        )));
    }
    Ok(())
}

/// The message of `e` naming `file`: as it is when it starts with the file's
/// name (the log's own errors do), else after it.
fn naming(file: &Path, e: impl std::fmt::Display) -> String {
    let name = file.display().to_string();
    let message = e.to_string();
    if message.starts_with(&format!("{name}: ")) {
        message
    } else {
        format!("{name}: {message}")
    }
}

/// Whether `a` and `b` name the same existing file (after resolving links
/// and relative parts).
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The readable summary of a run.
fn summary_table(sim: &Simulation, s: &Summary, out: &Path, bytes: u64) -> String {
    let mut t = String::new();
    let scenario = sim.scenario();
    let row = |t: &mut String, k: &str, v: String| t.push_str(&format!("  {k:<28} {v}\n"));
    t.push_str(&format!("{} (seed {})\n", scenario.name, scenario.seed));
    row(&mut t, "simulated", format!("{:.2} s", s.sim_s));
    row(
        &mut t,
        "wall clock",
        format!("{:.3} s ({:.0}× real time)", s.wall_s, s.real_time_factor),
    );
    row(
        &mut t,
        "tracking RMSE",
        format!("{:.4} m", s.tracking_rmse_m),
    );
    row(&mut t, "tracking max", format!("{:.4} m", s.tracking_max_m));
    row(
        &mut t,
        "attitude error max",
        format!("{:.2}°", s.attitude_error_max_deg),
    );
    row(
        &mut t,
        "corridor violation max",
        format!("{:.4} m", s.corridor_violation_max_m),
    );
    row(&mut t, "saturation", format!("{:.3} s", s.saturation_s));
    if !s.parameters.is_empty() {
        t.push_str(&format!(
            "\n  {:<22} {:>12} {:>11} {:>12} {:>8} {:>8}\n",
            "parameter", "estimate", "std", "truth", "error", "error/σ"
        ));
        for (name, p) in &s.parameters {
            t.push_str(&format!(
                "  {name:<22} {:>12.5} {:>11.2e} {:>12.5} {:>7.2}% {:>+8.1}\n",
                p.estimate,
                p.std,
                p.truth,
                p.error_pct,
                (p.estimate - p.truth) / p.std
            ));
        }
    }
    t.push_str(&format!(
        "\nlog: {} ({:.2} MB); open it in Foxglove (layout: docs/foxglove-layout.json)\n",
        out.display(),
        bytes as f64 / 1e6
    ));
    t
}

fn print_scenario(out: Option<&Path>) -> Result<(), Failure> {
    match out {
        Some(path) => {
            let mut file = create(path)?;
            file.write_all(DEFAULT_SCENARIO.as_bytes())
                .and_then(|()| file.flush())
                .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))
        }
        None => {
            print!("{DEFAULT_SCENARIO}");
            Ok(())
        }
    }
}

/// The file `--out` names, created: a path that cannot be created (a missing
/// directory, a directory, no permission) is bad input.
fn create(out: &Path) -> Result<std::fs::File, Failure> {
    std::fs::File::create(out)
        .map_err(|e| Failure::input(format!("--out: {}: cannot create: {e}", out.display())))
}

fn plan(path: &Path, out: Option<&Path>) -> Result<(), Failure> {
    if let Some(out) = out
        && same_file(path, out)
    {
        return Err(Failure::input(format!(
            "--out: {} is the scenario file; refusing to overwrite it with the samples",
            out.display()
        )));
    }
    let sim = load(Some(path), None, None)?;
    // Created before anything is printed, so that a bad `--out` is all the
    // command says.
    let samples = out
        .map(|out| create(out).map(|file| (out, file)))
        .transpose()?;
    let traj = sim.trajectory();
    let report = sim
        .feasibility()
        .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
    let violation = traj.max_corridor_violation(1000);
    println!(
        "{}: {} waypoints, {} segments",
        path.display(),
        traj.waypoints().len(),
        traj.segment_count()
    );
    println!("  duration              {:.3} s", traj.duration());
    println!("  cost                  {:.6e}", traj.cost());
    println!("  corridor violation    {violation:.2e} m (dense grid, 1000 points per segment)");
    println!(
        "  feasible              {} (rotor thrust {:.2}..{:.2} N, peak body rate {:.2} rad/s at {:.2} s)",
        if report.feasible { "yes" } else { "NO" },
        report.min_rotor_thrust.0,
        report.max_rotor_thrust.0,
        report.max_body_rate.0,
        report.max_body_rate.1
    );
    if let Some(worst) = &report.worst {
        println!("  worst violation       {worst}");
    }
    if let Some((out, file)) = samples {
        write_samples(traj, path, out, file)?;
        println!("  samples               {}", out.display());
    }
    Ok(())
}

/// Trajectory samples at 100 Hz as CSV into `file`, created at `out`;
/// `scenario` names the trajectory's file in an error of the trajectory.
fn write_samples(
    traj: &Trajectory,
    scenario: &Path,
    out: &Path,
    file: std::fs::File,
) -> Result<(), Failure> {
    let io = |e: std::io::Error| Failure::runtime(format!("{}: cannot write: {e}", out.display()));
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "t,x,y,z,vx,vy,vz,ax,ay,az,yaw").map_err(io)?;
    let n = (traj.duration() * 100.0).ceil() as usize;
    for k in 0..=n {
        let t = (k as f64 / 100.0).min(traj.duration());
        let eval = |order| {
            traj.evaluate(t, order)
                .map_err(|e| Failure::runtime(format!("{}: {e}", scenario.display())))
        };
        let (p, v, a) = (eval(0)?, eval(1)?, eval(2)?);
        let yaw = if traj.yaw_track().is_some() {
            traj.yaw(t, 0)
                .map_err(|e| Failure::runtime(format!("{}: {e}", scenario.display())))?
        } else {
            0.0
        };
        writeln!(
            w,
            "{t},{},{},{},{},{},{},{},{},{},{yaw}",
            p.x, p.y, p.z, v.x, v.y, v.z, a.x, a.y, a.z
        )
        .map_err(io)?;
    }
    w.flush().map_err(io)
}

/// `quadcart identify flight.ulg`: the report of [`quadcart_px4::identify()`].
fn identify_px4(
    file: &Path,
    commands: Option<CommandTiming>,
    vehicle: Option<&Path>,
    json: bool,
) -> Result<(), Failure> {
    let vehicle = vehicle
        .map(quadcart_core::Vehicle::from_toml_file)
        .transpose()
        .map_err(|e| Failure::input(format!("--vehicle: {e}")))?;
    let options = quadcart_px4::IdentifyOptions {
        commands: commands.unwrap_or(CommandTiming::Held),
        vehicle,
        ..quadcart_px4::IdentifyOptions::default()
    };
    let result = quadcart_px4::identify(file, &options).map_err(|e| match e {
        // These two name the file already.
        Px4Error::Io { .. } | Px4Error::NotUlog { .. } => Failure::input(e.to_string()),
        Px4Error::Identify(_) => Failure::runtime(format!("{}: {e}", file.display())),
        _ => Failure::input(format!("{}: {e}", file.display())),
    })?;
    if json {
        let parameters: serde_json::Map<String, serde_json::Value> = result
            .estimates
            .final_estimate
            .iter()
            .enumerate()
            .map(|(i, (name, estimate))| {
                let value = serde_json::json!({
                    "estimate": estimate.value,
                    "std": estimate.std,
                    "identifiable": result.assessment.identifiable[i],
                    "reason": result.assessment.reasons[i],
                    "plausible": result.checks[i].plausible,
                });
                (name.to_owned(), value)
            })
            .collect();
        let text = serde_json::to_string_pretty(&parameters)
            .map_err(|e| Failure::runtime(format!("{}: {e}", file.display())))?;
        println!("{text}");
        return Ok(());
    }
    print!("{result}");
    Ok(())
}

/// `quadcart inspect`: what the log holds; a damaged log (a killed run, a
/// file cut short) is shown as far as it is readable and exits 2.
fn inspect(file: &Path) -> Result<(), Failure> {
    if std::fs::metadata(file).is_ok_and(|m| m.is_file() && m.len() == 0) {
        return Err(Failure::input(format!(
            "{}: the file is empty (0 bytes), not an MCAP log",
            file.display()
        )));
    }
    let info = log::inspect(file).map_err(|e| Failure::input(e.to_string()))?;
    print!("{info}");
    match &info.damage {
        None => Ok(()),
        Some(damage) => Err(Failure::input(format!(
            "{}: not an intact log: {damage}",
            file.display()
        ))),
    }
}

fn identify(file: &Path, commands: CommandTiming, json: bool) -> Result<(), Failure> {
    let result = replay::identify_log(file, commands).map_err(|e| match e {
        // Its origin is the log again.
        ReplayError::Scenario(SimError::Parse { message, .. }) => Failure::input(format!(
            "{}: the stored scenario: {message}",
            file.display()
        )),
        ReplayError::Log(LogError::Decode { .. })
        | ReplayError::Missing(_)
        | ReplayError::Scenario(_) => Failure::input(naming(file, e)),
        // The others name the file already.
        ReplayError::Log(_) => Failure::input(e.to_string()),
        ReplayError::Identify(_) => Failure::runtime(naming(file, e)),
    })?;
    if json {
        let text = serde_json::to_string_pretty(&result.parameters)
            .map_err(|e| Failure::runtime(format!("{}: {e}", file.display())))?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "{}: {} IMU samples over {:.2} s",
        file.display(),
        result.samples,
        result.duration_s
    );
    println!("  {:<22} {:>12} {:>11}", "parameter", "estimate", "std");
    for (name, p) in &result.parameters {
        println!("  {name:<22} {:>12.5} {:>11.2e}", p.estimate, p.std);
    }
    Ok(())
}

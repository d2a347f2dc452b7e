//! Flies the default mission and writes its onboard inputs for the firmware
//! example (`examples/firmware`), with what the simulator made of them:
//!
//! - `<dir>/mission-f64.bin` and `<dir>/mission-f32.bin`: the recording
//!   (`quadcart_onboard::recording`) in each scalar;
//! - `<dir>/simulator.txt`: the simulator's commands and final estimates, in
//!   the firmware's `command` / `estimate` line format (bits in hex).
//!
//! ```sh
//! cargo run --release -p quadcart-sim --example onboard_recording -- target/firmware
//! ```

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use quadcart_estimator::PARAMETER_NAMES;
use quadcart_sim::{Scenario, Simulation};

fn main() -> ExitCode {
    let dir = PathBuf::from(std::env::args_os().nth(1).unwrap_or_else(|| ".".into()));
    match write(&dir) {
        Ok(events) => {
            println!(
                "{events} onboard events of the default mission in {}",
                dir.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn write(dir: &std::path::Path) -> Result<usize, Box<dyn std::error::Error>> {
    let sim = Simulation::new(&Scenario::default_mission()?)?;
    let recorded = sim.record_onboard()?;
    let setup = sim.onboard_setup()?;
    std::fs::create_dir_all(dir)?;
    std::fs::write(
        dir.join("mission-f64.bin"),
        sim.encode_onboard::<f64>(&setup, &recorded.events),
    )?;
    std::fs::write(
        dir.join("mission-f32.bin"),
        sim.encode_onboard::<f32>(&setup, &recorded.events),
    )?;
    let mut text = String::new();
    for (tick, sample) in recorded.flight.samples.iter().enumerate() {
        write!(text, "command {tick}")?;
        for u in sample.command.u_in.iter() {
            write!(text, " {:016x}", u.to_bits())?;
        }
        writeln!(text)?;
    }
    if let Some(last) = recorded.flight.samples.last() {
        for ((name, value), std) in PARAMETER_NAMES
            .iter()
            .zip(last.estimate)
            .zip(last.estimate_std)
        {
            writeln!(
                text,
                "estimate {name} {:016x} {:016x}",
                value.to_bits(),
                std.to_bits()
            )?;
        }
    }
    std::fs::write(dir.join("simulator.txt"), text)?;
    Ok(recorded.events.len())
}

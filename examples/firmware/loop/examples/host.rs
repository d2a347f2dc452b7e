//! The firmware's loop on the build machine: replays the recording given as
//! the first argument (in the scalar its header names) and prints the same `command` and `estimate` lines as
//! the firmware under QEMU, which `scripts/test` compares with them.
//!
//! ```sh
//! cd examples/firmware
//! cargo run --release -p quadcart-firmware-loop --example host \
//!     --target x86_64-unknown-linux-gnu -- mission-f64.bin
//! ```

use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args_os().nth(1) else {
        eprintln!("usage: host <recording>");
        return ExitCode::FAILURE;
    };
    let bytes = match std::fs::read(&path) {
        Ok(bytes) => bytes,
        Err(e) => {
            eprintln!("cannot read {}: {e}", path.to_string_lossy());
            return ExitCode::FAILURE;
        }
    };
    let mut text = String::new();
    // The recording's header says its scalar: f64, else f32.
    let replayed = match firmware_loop::load::<f64>(&bytes) {
        Ok((recording, reference)) => {
            firmware_loop::replay(&recording, &reference, &mut || 0, &mut text)
        }
        Err(_) => firmware_loop::load::<f32>(&bytes).and_then(|(recording, reference)| {
            firmware_loop::replay(&recording, &reference, &mut || 0, &mut text)
        }),
    };
    match replayed {
        Ok(_) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("the loop failed: {e:?}");
            ExitCode::FAILURE
        }
    }
}

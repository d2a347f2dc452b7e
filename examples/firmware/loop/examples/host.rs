//! The firmware's loop on the build machine: replays the recording given as
//! the first argument (in the scalar its header names) and prints the same
//! `command` and `estimate` lines as the firmware under QEMU, which
//! `scripts/test` compares with them. With `--in-f64`, an `f32` recording is
//! replayed by the `f64` loop: the same inputs, the other precision.
//!
//! ```sh
//! cd examples/firmware
//! cargo run --release -p quadcart-firmware-loop --example host \
//!     --target x86_64-unknown-linux-gnu -- mission-f64.bin
//! ```

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<_> = std::env::args_os().skip(1).collect();
    let (path, in_f64) = match args.as_slice() {
        [path] => (path, false),
        [path, flag] if flag == "--in-f64" => (path, true),
        _ => {
            eprintln!("usage: host <recording> [--in-f64]");
            return ExitCode::FAILURE;
        }
    };
    let bytes = match std::fs::read(path) {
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
            if in_f64 {
                let widened = reference
                    .cast::<f64>()
                    .map_err(firmware_loop::LoopError::Core)?;
                firmware_loop::replay(&recording, &widened, &mut || 0, &mut text)
            } else {
                firmware_loop::replay(&recording, &reference, &mut || 0, &mut text)
            }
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

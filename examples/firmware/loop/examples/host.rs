//! The firmware's loop on the build machine: prints the same `result` lines
//! as the firmware under QEMU, which `scripts/test` compares with them.
//!
//! ```sh
//! cd examples/firmware
//! cargo run --release -p quadcart-firmware-loop --example host --target x86_64-unknown-linux-gnu
//! ```

use std::process::ExitCode;

fn main() -> ExitCode {
    match firmware_loop::run(firmware_loop::TICKS, &mut || 0) {
        Ok(summary) => {
            let mut text = String::new();
            if firmware_loop::write_results(&summary, &mut text).is_err() {
                return ExitCode::FAILURE;
            }
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("the loop failed: {e:?}");
            ExitCode::FAILURE
        }
    }
}

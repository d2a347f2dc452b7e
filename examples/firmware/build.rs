//! Puts memory.x where the linker finds it (cortex-m-rt's link.x includes it)
//! and the recording the image replays into `OUT_DIR/recording.bin`: the file
//! named by `QUADCART_RECORDING`, written by
//! `cargo run --release -p quadcart-sim --example onboard_recording`.

use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap_or_default());
    if let Err(e) = fs::copy("memory.x", out.join("memory.x")) {
        panic!("cannot copy memory.x to {}: {e}", out.display());
    }
    let Some(recording) = env::var_os("QUADCART_RECORDING") else {
        panic!(
            "set QUADCART_RECORDING to the recording to embed, e.g. target/firmware/mission-f64.bin \
             from `cargo run --release -p quadcart-sim --example onboard_recording -- target/firmware` \
             at the repository's root"
        );
    };
    let recording = PathBuf::from(recording);
    if let Err(e) = fs::copy(&recording, out.join("recording.bin")) {
        panic!("cannot copy the recording {}: {e}", recording.display());
    }
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=QUADCART_RECORDING");
    println!("cargo:rerun-if-changed={}", recording.display());
}

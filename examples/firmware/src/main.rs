//! quadcart on a bare-metal Cortex-M4F: the loop of `quadcart-firmware-loop`
//! (controller, EKF and a simulated hover with the cart moving, 444 ticks at
//! 222 Hz) on QEMU's `mps2-an386`, printing its results and the instructions
//! each part took over semihosting, then exiting with success.
//!
//! ```sh
//! cd examples/firmware
//! cargo build --release
//! qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
//!     -semihosting-config enable=on,target=native -icount shift=0 \
//!     -kernel target/thumbv7em-none-eabihf/release/quadcart-firmware
//! ```
//!
//! # The `alloc` check
//! This program defines no `#[global_allocator]`, on purpose. The `alloc`
//! crate carries `#![needs_allocator]`, so if `quadcart-core`,
//! `quadcart-estimator` or `quadcart-control` (or anything they depend on)
//! brings `alloc` into the build, this program fails to build with "no global
//! memory allocator found but one is required". That it builds shows the
//! three crates are free of `alloc` as well as of `std`. The feature
//! `alloc-probe` links `alloc` on purpose: scripts/test builds with it and
//! requires that error, so the check is known to bite.
//!
//! # Timing
//! SysTick runs from the core clock (QEMU: 25 MHz). With `-icount shift=0`
//! QEMU advances virtual time by 1 ns per instruction, so SysTick counts
//! instructions (one count per 40). The program calibrates this against a
//! loop of a known number of instructions and prints instructions, not
//! cycles: QEMU models no pipeline, cache or flash wait states. Without
//! `-icount` the figures follow the host's speed and mean nothing.
#![no_std]
#![no_main]

// The alloc check's own check (scripts/test): with this feature the build
// must fail, or the check above proves nothing.
#[cfg(feature = "alloc-probe")]
extern crate alloc;

use core::arch::asm;
use core::fmt::Write;

use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use panic_semihosting as _;

/// SysTick's reload: its full 24 bits.
const RELOAD: u32 = 0x00ff_ffff;

/// Iterations of the calibration loop (two instructions each).
const CALIBRATION_LOOPS: u32 = 1_000_000;

/// A 64-bit count of SysTick's down-counting 24-bit counter. Read at least
/// once per wrap (2^24 counts, 671 million instructions under
/// `-icount shift=0`); every part of a tick takes far less.
struct Clock {
    last: u32,
    total: u64,
}

impl Clock {
    fn now(&mut self) -> u64 {
        let current = SYST::get_current();
        self.total += u64::from(self.last.wrapping_sub(current) & RELOAD);
        self.last = current;
        self.total
    }
}

/// Runs `loops` iterations of `subs; bne`: exactly `2 · loops` instructions.
fn known_instructions(loops: u32) {
    // SAFETY: a register-only countdown loop: no memory, no stack.
    unsafe {
        asm!(
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) loops => _,
            options(nomem, nostack),
        );
    }
}

#[entry]
fn main() -> ! {
    let Some(peripherals) = cortex_m::Peripherals::take() else {
        fail("no peripherals")
    };
    let mut syst = peripherals.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_counter();
    let mut clock = Clock {
        last: SYST::get_current(),
        total: 0,
    };

    let Ok(mut out) = hio::hstdout() else {
        fail("no semihosting stdout")
    };

    // Counts per instruction, from a loop of known length.
    let c0 = clock.now();
    known_instructions(CALIBRATION_LOOPS);
    let c1 = clock.now();
    let calibration = c1 - c0;
    let known = 2 * u64::from(CALIBRATION_LOOPS);

    let summary = match firmware_loop::run(firmware_loop::TICKS, &mut || clock.now()) {
        Ok(summary) => summary,
        Err(e) => {
            let _ = writeln!(out, "error: the loop failed: {e:?}");
            debug::exit(debug::EXIT_FAILURE);
            fail("exit returned")
        }
    };
    if firmware_loop::write_results(&summary, &mut out).is_err() {
        fail("cannot write the results");
    }
    let _ = writeln!(
        out,
        "timing calibration {known} instructions = {calibration} SysTick counts"
    );
    if calibration > 0 {
        let ticks = u64::from(summary.ticks);
        // Instructions per tick, rounded to the nearest.
        let per_tick =
            |counts: u64| (counts * known + calibration * ticks / 2) / (calibration * ticks);
        let t = summary.timing;
        let _ = writeln!(
            out,
            "timing controller_step {} instructions",
            per_tick(t.controller)
        );
        let _ = writeln!(out, "timing ekf_update {} instructions", per_tick(t.ekf));
        let _ = writeln!(
            out,
            "timing onboard_tick {} instructions",
            per_tick(t.controller + t.ekf)
        );
        let _ = writeln!(out, "timing plant_step {} instructions", per_tick(t.plant));
    } else {
        let _ = writeln!(out, "timing: SysTick did not run");
    }
    let _ = writeln!(out, "firmware done");
    debug::exit(debug::EXIT_SUCCESS);
    fail("exit returned")
}

/// Reports `why` over semihosting and exits with failure.
fn fail(why: &str) -> ! {
    if let Ok(mut out) = hio::hstdout() {
        let _ = writeln!(out, "error: {why}");
    }
    debug::exit(debug::EXIT_FAILURE);
    // Not reached under QEMU; elsewhere a fault instead of running on.
    cortex_m::asm::udf()
}

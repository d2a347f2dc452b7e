//! quadcart on a bare-metal Cortex-M4F: `quadcart-onboard`'s loop replaying
//! the default mission's recorded inputs (embedded in the image, see
//! `build.rs`) on QEMU's `mps2-an386`, printing every command, the final
//! estimates, the instructions each part took and the peak stack of a tick
//! over semihosting, then exiting with success.
//!
//! ```sh
//! cargo run --release -p quadcart-sim --example onboard_recording -- target/firmware
//! cd examples/firmware
//! QUADCART_RECORDING=../../target/firmware/mission-f64.bin cargo build --release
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
use quadcart_onboard::Onboard;
use quadcart_onboard::recording::Event;

/// The scalar the loop runs in: `f32` with the feature `f32` (the FPU's),
/// else `f64` (software floating point on the M4F).
#[cfg(feature = "f32")]
type Scalar = f32;
#[cfg(not(feature = "f32"))]
type Scalar = f64;

/// SysTick's reload: its full 24 bits.
const RELOAD: u32 = 0x00ff_ffff;

/// Iterations of the calibration loop (two instructions each).
const CALIBRATION_LOOPS: u32 = 1_000_000;

/// The default mission's onboard inputs.
static RECORDING: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/recording.bin"));

/// The stack below the current frame that is painted before the loop and
/// searched after it, bytes: far more than a tick takes, far less than the
/// 4 MB of RAM above the program's statics.
const PAINTED: usize = 64 * 1024;

/// The paint.
const PAINT: u32 = 0xC0FF_EE00;

/// Paints the stack from `lowest` up to `below` (an address inside the
/// caller's frame, minus a margin for this call's own frame), word-aligned.
///
/// # Safety
/// `lowest .. below` must be unused stack: below every live frame.
#[inline(never)]
unsafe fn paint(lowest: usize, below: usize) {
    let start = lowest as *mut u32;
    for k in 0..(below - lowest) / 4 {
        // SAFETY: inside the unused stack the caller names.
        unsafe { start.add(k).write_volatile(PAINT) };
    }
}

/// The lowest address in `below - PAINTED .. below` whose paint was
/// overwritten, or `below` if none was.
fn lowest_used(below: usize) -> usize {
    let start = (below - PAINTED) as *const u32;
    (0..PAINTED / 4)
        // SAFETY: reading the painted region, all of which is RAM.
        .find(|&k| unsafe { start.add(k).read_volatile() } != PAINT)
        .map_or(below, |k| below - PAINTED + 4 * k)
}

/// The peak stack of each kind of tick, bytes.
#[derive(Default)]
struct Stack {
    /// An IMU sample: the EKF update.
    sense: usize,
    /// A control tick without adaptation: reference and controller step.
    control: usize,
    /// A control tick that adapted first.
    adapting: usize,
}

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

    let (recording, reference) = match firmware_loop::load::<Scalar>(RECORDING) {
        Ok(loaded) => loaded,
        Err(e) => fail_with(&mut out, "the recording", &e),
    };
    let mut onboard = match firmware_loop::onboard(recording.setup()) {
        Ok(onboard) => onboard,
        Err(e) => fail_with(&mut out, "the set-up", &e),
    };
    let mut timing = firmware_loop::Timing::default();
    // Every tick runs below this frame: paint under it before each tick, 256
    // bytes down for the calls that do the painting, and find how deep the
    // tick went.
    let frame = cortex_m::register::msp::read() as usize - 256;
    let mut stack = Stack::default();
    // SAFETY: nothing lives below the current frame's stack pointer.
    unsafe { paint(frame - PAINTED, frame) };
    for event in recording.events() {
        let event = match event {
            Ok(event) => event,
            Err(e) => fail_with(&mut out, "the recording", &e.into()),
        };
        let adaptations = timing.adaptations;
        let stepped = quadcart_tick(
            &mut onboard,
            &reference,
            &event,
            &mut clock,
            &mut timing,
            &mut out,
        );
        let lowest = lowest_used(frame);
        // Only what the tick overwrote needs the paint again.
        // SAFETY: nothing lives below the current frame's stack pointer.
        unsafe { paint(lowest, frame) };
        let used = frame - lowest;
        if let Err(e) = stepped {
            fail_with(&mut out, "the loop", &e);
        }
        let peak = match event {
            Event::Imu { .. } => &mut stack.sense,
            Event::Control { .. } if timing.adaptations > adaptations => &mut stack.adapting,
            Event::Control { .. } => &mut stack.control,
        };
        *peak = (*peak).max(used);
    }
    if let Err(e) = firmware_loop::finish(&onboard, &mut out) {
        fail_with(&mut out, "the estimates", &e);
    }
    report(&mut out, &timing, calibration, known, &stack);
    let _ = writeln!(out, "firmware done");
    debug::exit(debug::EXIT_SUCCESS);
    fail("exit returned")
}

/// One event through the loop: what an IMU or control interrupt would run.
/// Never inlined and under a fixed symbol, so that scripts/test can find it
/// in the image and list what it calls (`scripts/fpu-check`).
#[inline(never)]
#[unsafe(no_mangle)]
fn quadcart_tick(
    onboard: &mut Onboard<Scalar>,
    reference: &firmware_loop::UploadedReference<Scalar>,
    event: &Event<Scalar>,
    clock: &mut Clock,
    timing: &mut firmware_loop::Timing,
    out: &mut hio::HostStream,
) -> Result<(), firmware_loop::LoopError> {
    firmware_loop::step(onboard, reference, event, &mut || clock.now(), timing, out)
}

/// Prints the instructions per call of each part and per tick, and the peak
/// stack of each kind of tick.
fn report(
    out: &mut impl Write,
    timing: &firmware_loop::Timing,
    calibration: u64,
    known: u64,
    stack: &Stack,
) {
    let _ = writeln!(
        out,
        "timing calibration {known} instructions = {calibration} SysTick counts"
    );
    for (part, bytes) in [
        ("ekf_update", stack.sense),
        ("control_tick", stack.control),
        ("adapting_control_tick", stack.adapting),
        (
            "tick_peak",
            stack.sense.max(stack.control).max(stack.adapting),
        ),
    ] {
        let _ = writeln!(out, "stack {part} {bytes} bytes");
    }
    if calibration == 0 || timing.imu_events == 0 || timing.control_events == 0 {
        let _ = writeln!(out, "timing: SysTick did not run, or no events");
        return;
    }
    // Instructions per call, rounded to the nearest.
    let per = |counts: u64, calls: u64| {
        (counts * known + calibration * calls / 2) / (calibration * calls)
    };
    let (imu, control) = (timing.imu_events, timing.control_events);
    let (sense, reference, step) = (
        per(timing.sense, imu),
        per(timing.reference, control),
        per(timing.control, control),
    );
    // The adaptation per call (10 Hz), and spread over every control tick.
    let (adaptation, spread) = match timing.adaptations {
        0 => (0, 0),
        n => (per(timing.adaptation, n), per(timing.adaptation, control)),
    };
    let lines = [
        ("ekf_update", sense),
        ("reference_evaluation", reference),
        ("controller_step", step),
        ("adaptation", adaptation),
        ("onboard_tick", sense + reference + step),
        (
            "onboard_tick_with_adaptation_spread",
            sense + reference + step + spread,
        ),
        ("adapting_tick", sense + reference + step + adaptation),
    ];
    for (part, instructions) in lines {
        let _ = writeln!(out, "timing {part} {instructions} instructions");
    }
}

/// Reports what failed, and `error`, then exits with failure.
fn fail_with(out: &mut impl Write, what: &str, error: &firmware_loop::LoopError) -> ! {
    let (source, detail) = error.summary();
    let _ = writeln!(
        out,
        "error: {what} failed in {source} ({detail}); examples/host.rs on the same recording prints the whole error"
    );
    fail("the loop failed")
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

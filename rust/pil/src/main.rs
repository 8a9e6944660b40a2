//! Processor-in-the-loop: `Controller::step` of wheelleg-core on an emulated
//! Cortex-M4F (QEMU `mps2-an386`, hard-float `thumbv7em-none-eabihf`) over a
//! recorded closed-loop SIL run (`frames/`, embedded with `include_bytes!`),
//! compared with the same steps on the host.
//!
//! - On the target (`cargo run --release` here; the runner is QEMU): a smoke
//!   check of the codecs, then one line per step over semihosting,
//!   `S <step> <systick ticks> <hex f32 bits of the 6 torques and the
//!   telemetry>`, then `DONE <steps>`; QEMU exits 0 on success.
//! - On the host (`cargo run --release --target <host triple> -- <qemu
//!   output>`): replays the recording through the host build of the same
//!   controller and compares every output; exits 1 if any relative
//!   difference exceeds 1e-5 (see `compare`), a step is missing or the target
//!   did not finish.
#![cfg_attr(target_os = "none", no_std, no_main)]

mod frames;

#[cfg(target_os = "none")]
mod target {
    use crate::frames::{self, OUTPUTS};
    use cortex_m::peripheral::syst::SystClkSource;
    use cortex_m::peripheral::SYST;
    use cortex_m_rt::entry;
    use cortex_m_semihosting::{debug, hio};
    use wheelleg_core::controller::Controller;
    use wheelleg_core::math;
    use wheelleg_core::protocol::{cybergear, dbus};

    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }

    /// A line buffer: one semihosting write per line.
    struct Line {
        buf: [u8; 2048],
        len: usize,
    }

    impl Line {
        fn new() -> Self {
            Line { buf: [0; 2048], len: 0 }
        }
        fn push(&mut self, b: &[u8]) {
            for &c in b {
                if let Some(slot) = self.buf.get_mut(self.len) {
                    *slot = c;
                    self.len += 1;
                }
            }
        }
        fn hex(&mut self, v: u32) {
            const DIGITS: &[u8; 16] = b"0123456789abcdef";
            self.push(b" ");
            for k in (0..8).rev() {
                let d = DIGITS.get(((v >> (4 * k)) & 0xF) as usize).copied().unwrap_or(b'?');
                self.push(&[d]);
            }
        }
        fn dec(&mut self, mut v: u32) {
            let mut tmp = [0u8; 10];
            let mut n = 0;
            loop {
                if let Some(t) = tmp.get_mut(n) {
                    *t = b'0' + (v % 10) as u8;
                }
                n += 1;
                v /= 10;
                if v == 0 || n == tmp.len() {
                    break;
                }
            }
            self.push(b" ");
            for k in (0..n).rev() {
                let c = tmp.get(k).copied().unwrap_or(b'?');
                self.push(&[c]);
            }
        }
        fn send(&mut self, out: &mut hio::HostStream) -> bool {
            self.push(b"\n");
            let ok = out.write_all(self.buf.get(..self.len).unwrap_or(&[])).is_ok();
            self.len = 0;
            ok
        }
    }

    /// SysTick ticks elapsed from `start` (a down-counter, 24 bits).
    fn ticks_since(start: u32) -> u32 {
        start.wrapping_sub(SYST::get_current()) & 0x00FF_FFFF
    }

    /// `n` iterations of a two-instruction loop (`subs`, `bne`): 2n
    /// instructions, to calibrate SysTick ticks against instructions under
    /// `-icount`.
    #[inline(never)]
    fn known_loop(n: u32) {
        // SAFETY: only r0 (declared as clobbered) and the flags are touched.
        unsafe {
            core::arch::asm!("1:", "subs {0}, #1", "bne 1b", inout(reg) n => _, options(nomem, nostack));
        }
    }

    /// A named function of one argument to time.
    type Bench = (&'static [u8], fn(f32) -> f32);

    /// Calls per math benchmark, arguments evenly over [−3, 3).
    const BENCH_CALLS: u32 = 1000;

    /// SysTick ticks for [`BENCH_CALLS`] calls of `f`.
    #[inline(never)]
    fn bench(f: fn(f32) -> f32) -> u32 {
        let t0 = SYST::get_current();
        let mut acc = 0.0f32;
        for i in 0..BENCH_CALLS {
            let x = core::hint::black_box(-3.0 + 6.0 * i as f32 / BENCH_CALLS as f32);
            acc += core::hint::black_box(f)(x);
        }
        core::hint::black_box(acc);
        ticks_since(t0)
    }

    #[entry]
    fn main() -> ! {
        let ok = run();
        debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
        loop {
            cortex_m::asm::wfi();
        }
    }

    fn run() -> bool {
        let Ok(mut out) = hio::hstdout() else { return false };
        let Some(mut p) = cortex_m::Peripherals::take() else { return false };
        p.SYST.set_clock_source(SystClkSource::Core);
        p.SYST.set_reload(0x00FF_FFFF);
        p.SYST.clear_current();
        p.SYST.enable_counter();

        // Codec smoke checks (the original PIL hello).
        let zero = cybergear::encode_command(&cybergear::CyberGearCommand::Motion(cybergear::MotionCommand::torque(
            0x7F, 0.0,
        )));
        let codec_ok = zero.map(|f| f.id.raw() == 0x0180_007F).unwrap_or(false)
            && dbus::encode_dbus(&dbus::RemoteState::NEUTRAL).map(|b| dbus::parse_dbus(&b).is_ok()).unwrap_or(false);
        let mut line = Line::new();
        line.push(b"CODEC");
        line.dec(u32::from(codec_ok));
        if !line.send(&mut out) || !codec_ok {
            return false;
        }

        // Calibration: 100 000 loop iterations = 200 000 instructions.
        let t0 = SYST::get_current();
        known_loop(100_000);
        let cal = ticks_since(t0);
        line.push(b"CAL 200000");
        line.dec(cal);
        if !line.send(&mut out) {
            return false;
        }

        // Per-call cost of the math functions, the libm ones they replace
        // beside them: `BENCH <name> <ticks> <calls>`, the empty loop first.
        let benches: [Bench; 14] = [
            (b"loop", |x| x),
            (b"math::sin", math::sin),
            (b"math::cos", math::cos),
            (b"math::sincos", |x| {
                let (s, c) = math::sincos(x);
                s + c
            }),
            (b"math::atan2", |x| math::atan2(x, 0.7)),
            (b"math::asin", |x| math::asin(x * 0.3)),
            (b"math::acos", |x| math::acos(x * 0.3)),
            (b"math::sqrt", |x| math::sqrt(x + 3.0)),
            (b"math::hypot", |x| math::hypot(x, 0.3)),
            (b"libm::sinf", libm::sinf),
            (b"libm::cosf", libm::cosf),
            (b"libm::asinf", |x| libm::asinf(x * 0.3)),
            (b"libm::hypotf", |x| libm::hypotf(x, 0.3)),
            (b"libm::fmaf", |x| libm::fmaf(x, 0.3, 0.7)),
        ];
        for (name, f) in benches {
            line.push(b"BENCH ");
            line.push(name);
            line.dec(bench(f));
            line.dec(BENCH_CALLS);
            if !line.send(&mut out) {
                return false;
            }
        }

        let Ok(records) = frames::records(frames::RECORDING) else { return false };
        let mut controller = Controller::default();
        let mut n = 0u32;
        for r in records {
            frames::begin(&mut controller, &r);
            let t0 = SYST::get_current();
            let y: [f32; OUTPUTS] = frames::step(&mut controller, &r);
            let ticks = ticks_since(t0);
            line.push(b"S");
            line.dec(n);
            line.dec(ticks);
            for v in y {
                line.hex(v.to_bits());
            }
            if !line.send(&mut out) {
                return false;
            }
            n += 1;
        }
        line.push(b"DONE");
        line.dec(n);
        line.send(&mut out)
    }
}

#[cfg(not(target_os = "none"))]
mod compare;

#[cfg(not(target_os = "none"))]
fn main() -> std::process::ExitCode {
    compare::main()
}

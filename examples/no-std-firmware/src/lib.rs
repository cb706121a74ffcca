//! # dsa-firmware: the controller on a vehicle computer, `no_std`
//!
//! A skeleton to copy into firmware: `sg-adaptive` without `std` behind a C interface
//! (`dsa_init`, `dsa_step`, `dsa_reset`), with the three things a `#![no_std]` binary must bring
//! itself:
//!
//! * **a global allocator** — [`Arena`], a bump allocator over a static array. The controller
//!   allocates only when it is built (`Controller::new`: its 15 adaptive matrices and its
//!   sample histories); a step allocates nothing (sg-adaptive's `tests/alloc.rs` counts zero
//!   over 200 steps). An arena that never frees is then exact: build once at start-up, fly.
//!   Under an RTOS, use its heap instead (or the `embedded-alloc` crate).
//! * **a panic handler** — it calls `dsa_on_panic`, which the firmware provides: set every
//!   thruster to neutral, then reset or halt. With `panic = "abort"` (this crate's profiles)
//!   nothing unwinds.
//! * **its own clock**: the firmware calls `dsa_step` once per period h from a timer; the
//!   controller reads no clock.
//!
//! Build for a Cortex-M4F/M7 (after `rustup target add thumbv7em-none-eabihf`):
//! `cargo build --release --target thumbv7em-none-eabihf`, and link `libdsa_firmware.a` into the
//! firmware. On the host, `host/check.sh` links it into a C program that flies a rigid body and
//! checks that the error falls.
//!
//! The controller is honest here as everywhere: it is given M and the gains, nothing else of the
//! vehicle.
#![no_std]
#![deny(unsafe_op_in_unsafe_fn)]

extern crate alloc;

use core::alloc::{GlobalAlloc, Layout};
use core::cell::UnsafeCell;
use core::sync::atomic::{AtomicUsize, Ordering};
use sg_adaptive::kinematics::{Eta, Matrix6, Nu, Vector6};
use sg_adaptive::{Controller, ControllerConfig, Measurement, ReferencePoint};

/// The arena's size: the robust preset (s = 1) and its histories take 12.7 KiB (`host/check.sh` prints it).
const ARENA_BYTES: usize = 64 * 1024;

/// A bump allocator over a static array: allocation moves a cursor, nothing is freed.
pub struct Arena {
    memory: UnsafeCell<[u8; ARENA_BYTES]>,
    used: AtomicUsize,
}

// SAFETY: the cursor is advanced atomically (compare-exchange), so two allocations never get
// overlapping bytes; the bytes themselves are handed out once and owned by their allocation.
unsafe impl Sync for Arena {}

// SAFETY: every block returned lies inside `memory`, is aligned as `layout` asks, and is never
// handed out twice; exhaustion returns null, which `alloc` reports as an allocation error.
unsafe impl GlobalAlloc for Arena {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let base = self.memory.get().cast::<u8>();
        let mut used = self.used.load(Ordering::Relaxed);
        loop {
            let start = (base as usize + used).next_multiple_of(layout.align()) - base as usize;
            let Some(end) = start.checked_add(layout.size()) else {
                return core::ptr::null_mut();
            };
            if end > ARENA_BYTES {
                return core::ptr::null_mut();
            }
            match self
                .used
                .compare_exchange_weak(used, end, Ordering::Relaxed, Ordering::Relaxed)
            {
                // SAFETY: start + size ≤ ARENA_BYTES: inside the array.
                Ok(_) => return unsafe { base.add(start) },
                Err(now) => used = now,
            }
        }
    }

    unsafe fn dealloc(&self, _ptr: *mut u8, _layout: Layout) {}
}

#[global_allocator]
static ARENA: Arena = Arena {
    memory: UnsafeCell::new([0; ARENA_BYTES]),
    used: AtomicUsize::new(0),
};

/// Bytes of the arena in use (for sizing `ARENA_BYTES` on a real device).
#[unsafe(no_mangle)]
pub extern "C" fn dsa_arena_used() -> usize {
    ARENA.used.load(Ordering::Relaxed)
}

unsafe extern "C" {
    /// Provided by the firmware: thrusters to neutral, then reset or halt. Never returns.
    fn dsa_on_panic() -> !;
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    // SAFETY: the firmware's handler takes no arguments and never returns.
    unsafe { dsa_on_panic() }
}

/// The one controller, owned by the control task (a single thread of execution: `dsa_*` must
/// not be called from two tasks or from an interrupt that preempts the control task).
struct Slot(UnsafeCell<Option<Controller>>);
// SAFETY: accessed only from the control task (the contract above).
unsafe impl Sync for Slot {}
static CONTROLLER: Slot = Slot(UnsafeCell::new(None));

/// What a `dsa_*` call returns.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DsaStatus {
    /// Done.
    Ok = 0,
    /// A null pointer was passed.
    NullPointer = 1,
    /// `dsa_init` refused the configuration or M (not symmetric positive definite, a gain
    /// outside (38)–(39), a period ≤ 0).
    InvalidConfig = 2,
    /// `dsa_step` before a successful `dsa_init`.
    NotInitialised = 3,
    /// The step was refused (a non-finite measurement or reference, an attitude at the
    /// Euler singularity): send neutral this period.
    StepRefused = 4,
}

/// Six doubles at `p`.
///
/// # Safety
/// `p` is null or points to six readable doubles.
unsafe fn six(p: *const f64) -> Option<[f64; 6]> {
    // SAFETY: the caller's contract.
    unsafe { p.cast::<[f64; 6]>().as_ref().copied() }
}

/// Builds the controller: the robust preset with period `h` (s) and the declared delay (s),
/// for the vehicle whose rigid-body-plus-added mass matrix M is `mass` (36 doubles, row by row).
/// Call once at start-up (the arena does not free: a second call uses fresh memory).
///
/// # Safety
/// `mass` is null or points to 36 readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsa_init(h: f64, delay: f64, mass: *const f64) -> DsaStatus {
    // SAFETY: the caller's contract.
    let Some(m) = (unsafe { mass.cast::<[f64; 36]>().as_ref() }) else {
        return DsaStatus::NullPointer;
    };
    let mut config = ControllerConfig::robust();
    config.period = h;
    config.delay = delay;
    match Controller::new(&config, &Matrix6::from_row_slice(m)) {
        Ok(c) => {
            // SAFETY: the control task's slot (the contract of `Slot`).
            unsafe { *CONTROLLER.0.get() = Some(c) };
            DsaStatus::Ok
        }
        Err(_) => DsaStatus::InvalidConfig,
    }
}

/// One period: from the measured η, ν (6 doubles each) and the reference at t_n and t_{n+1}
/// (`ref_now`, `ref_next`: η_r then η̇_r, 12 doubles each), writes τ_n (6 doubles: N, N m) to
/// hold over [t_n, t_{n+1}). On any status but `Ok`, `tau` is set to zero: send neutral.
///
/// # Safety
/// Each pointer is null or points to the doubles stated, `tau` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsa_step(
    eta: *const f64,
    nu: *const f64,
    ref_now: *const f64,
    ref_next: *const f64,
    tau: *mut f64,
) -> DsaStatus {
    // SAFETY: the caller's contract.
    let Some(out) = (unsafe { tau.cast::<[f64; 6]>().as_mut() }) else {
        return DsaStatus::NullPointer;
    };
    *out = [0.0; 6];
    // SAFETY: the caller's contract, for each input.
    let inputs = unsafe {
        (
            six(eta),
            six(nu),
            ref_now.cast::<[f64; 12]>().as_ref(),
            ref_next.cast::<[f64; 12]>().as_ref(),
        )
    };
    let (Some(eta), Some(nu), Some(now), Some(next)) = inputs else {
        return DsaStatus::NullPointer;
    };
    let point = |r: &[f64; 12]| ReferencePoint {
        eta: Eta::new(r[0], r[1], r[2], r[3], r[4], r[5]),
        eta_dot: Vector6::from_row_slice(&r[6..]),
    };
    // SAFETY: the control task's slot (the contract of `Slot`).
    let Some(controller) = (unsafe { (*CONTROLLER.0.get()).as_mut() }) else {
        return DsaStatus::NotInitialised;
    };
    let measurement = Measurement {
        eta: Eta::from(eta),
        nu: Nu::from(nu),
    };
    match controller.step_lean(&measurement, &point(now), &point(next)) {
        Ok(o) => {
            for (k, v) in out.iter_mut().enumerate() {
                *v = o.tau[k];
            }
            DsaStatus::Ok
        }
        Err(_) => DsaStatus::StepRefused,
    }
}

/// Forgets the sample histories (not the adaptation): after a gap in the measurements.
#[unsafe(no_mangle)]
pub extern "C" fn dsa_reset() -> DsaStatus {
    // SAFETY: the control task's slot (the contract of `Slot`).
    match unsafe { (*CONTROLLER.0.get()).as_mut() } {
        Some(c) => {
            c.reset_history();
            DsaStatus::Ok
        }
        None => DsaStatus::NotInitialised,
    }
}

//! The correctly rounded `f32` square root: the FPU's instruction on ARM
//! with the hard-float ABI (`vsqrt.f32` of the Cortex-M4F's FPv4-SP), and
//! [`libm::sqrtf`] elsewhere (which is itself the SSE instruction on
//! x86-64).
//!
//! IEEE 754 requires the square root to be correctly rounded, so the two
//! give the same bits for every input that is not NaN (`+0 → +0`,
//! `−0 → −0`, `+∞ → +∞`, subnormals exactly; negative inputs give a NaN
//! on both, whose payload may differ). The controller therefore computes
//! the same bits on the host and on the target; `examples/firmware`'s
//! `sqrt_check` binary checks the instruction against `libm` under QEMU.
//!
//! The FPU path assumes the reset state of the FPU's control register:
//! round to nearest and no flush-to-zero (`FPSCR.FZ = 0`, as cortex-m-rt
//! leaves it). A board that enables flush-to-zero changes the results for
//! subnormal inputs, and with them every other subnormal operation too.
//!
//! ```
//! assert_eq!(crosstrack_fpu::sqrtf(2.25).to_bits(), 1.5_f32.to_bits());
//! assert_eq!(crosstrack_fpu::sqrtf(-0.0).to_bits(), (-0.0_f32).to_bits());
//! assert!(crosstrack_fpu::sqrtf(-1.0).is_nan());
//! ```
#![no_std]

/// `√x`, correctly rounded (NaN for `x < 0` and for NaN).
#[must_use]
#[inline]
pub fn sqrtf(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        arm::vsqrt(x)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}

/// The one `unsafe` block of crosstrack.
#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
#[allow(unsafe_code)]
mod arm {
    /// `vsqrt.f32` on `x`.
    ///
    /// The hard-float ABI (`eabihf`) guarantees a VFP unit, and every VFP
    /// version (VFPv2 on, including the M4F's FPv4-SP) has `vsqrt.f32`.
    /// Stable Rust does not let an `asm!` operand name an FPU register
    /// (the `sreg` class needs the unstable `vfp2` target feature), so the
    /// value goes in and out through core registers and the block borrows
    /// `s0`, restoring it before it ends: it reads and writes no memory,
    /// uses no stack, and leaves every register but its declared outputs as
    /// it found them. It does change the FPSCR's cumulative exception flags
    /// (inexact, invalid), as any floating-point operation does, so it does
    /// not claim `preserves_flags`.
    #[inline]
    pub(super) fn vsqrt(x: f32) -> f32 {
        let bits: u32;
        // SAFETY: see above: an instruction every eabihf target has, on
        // registers the block declares (`saved` keeps `s0`), no memory, no
        // stack.
        unsafe {
            core::arch::asm!(
                "vmov {saved}, s0",
                "vmov s0, {x}",
                "vsqrt.f32 s0, s0",
                "vmov {y}, s0",
                "vmov s0, {saved}",
                x = in(reg) x.to_bits(),
                y = lateout(reg) bits,
                saved = out(reg) _,
                options(pure, nomem, nostack),
            );
        }
        f32::from_bits(bits)
    }
}

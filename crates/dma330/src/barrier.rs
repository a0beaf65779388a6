// SPDX-License-Identifier: MIT OR Apache-2.0
//! The one barrier that orders CPU writes to DMA memory before the doorbell write.
//!
//! Volatile register writes do not order earlier normal-memory writes (the microcode, source
//! buffers) against the DMAC reading them: the DMAC is a bus master outside the CPU's inner
//! shareable domain, so `DMB ISH` (what `fence(SeqCst)` emits) is not enough. Linux's
//! `writel()` issues `DSB ST` first for the same reason; so does this.
#![allow(unsafe_code)] // JUSTIFICATION: no safe Rust emits a full-system DSB on ARMv7.

/// Complete all earlier stores (to any memory type) before any later access.
#[inline]
pub fn dma_write_barrier() {
    #[cfg(target_arch = "arm")]
    // SAFETY: `dsb st` only waits for earlier stores to complete; it reads or writes no memory
    // or registers the compiler relies on (nostack, preserves_flags), and ARMv7-A (the only arm
    // target this crate is built for) implements it.
    unsafe {
        core::arch::asm!("dsb st", options(nostack, preserves_flags));
    }
    std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
}

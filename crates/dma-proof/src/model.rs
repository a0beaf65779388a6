// SPDX-License-Identifier: MIT OR Apache-2.0
//! The reference target: `dma330`'s interpreter, behind its register-level DMAC model
//! ([`dma330::sim::Dmac`]) so that the driver runs on it exactly as on the hardware.

use std::time::Duration;

use dma330::driver::{EventWaiter, Polling};
use dma330::interp::{Config, Memory, VecMemory};
use dma330::sim::Dmac;

use crate::error::ProofError;
use crate::target::Target;

/// The interpreter over a private copy of the arena.
#[derive(Debug)]
pub struct ModelTarget {
    cfg: Config,
    base: u32,
    len: usize,
    dmac: Dmac<VecMemory>,
}

impl ModelTarget {
    /// A model DMAC configured like `cfg`, mastering `len` bytes of memory at `base`.
    pub fn new(cfg: Config, base: u32, len: usize) -> Self {
        ModelTarget {
            cfg,
            base,
            len,
            dmac: Dmac::new(VecMemory::new(base, 0), cfg),
        }
    }
}

fn mem_err(addr: u32, len: usize, e: impl std::fmt::Display) -> ProofError {
    ProofError::Memory {
        addr,
        len,
        reason: e.to_string(),
    }
}

impl Target for ModelTarget {
    type Bus = Dmac<VecMemory>;

    fn label(&self) -> &'static str {
        "model"
    }

    fn begin(&mut self) -> Result<(), ProofError> {
        self.dmac = Dmac::new(VecMemory::new(self.base, self.len), self.cfg);
        Ok(())
    }

    fn bus(&self) -> &Self::Bus {
        &self.dmac
    }

    fn write(&self, addr: u32, bytes: &[u8]) -> Result<(), ProofError> {
        self.dmac
            .with_memory(|m| m.write(addr, bytes))
            .map_err(|e| mem_err(addr, bytes.len(), e))
    }

    fn read(&self, addr: u32, out: &mut [u8]) -> Result<(), ProofError> {
        let len = out.len();
        self.dmac
            .with_memory(|m| m.read(addr, out))
            .map_err(|e| mem_err(addr, len, e))
    }

    fn waiter(&self) -> Box<dyn EventWaiter + '_> {
        // The model finishes inside the DBGCMD write; polling never actually sleeps long.
        Box::new(Polling {
            interval: Duration::from_micros(50),
        })
    }

    fn take_irqs(&self, _: u32, _: bool, _: Duration) -> Result<(u32, bool), ProofError> {
        Ok((self.dmac.take_raised(), self.dmac.abort_line()))
    }

    fn rearm(&self) -> Result<(), ProofError> {
        Ok(())
    }
}

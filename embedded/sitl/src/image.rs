//! The firmware image's budgets: flash and static RAM from the ELF's
//! sections, the deepest stack from the painted RAM after a run.

use object::{Object, ObjectSection, ObjectSymbol};
use std::path::Path;

/// Byte the firmware paints its free RAM with at boot (embedded/firmware).
pub const PAINT: u8 = 0xA5;
/// The ATmega328P's last RAM address; the stack starts there.
pub const RAMEND: usize = 0x8FF;
/// Data-space address of the first SRAM byte.
pub const RAM_START: usize = 0x100;

/// Sizes of one image, bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Image {
    /// .text
    pub text: u64,
    /// .data (initialised RAM, also stored in flash)
    pub data: u64,
    /// .bss
    pub bss: u64,
    /// Data-space address of `__heap_start` (the first free RAM byte).
    pub heap_start: usize,
    /// Data-space address of `__stack`, the top of the stack: [`RAMEND`]
    /// unless the image was linked for more RAM than the chip has (the
    /// Nano image, for measuring only).
    pub stack_top: usize,
}

impl Image {
    /// Reads the section sizes and `__heap_start` of `elf`.
    pub fn read(elf: &Path) -> Result<Image, String> {
        let bytes = std::fs::read(elf).map_err(|e| format!("{}: {e}", elf.display()))?;
        let file = object::File::parse(&*bytes).map_err(|e| format!("{}: {e}", elf.display()))?;
        let size = |name: &str| file.section_by_name(name).map_or(0, |s| s.size());
        let heap_start = file
            .symbols()
            .find(|s| s.name() == Ok("__heap_start"))
            .map(|s| (s.address() & 0xFFFF) as usize)
            .ok_or_else(|| format!("{}: no __heap_start symbol", elf.display()))?;
        let stack_top = file
            .symbols()
            .find(|s| s.name() == Ok("__stack"))
            .map_or(RAMEND, |s| (s.address() & 0xFFFF) as usize);
        Ok(Image {
            stack_top,
            text: size(".text"),
            data: size(".data"),
            bss: size(".bss"),
            heap_start,
        })
    }

    /// Flash used: .text + .data.
    pub fn flash(&self) -> u64 {
        self.text + self.data
    }

    /// Static RAM: .data + .bss.
    pub fn static_ram(&self) -> u64 {
        self.data + self.bss
    }

    /// The deepest stack the run reached, bytes: from the stack's top down to the
    /// lowest byte above the statics that is no longer the paint.
    pub fn stack_used(&self, ram: &[u8]) -> usize {
        let mut a = self.heap_start;
        while a <= self.stack_top && ram[a] == PAINT {
            a += 1;
        }
        self.stack_top + 1 - a
    }
}

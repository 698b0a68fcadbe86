//! The image: its loadable segments, the symbols the bench needs, and its
//! flash and static RAM as the sections say.

use object::{Object, ObjectSection, ObjectSegment, ObjectSymbol};
use std::path::Path;

/// What the bench takes from the ELF.
pub struct Image {
    /// (address, bytes) of every PT_LOAD segment's file contents (flash:
    /// the vector table, code, read-only data and .data's initial values).
    pub segments: Vec<(u64, Vec<u8>)>,
    /// `spherebot_idle`: the loop waits there (the bench skips its time).
    pub idle: u64,
    /// `__sheap`: the first RAM byte above the statics (stack painting).
    pub heap_start: u64,
    /// `SPHEREBOT_IDENTITY`, as text.
    pub identity: String,
    /// Flash used: vector table + .text + .rodata + .data's image, bytes.
    pub flash: u64,
    /// Static RAM: .data + .bss + .uninit, bytes.
    pub static_ram: u64,
}

impl Image {
    /// Reads `path`; an error names what is missing.
    pub fn load(path: &Path) -> Result<Image, String> {
        let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let file = object::File::parse(&*data).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut segments = Vec::new();
        for s in file.segments() {
            let bytes = s.data().map_err(|e| e.to_string())?;
            if !bytes.is_empty() {
                // The load address (LMA): .data's image sits in flash.
                let (offset, _) = s.file_range();
                let lma = phys_addr(&data, offset).unwrap_or(s.address());
                segments.push((lma, bytes.to_vec()));
            }
        }
        let symbol = |name: &str| {
            file.symbols()
                .find(|s| s.name() == Ok(name))
                .map(|s| s.address())
                .ok_or_else(|| format!("{}: no symbol {name}", path.display()))
        };
        let idle = symbol("spherebot_idle")? & !1;
        let heap_start = symbol("__sheap")?;
        let id_at = symbol("SPHEREBOT_IDENTITY")?;
        let identity = file
            .sections()
            .find_map(|s| {
                let (a, n) = (s.address(), s.size());
                if id_at >= a && id_at < a + n {
                    let d = s.data().ok()?;
                    let from = (id_at - a) as usize;
                    let line: Vec<u8> =
                        d[from..].iter().take_while(|&&b| b != 0).copied().collect();
                    String::from_utf8(line).ok()
                } else {
                    None
                }
            })
            .ok_or("no readable SPHEREBOT_IDENTITY")?;
        let size = |names: &[&str]| -> u64 {
            file.sections()
                .filter(|s| s.name().is_ok_and(|n| names.contains(&n)))
                .map(|s| s.size())
                .sum()
        };
        Ok(Image {
            segments,
            idle,
            heap_start,
            identity,
            flash: size(&[".vector_table", ".text", ".rodata", ".data"]),
            static_ram: size(&[".data", ".bss", ".uninit"]),
        })
    }
}

/// The p_paddr of the program header whose p_offset is `offset` (ELF32).
fn phys_addr(d: &[u8], offset: u64) -> Option<u64> {
    let u32_at = |i: usize| Some(u32::from_le_bytes(d.get(i..i + 4)?.try_into().ok()?));
    let u16_at = |i: usize| Some(u16::from_le_bytes(d.get(i..i + 2)?.try_into().ok()?));
    let phoff = u32_at(0x1C)? as usize;
    let phnum = u16_at(0x2C)? as usize;
    (0..phnum).find_map(|i| {
        let h = phoff + 32 * i;
        (u32_at(h)? == 1 && u64::from(u32_at(h + 4)?) == offset)
            .then(|| u64::from(u32_at(h + 12).unwrap()))
    })
}

//! The image's identity read from its ELF file (the `SPHEREBOT_IDENTITY`
//! symbol; spherebot_sim::run::Identity has what it says and how a
//! scenario is checked against it).

use object::{Object, ObjectSection, ObjectSymbol};
pub use spherebot_sim::run::{Identity, IDENTITY_SYMBOL as SYMBOL};
use std::path::Path;

/// Reads the identity of the ELF file `elf`.
pub fn read(elf: &Path) -> Result<Identity, String> {
    let bytes = std::fs::read(elf).map_err(|e| format!("{}: {e}", elf.display()))?;
    let file = object::File::parse(&*bytes).map_err(|e| format!("{}: {e}", elf.display()))?;
    let no_symbol = || {
        format!(
            "{}: no {SYMBOL} symbol (not a spherebot firmware image, or one older than its identity)",
            elf.display()
        )
    };
    let symbol = file
        .symbols()
        .find(|s| s.name() == Ok(SYMBOL))
        .ok_or_else(no_symbol)?;
    let section = symbol
        .section_index()
        .and_then(|i| file.section_by_index(i).ok())
        .ok_or_else(no_symbol)?;
    let data = section
        .data()
        .map_err(|e| format!("{}: {e}", elf.display()))?;
    let at = (symbol.address() - section.address()) as usize;
    let raw = data
        .get(at..at + symbol.size() as usize)
        .ok_or_else(no_symbol)?;
    let line: String = raw
        .iter()
        .take_while(|b| **b != 0)
        .map(|b| char::from(*b))
        .collect();
    Identity::of_image(&line, &bytes).map_err(|e| format!("{}: {SYMBOL}: {e}", elf.display()))
}

//! `spherebot sitl`: the firmware image in the loop, delegated by the ELF
//! file's machine to the SITL of its chip, found next to this executable
//! or on PATH: `spherebot-sitl` for an AVR image (embedded/sitl, simavr,
//! GPL-3.0) and `spherebot-sitl-nrf` for an ARM one (embedded/sitl-nrf,
//! the Nano 33 BLE's nRF52840 on unicorn, GPL-2.0); separate dev tools
//! because of their licences. Both take the same arguments.

use crate::common::{Failure, Outcome};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The SITL of an image's chip, by the ELF header's `e_machine`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sitl {
    /// EM_AVR (83): the ATmega328P in simavr.
    Avr,
    /// EM_ARM (40): the nRF52840's Cortex-M4F in unicorn.
    Arm,
}

impl Sitl {
    /// The binary that runs this chip's images.
    pub fn tool(self) -> &'static str {
        match self {
            Sitl::Avr => "spherebot-sitl",
            Sitl::Arm => "spherebot-sitl-nrf",
        }
    }

    /// Where it is built from.
    fn manifest(self) -> &'static str {
        match self {
            Sitl::Avr => "embedded/sitl/Cargo.toml",
            Sitl::Arm => "embedded/sitl-nrf/Cargo.toml",
        }
    }

    /// The SITL of the ELF image whose first bytes are `head`; a one-line
    /// error for a file that is not an ELF image of either chip.
    pub fn of_header(head: &[u8]) -> Result<Sitl, String> {
        if head.len() < 20 || head[..4] != *b"\x7fELF" {
            return Err("not an ELF file".into());
        }
        // e_machine at 18, in the file's byte order (EI_DATA: 1 little, 2 big).
        let machine = match head[5] {
            2 => u16::from_be_bytes([head[18], head[19]]),
            _ => u16::from_le_bytes([head[18], head[19]]),
        };
        match machine {
            83 => Ok(Sitl::Avr),
            40 => Ok(Sitl::Arm),
            m => Err(format!(
                "an ELF image for machine {m}, neither AVR (83) nor ARM (40)"
            )),
        }
    }

    /// The SITL of the ELF file at `path`.
    pub fn of_file(path: &Path) -> Result<Sitl, String> {
        use std::io::Read;
        let mut head = Vec::with_capacity(20);
        std::fs::File::open(path)
            .and_then(|f| f.take(20).read_to_end(&mut head))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Self::of_header(&head).map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// The options of the command, passed on unchanged.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML), as for `simulate`.
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,

    /// The firmware image: the default one (embedded/target/firmware.elf,
    /// the Nano 33 BLE's), or the paper's Nano's (embedded/target/firmware-nano.elf).
    #[arg(long, value_name = "ELF")]
    pub firmware: PathBuf,

    /// Output directory [default: out/sitl/<scenario name>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Also write DIR/run.mcap for Foxglove or PlotJuggler (docs/VIEWING.md).
    #[arg(long)]
    pub mcap: bool,
}

/// The binary `tool` next to `exe`, else the first on `path` (a PATH value).
pub fn find_tool(tool: &str, exe: Option<&Path>, path: Option<&OsString>) -> Option<PathBuf> {
    let file = format!("{tool}{}", std::env::consts::EXE_SUFFIX);
    let beside = exe.and_then(Path::parent).map(|dir| dir.join(&file));
    beside
        .into_iter()
        .chain(
            path.into_iter()
                .flat_map(std::env::split_paths)
                .map(|dir| dir.join(&file)),
        )
        .find(|p| p.is_file())
}

/// Runs the command: the tool's output and exit code become this command's.
pub fn run(args: &Args) -> Outcome {
    let sitl = Sitl::of_file(&args.firmware).map_err(Failure::Error)?;
    let name = sitl.tool();
    let exe = std::env::current_exe().ok();
    let Some(tool) = find_tool(name, exe.as_deref(), std::env::var_os("PATH").as_ref()) else {
        return Err(Failure::Error(format!(
            "{name} not found next to spherebot or on PATH (build it: cargo build --release --manifest-path {} --target-dir target)",
            sitl.manifest()
        )));
    };
    let mut cmd = Command::new(&tool);
    cmd.arg("--scenario")
        .arg(&args.scenario)
        .arg("--firmware")
        .arg(&args.firmware);
    if let Some(out) = &args.out {
        cmd.arg("--out").arg(out);
    }
    if args.mcap {
        cmd.arg("--mcap");
    }
    let status = cmd
        .status()
        .map_err(|e| Failure::Error(format!("cannot run {}: {e}", tool.display())))?;
    match status.code() {
        Some(0) => Ok(()),
        // The tool has printed its own one-line error or divergence.
        Some(2) => Err(Failure::Diverged),
        Some(_) | None => Err(Failure::Error(format!("{name} failed ({status})"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tool_is_found_beside_the_executable_first() {
        let dir = std::env::temp_dir().join(format!("spherebot-sitl-find-{}", std::process::id()));
        let (a, b) = (dir.join("a"), dir.join("b"));
        std::fs::create_dir_all(&a).unwrap();
        std::fs::create_dir_all(&b).unwrap();
        const TOOL: &str = "spherebot-sitl";
        let file = format!("{TOOL}{}", std::env::consts::EXE_SUFFIX);
        std::fs::write(b.join(&file), "").unwrap();
        let path = std::env::join_paths([&a, &b]).unwrap();
        // Not beside the executable (in a/): found on PATH (b/).
        assert_eq!(
            find_tool(TOOL, Some(&a.join("spherebot")), Some(&path)),
            Some(b.join(&file))
        );
        std::fs::write(a.join(&file), "").unwrap();
        assert_eq!(
            find_tool(TOOL, Some(&a.join("spherebot")), Some(&path)),
            Some(a.join(&file))
        );
        assert_eq!(find_tool(TOOL, None, None), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The ELF header's machine picks the SITL: the repository's two
    /// images (each chip's), and a file that is neither is refused.
    #[test]
    fn the_elf_machine_picks_the_sitl() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../embedded/target");
        for (file, want) in [
            ("firmware.elf", Sitl::Arm),
            ("firmware-nano33ble.elf", Sitl::Arm),
            ("firmware-nano.elf", Sitl::Avr),
        ] {
            let path = root.join(file);
            if path.is_file() {
                assert_eq!(Sitl::of_file(&path), Ok(want), "{file}");
            }
        }
        let mut head = [0u8; 20];
        head[..4].copy_from_slice(b"\x7fELF");
        head[5] = 1;
        head[18] = 83;
        assert_eq!(Sitl::of_header(&head), Ok(Sitl::Avr));
        head[18] = 40;
        assert_eq!(Sitl::of_header(&head), Ok(Sitl::Arm));
        head[18] = 62; // x86-64
        assert!(Sitl::of_header(&head).unwrap_err().contains("62"));
        assert!(Sitl::of_header(b"#!/bin/sh\n").is_err());
        let e = Sitl::of_file(Path::new("/nonexistent.elf")).unwrap_err();
        assert!(e.contains("/nonexistent.elf") && !e.contains('\n'), "{e}");
    }
}

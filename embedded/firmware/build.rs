//! The link's memory sizes. The image with spherebot-core's chain (the
//! default features) does not fit the ATmega328P (docs/FIRMWARE.md): it is
//! linked for 64 KiB of flash and 8 KiB of RAM (the stack's top at
//! 0x20FF), which the SITL (embedded/sitl) gives its 328P model to run and
//! measure it; no 328P can be flashed with it. The test image (feature
//! `test-stand-in`) is linked for the chip as it is.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=CARGO_FEATURE_TEST_STAND_IN");
    if std::env::var_os("CARGO_FEATURE_TEST_STAND_IN").is_none() {
        println!("cargo:rustc-link-arg=-Wl,--defsym=__TEXT_REGION_LENGTH__=65536");
        println!("cargo:rustc-link-arg=-Wl,--defsym=__stack=0x20ff");
    }
}
